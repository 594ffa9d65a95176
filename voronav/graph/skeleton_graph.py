"""GVD skeleton of free space and its raw graph: nodes at junctions and ends, edges along branches.

The graph is a ``networkx.MultiGraph`` (two rooms can be joined by two branches around an
obstacle). Node attribute ``rc``: (row, col) cell. Edge attributes: ``path`` (N, 2) int
cells from node ``src`` to the other end, both end cells included; ``src``; ``length``
in cells (sum of the 1 / sqrt(2) steps). Built with skan, whose ``Skeleton`` traces the
branches and collapses each cluster of touching junction pixels to a spanning tree.
(benchmarks/rvg_bench.py compares it with skan's PathGraph without that tree, which
leaves many tiny junction edges for the reductions and is slower overall, and with sknw,
about 1 ms faster per extraction but not a dependency.)
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from skan import Skeleton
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


def skeleton_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """Raw graph of a skeleton (h, w) bool: a node at every junction pixel, end pixel and
    isolated pixel, an edge along every branch between them; an isolated cycle becomes a
    self-loop on one of its pixels. Node ids are skan pixel ids; ``graph.graph["next_id"]``
    is a free id for nodes added later."""
    graph = nx.MultiGraph()
    pixels = np.argwhere(skeleton)
    graph.graph["next_id"] = len(pixels)
    if len(pixels) <= 1:  # skan needs at least one pair of touching pixels
        graph.add_nodes_from((i, {"rc": (int(r), int(c))}) for i, (r, c) in enumerate(pixels))
        return graph
    skel = Skeleton(skeleton, keep_images=False)
    coords = np.asarray(skel.coordinates, dtype=np.int64)
    for pid in np.flatnonzero(skel.degrees == 0):
        graph.add_node(int(pid), rc=(int(coords[pid, 0]), int(coords[pid, 1])))
    indptr, indices = skel.paths.indptr, skel.paths.indices
    for i in range(skel.n_paths):
        ids = indices[indptr[i] : indptr[i + 1]]
        u, v = int(ids[0]), int(ids[-1])
        for n in (u, v):
            if n not in graph:
                graph.add_node(n, rc=(int(coords[n, 0]), int(coords[n, 1])))
        add_path_edge(graph, u, v, coords[ids])
    return graph
