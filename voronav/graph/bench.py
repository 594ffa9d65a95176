"""Timing of one RVG extraction, for ``voronav bench`` (``rvg_ms``) and benchmarks/rvg_bench.py."""

from __future__ import annotations

import time

import numpy as np

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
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
