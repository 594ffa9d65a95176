"""GVD skeleton of free space and its raw graph: nodes at junctions and ends, edges along branches.

The graph is a ``networkx.MultiGraph`` (two rooms can be joined by two branches around an
obstacle). Node attribute ``rc``: (row, col) cell. Edge attributes: ``path`` (N, 2) int
cells from node ``src`` to the other end, both end cells included; ``src``; ``length``
in cells (sum of the 1 / sqrt(2) steps).

The graph is skan's (``skan.Skeleton``: the same node ids, edges, paths and their order, a
test compares them): each cluster of touching junction pixels is collapsed to its minimum
spanning tree, then every branch is traced from its lower end. It is computed here with
arrays instead: skan builds scipy sparse matrices and a numba graph class per call (3.6 ms
of an extraction's 4.3 ms in a 500-step episode, docs/performance.md) and each worker pays
numba's compilation of it (2.3 s), while the branches are traced here by pointer jumping
over the directed pixel edges, some twenty vectorised steps.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from skimage.morphology import skeletonize


def gvd_skeleton(free: np.ndarray) -> np.ndarray:
    """(h, w) bool skeleton (Zhang-Suen thinning) of free space (h, w) bool: the discrete GVD."""
    return skeletonize(free)


def path_length(path: np.ndarray) -> float:
    """Length in cells of an 8-connected pixel path (N, 2)."""
    if len(path) < 2:
        return 0.0
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


def add_path_edge(graph: nx.MultiGraph, u: int, v: int, path: np.ndarray) -> None:
    """Add edge u-v along ``path`` (N, 2), which runs from u's cell to v's cell."""
    graph.add_edge(u, v, path=path, src=u, length=path_length(path))


def oriented_path(data: dict, start: int) -> np.ndarray:
    """The pixel path (N, 2) of an edge's attribute dict, running from node ``start``."""
    return data["path"] if data["src"] == start else data["path"][::-1]


