"""Timing of one RVG extraction, for ``voronav bench`` (``rvg_ms``) and benchmarks/rvg_bench.py, and
skan's skeleton graph, the reference the RVG's own is tested and timed against."""

from __future__ import annotations

import time

import networkx as nx
import numpy as np

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.graph.skeleton_graph import add_path_edge
from voronav.graph.synthetic import house_map, masks


def median_ms(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` in milliseconds over ``repeats`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(max(repeats, 1)):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3)


def median_rvg_ms(repeats: int = 30, *, config: RVGConfig = RVGConfig(), seed: int = 0,
                  occupancy: np.ndarray | None = None, agent_rc: tuple[int, int] | None = None) -> float:
    """Median milliseconds of ``extract_rvg`` (cleaning, skeleton, graph, reductions, roles,
    paths) on an occupancy map (H, W) int8 with the agent at ``agent_rc``; by default the
    synthetic 10 x 10 m four-room house of ``house_map(seed=seed, cell_m=config.cell_m)``
    in a 24 m map, after one warm-up call."""
    if occupancy is None:
        occupancy, agent_rc = house_map(seed=seed, cell_m=config.cell_m)
    elif agent_rc is None:
        raise ValueError("median_rvg_ms: agent_rc is needed with an occupancy map")
    explored, obstacle = masks(occupancy)
    return median_ms(lambda: extract_rvg(explored, obstacle, agent_rc, config), repeats)


def skan_skeleton_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """The graph of :func:`voronav.graph.skeleton_graph.skeleton_graph` built with
    ``skan.Skeleton``: the reference it reproduces (tests/graph/test_skeleton_graph.py,
    benchmarks/rvg_bench.py). Needs skan,
    a test dependency (``voronav[test]``)."""
    from skan import Skeleton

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
