"""A minimal agent of one's own: voronav's map, local policy and navigation loop, with a goal
selector that weighs each frontier's size against the way there (cells per metre, the
utility of Gonzalez-Banos and Latombe's next-best-view planners) instead of taking the
nearest one.

    voronav eval --agent minimal_agent:make_agent --benchmark small --out results/mine.jsonl

(with this folder on PYTHONPATH, or the module in an installed package of yours).
"""

from __future__ import annotations

import numpy as np

from voronav.planning.agents import make_navigator
from voronav.planning.frontier import frontier_clusters, frontier_mask
from voronav.planning.navigator import SelectionContext, Subgoal


class FrontierGainSelector:
    """Picks the reachable frontier cluster with the most cells per metre of path."""

    def __init__(self, min_cells: int = 4, margin_m: float = 0.1):
        self.min_cells = min_cells
        self.margin_m = margin_m

    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        m = ctx.map  # voronav.mapping.SemanticMap: explored / obstacle masks on a (H, W) grid
        window = m.explored_bbox(margin_cells=2)  # the mapped part: cheaper than the whole grid
        margin = int(round(self.margin_m / m.grid.cell_m))
        frontier = frontier_mask(m.explored_mask(window), m.obstacle_mask(window), margin) & ~ctx.failed[window]
        # Path distances (metres) from the agent over the map, as the local policy plans them.
        dist = ctx.policy.distance_from(m.obstacle_mask(), m.trail_mask(), ctx.agent_rc, window=window)
        offset = np.array([window[0].start, window[1].start])
        best, best_gain = None, 0.0
        for cluster in frontier_clusters(frontier, self.min_cells):
            cells = cluster.cells + offset
            d = float(dist[cells[:, 0], cells[:, 1]].min())
            if np.isfinite(d) and d > 0.5 and len(cells) / (1.0 + d) > best_gain:
                best, best_gain = cells, len(cells) / (1.0 + d)
        if best is None:
            return None  # nothing left: the loop turns in place, then gives up
        mask = np.zeros(m.grid.shape, bool)
        mask[best[:, 0], best[:, 1]] = True
        return Subgoal(mask, "frontier", reason="most frontier per metre", log={"gain": round(best_gain, 2)})

    def review(self, ctx: SelectionContext, subgoal: Subgoal) -> str | None:
        # Choose afresh every 25 steps, as SemExp does; None keeps going.
        return "redecide" if ctx.step - subgoal.step >= 25 else None


def make_agent(settings):
    """The factory voronav eval calls with the run's Settings (its agent.* sections set the map,
    the detector and the local policy up)."""
    return make_navigator("frontier-gain", FrontierGainSelector(), settings)