def pixel_edges(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 8-neighbour pixel graph of a skeleton (h, w) bool, its junction clusters reduced to
    their minimum spanning trees (step lengths 1 and sqrt(2)).

    Returns ``pixels`` (N, 2) int64, the skeleton's cells in raster order (pixel id = row
    index), and the directed edges (``src``, ``dst``) (E,) int64, sorted by (src, dst),
    both directions of every edge present.
    """
    h, w = skeleton.shape
    padded = np.pad(skeleton.astype(bool, copy=False), 1)
    flat = np.flatnonzero(padded)
    pixels = np.column_stack(np.divmod(flat, w + 2)) - 1
    ids = np.full(padded.size, -1, dtype=np.int64)
    ids[flat] = np.arange(flat.size)
    # Neighbour offsets in ascending raveled order, so each pixel's neighbours come out sorted.
    offsets = np.array([-(w + 2) - 1, -(w + 2), -(w + 2) + 1, -1, 1, (w + 2) - 1, w + 2, (w + 2) + 1])
    step = np.array([np.sqrt(2.0), 1.0, np.sqrt(2.0), 1.0, 1.0, np.sqrt(2.0), 1.0, np.sqrt(2.0)])
    neighbour = ids[flat[:, None] + offsets[None, :]]
    present = neighbour >= 0
    src = np.repeat(np.arange(flat.size), present.sum(axis=1))
    dst, length = neighbour[present], np.broadcast_to(step, neighbour.shape)[present]
    degree = np.bincount(src, minlength=flat.size)
    junction = degree >= 3
    between = junction[src] & junction[dst]
    if between.any():
        # Touching junction pixels: keep only their minimum spanning tree (what skan's
        # Skeleton does, with the same scipy routine on the same matrix, so ties break alike).
        n = flat.size
        sub = sparse.csr_matrix((length[between], (src[between], dst[between])), shape=(n, n))
        tree = csgraph.minimum_spanning_tree(sub).tocoo()
        keep_key = np.concatenate([tree.row * n + tree.col, tree.col * n + tree.row])
        drop = between & ~np.isin(src * n + dst, keep_key)
        src, dst = src[~drop], dst[~drop]
    return pixels, src, dst


def _trace(src: np.ndarray, dst: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Branches of a pixel graph (directed edges sorted by (src, dst), n pixels), as skan's
    path tracing finds them: from every pixel of degree 1 or >= 3 in id order, along each
    of its edges in neighbour order not yet walked, through degree-2 pixels to the next
    such pixel; then each remaining isolated cycle from its lowest pixel. Returns the
    branches' pixel ids (both ends included) one after the other in that order, the
    bounds of each branch in them (B + 1,), and the pixels' degrees (n,)."""
    degree = np.bincount(src, minlength=n)
    e = src.size
    first = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(degree, out=first[1:])
    # next edge of a walk: (a -> b) continues as (b -> c), c the other neighbour of a degree-2 b.
    through = degree[dst] == 2
    out0 = first[dst]  # b's first and (if degree 2) second edge
    other = np.where(dst[out0] == src, out0 + 1, out0)
    nxt = np.where(through, other, np.arange(e))
    # The reverse of each edge: (b -> a) sits in b's row at a's rank among b's neighbours.
    reverse = np.searchsorted(src * n + dst, dst * n + src)
    # Pointer jumping: for every edge, the last edge of its walk and the steps to it.
    hops = through.astype(np.int64)
    last = nxt.copy()
    for _ in range(int(e).bit_length() + 1):
        hops = hops + hops[last]
        last = last[last]
    ends = degree[dst[last]] != 2  # False: the walk circles forever (an isolated cycle)
    node = (degree != 2) & (degree > 0)
    start = np.flatnonzero(node[src])
    # A branch is walked once, from whichever of its two first edges comes first.
    start = start[start <= reverse[last[start]]]
    # Each branch: its first edge's source, then the targets of its edges in walking order.
    walk = np.full(e, -1, dtype=np.int64)  # the branch an edge belongs to, found by its last edge
    branch_of_last = np.full(e, -1, dtype=np.int64)
    branch_of_last[last[start]] = np.arange(start.size)
    walk[ends] = branch_of_last[last[ends]]
    member = np.flatnonzero(walk >= 0)
    member = member[np.lexsort((-hops[member], walk[member]))]
    sizes = hops[start] + 2  # pixels per branch: its edges plus the first source
    bounds = np.zeros(start.size + 1, dtype=np.int64)
    np.cumsum(sizes, out=bounds[1:])
    ids = np.empty(bounds[-1], dtype=np.int64)
    head = np.zeros(bounds[-1], dtype=bool)
    head[bounds[:-1]] = True
    ids[head] = src[start]
    ids[~head] = dst[member]
    ring = ~ends
    if ring.any():  # isolated cycles: walked from their lowest pixel's first edge, back to it
        seen = np.zeros(e, dtype=bool)
        cycles = []
        for k in np.flatnonzero(ring):
            if seen[k] or k != first[src[k]]:
                continue
            cycle, j = [src[k]], k
            while not seen[j]:
                seen[j] = seen[reverse[j]] = True
                cycle.append(dst[j])
                j = nxt[j]
            cycles.append(cycle)
        ids = np.concatenate([ids, *cycles])
        bounds = np.concatenate([bounds, bounds[-1] + np.cumsum([len(c) for c in cycles])])
    return ids, bounds, degree


def skeleton_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """Raw graph of a skeleton (h, w) bool: a node at every junction pixel, end pixel and
    isolated pixel, an edge along every branch between them; an isolated cycle becomes a
    self-loop on one of its pixels. Node ids are pixel ids (raster order of the skeleton's
    cells, as skan numbers them); ``graph.graph["next_id"]`` is a free id for nodes added
    later."""
    graph = nx.MultiGraph()
    pixels, src, dst = pixel_edges(skeleton)
    graph.graph["next_id"] = len(pixels)
    ids, bounds, degree = _trace(src, dst, len(pixels))
    ends = np.column_stack([ids[bounds[:-1]], ids[bounds[1:] - 1]])
    # Nodes in skan's order: isolated pixels, then branch ends as the branches meet them.
    seen, first = np.unique(ends.ravel(), return_index=True)
    order = np.concatenate([np.flatnonzero(degree == 0), seen[np.argsort(first)]])
    graph.add_nodes_from((int(n), {"rc": (int(pixels[n, 0]), int(pixels[n, 1]))}) for n in order)
    cells = pixels[ids]
    # Each branch's length as path_length gives it (the same steps, summed the same way),
    # with one diff for all branches instead of one per branch.
    step = np.hypot(*np.diff(cells, axis=0).T)
    graph.add_edges_from((u, v, {"path": cells[a:b], "src": u, "length": float(step[a : b - 1].sum())})
                         for (u, v), a, b in zip(ends.tolist(), bounds[:-1].tolist(), bounds[1:].tolist()))
    return graph

