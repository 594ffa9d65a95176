"""Goal selectors: how each agent picks its next exploration subgoal (paper 4.1 baselines
and 3.3). They share the navigation loop of :mod:`voronav.planning.navigator`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from voronav.geometry.pose import wrap_angle
from voronav.graph.config import RVGConfig
from voronav.graph.objects_along_path import objects_along_path
from voronav.graph.rvg import RVG, extract_rvg
from voronav.planning.decision import decide
from voronav.planning.frontier import frontier_clusters, frontier_mask
from voronav.planning.navigator import SelectionContext, Subgoal
from voronav.planning.scoring import NeighborContext, PathObjectInfo, SemanticScorer


@dataclass(frozen=True)
class SelectorConfig:
    """Goal-selection settings shared by the selectors (metres)."""

    goal_radius_m: float = 0.3  # the trail passing this close to a node covers it (efficiency reward C)
    frontier_min_cells: int = 4  # smaller frontier clusters are noise (L3MVN)
    frontier_obstacle_margin_m: float = 0.1  # frontier cells this close to obstacles are dropped
    min_goal_distance_m: float = 0.5  # goals nearer than this are already reached: skip them
    random_radius_m: tuple[float, float] = (1.0, 6.0)  # random goals: unexplored cells this far away
    random_tries: int = 50
    object_radius_m: float = 1.0  # objects within this of an exploratory path are "along" it
    l3mvn_object_radius_m: float = 2.0  # L3MVN: objects within this of a frontier describe it
    l3mvn_min_score: float = 0.3  # L3MVN: a frontier's score must reach this to beat the nearest ...
    l3mvn_margin: float = 0.1  # ... and exceed the runner-up by this


def _point(shape: tuple[int, int], rc: tuple[int, int]) -> np.ndarray:
    """(H, W) bool mask of one cell: a point subgoal (the local policy's reach decides arrival)."""
    mask = np.zeros(shape, bool)
    mask[rc] = True
    return mask


def _disk(shape: tuple[int, int], rc: tuple[int, int], radius_cells: float) -> np.ndarray:
    """(H, W) bool disk of ``radius_cells`` around ``rc`` (clipped to the map)."""
    r = int(math.ceil(radius_cells))
    mask = np.zeros(shape, bool)
    r0, r1 = max(rc[0] - r, 0), min(rc[0] + r + 1, shape[0])
    c0, c1 = max(rc[1] - r, 0), min(rc[1] + r + 1, shape[1])
    rows, cols = np.ogrid[r0:r1, c0:c1]
    mask[r0:r1, c0:c1] = (rows - rc[0]) ** 2 + (cols - rc[1]) ** 2 <= radius_cells**2
    return mask


class RandomSelector:
    """Random Exploration (paper 4.1): drive to a randomly sampled point of unexplored space."""

    def __init__(self, config: SelectorConfig):
        self.config = config

    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        cell = ctx.map.grid.cell_m
        lo, hi = (v / cell for v in self.config.random_radius_m)
        explored = ctx.map.explored_mask()
        shape = explored.shape
        for _ in range(self.config.random_tries):
            d = ctx.rng.uniform(lo, hi)
            a = ctx.rng.uniform(-math.pi, math.pi)
            rc = (int(round(ctx.agent_rc[0] + d * math.cos(a))), int(round(ctx.agent_rc[1] + d * math.sin(a))))
            if 0 <= rc[0] < shape[0] and 0 <= rc[1] < shape[1] and not explored[rc] and not ctx.failed[rc]:
                return Subgoal(_point(shape, rc), "random", info={"rc": rc})
        return None


class FrontierSelector:
    """Frontier exploration (Yamauchi 1997): the nearest frontier cluster by path distance."""

    def __init__(self, config: SelectorConfig):
        self.config = config

    def candidates(self, ctx: SelectionContext) -> list[tuple[np.ndarray, float]]:
        """Reachable frontier clusters as (cells (N, 2) full-map (row, col), path distance m),
        nearest first; clusters nearer than ``min_goal_distance_m`` are left out (reached)."""
        cfg, m = self.config, ctx.map
        window = m.explored_bbox(margin_cells=2)
        frontier = frontier_mask(m.explored_mask(window), m.obstacle_mask(window),
                                 int(round(cfg.frontier_obstacle_margin_m / m.grid.cell_m))) & ~ctx.failed[window]
        clusters = frontier_clusters(frontier, cfg.frontier_min_cells)
        if not clusters:
            return []
        dist = ctx.policy.distance_from(m.obstacle_mask(), m.trail_mask(), ctx.agent_rc, window=window)
        offset = np.array([window[0].start, window[1].start])
        out = []
        for cluster in clusters:
            cells = cluster.cells + offset
            d = float(dist[cells[:, 0], cells[:, 1]].min())
            if cfg.min_goal_distance_m <= d < math.inf:
                out.append((cells, d))
        return sorted(out, key=lambda c: c[1])

    @staticmethod
    def subgoal(ctx: SelectionContext, cells: np.ndarray, distance_m: float, **info) -> Subgoal:
        mask = np.zeros(ctx.map.grid.shape, bool)
        mask[cells[:, 0], cells[:, 1]] = True
        return Subgoal(mask, "frontier", info={"distance_m": distance_m, "cells": len(cells), **info})

    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        candidates = self.candidates(ctx)
        return self.subgoal(ctx, *candidates[0]) if candidates else None


class L3MVNSelector:
    """L3MVN-style frontier choice (Yu et al. 2023): frontier clusters scored by a language
    model over the objects mapped within ``object_radius_m`` (2 m in L3MVN) of each cluster.
    Selection rule, our reading of L3MVN's thresholds: the best-scoring cluster wins when its
    score is at least ``l3mvn_min_score`` (0.3) and beats the runner-up by ``l3mvn_margin``
    (0.1); otherwise the nearest cluster, as plain frontier exploration would."""

    def __init__(self, config: SelectorConfig, scorer: SemanticScorer):
        self.config = config
        self.scorer = scorer
        self.frontiers = FrontierSelector(config)

    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        candidates = self.frontiers.candidates(ctx)
        if not candidates:
            return None
        cfg, m = self.config, ctx.map
        window, maps, names = _category_window(m, cfg.l3mvn_object_radius_m)
        offset = np.array([window[0].start, window[1].start])
        contexts = []
        for i, (cells, _) in enumerate(candidates):
            objs = objects_along_path(cells - offset, maps, names, radius_m=cfg.l3mvn_object_radius_m,
                                      cell_m=m.grid.cell_m)
            r, c = cells.mean(axis=0)
            x, z = m.grid.to_world(r, c)
            contexts.append(NeighborContext(i, float(x), float(z), (_path_objects(m, objs, offset),)))
        result = self.scorer.score(ctx.target, contexts)
        _count_llm(ctx, result)
        scores = np.asarray(result.scores, dtype=float)
        order = np.argsort(-scores, kind="stable")
        best = int(order[0])
        runner_up = scores[order[1]] if len(order) > 1 else 0.0
        semantic = scores[best] >= cfg.l3mvn_min_score and scores[best] - runner_up >= cfg.l3mvn_margin
        pick = best if semantic else 0
        ctx.stats.log.append({"step_pose": [ctx.pose.x, ctx.pose.z], "frontiers": len(candidates),
                              "scores": scores.tolist(), "chosen": pick, "rule": "semantic" if semantic else "nearest",
                              **({"scorer": result.log} if result.log else {})})
        return self.frontiers.subgoal(ctx, *candidates[pick], score=float(scores[pick]))


def _count_llm(ctx: SelectionContext, result) -> None:
    """Add a scorer's language-model use to the episode's statistics."""
    ctx.stats.llm_calls += result.llm_calls
    ctx.stats.llm_tokens += result.llm_tokens
    ctx.stats.llm_prompt_tokens += result.prompt_tokens
    ctx.stats.llm_completion_tokens += result.completion_tokens


def _category_window(m, radius_m: float):
    """The explored window grown by ``radius_m``, the category maps (K, h, w) on it, and their names."""
    window = m.explored_bbox(margin_cells=int(math.ceil(radius_m / m.grid.cell_m)))
    names = m.config.categories
    return window, np.stack([m.category_mask(name, window) for name in names]), names


def _path_objects(m, objs, offset: np.ndarray) -> tuple[PathObjectInfo, ...]:
    """PathObjects found on a window (offset = its corner cell) as world-frame PathObjectInfo."""
    rows = np.array([o.row for o in objs]) + offset[0]
    cols = np.array([o.col for o in objs]) + offset[1]
    x, z = m.grid.to_world(rows, cols)
    return tuple(PathObjectInfo(o.category, float(a), float(b), i) for i, (o, a, b) in enumerate(zip(objs, x, z)))


class VoronoiSelector:
    """VoroNav's global decision (paper 3.3): go to the neighbor node of the RVG with the
    largest W = P + C + L, and look around on arrival. Without a scorer, L = 0 (the Voronoi
    baseline). When the RVG offers no neighbor or no way into unexplored space, it falls back
    to the nearest frontier, so exploration never stalls on a degenerate graph."""

    def __init__(self, config: SelectorConfig, rvg_config: RVGConfig, scorer: SemanticScorer | None = None):
        self.config = config
        self.rvg_config = rvg_config
        self.scorer = scorer
        self.fallback = FrontierSelector(config)

    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        m = ctx.map
        rvg = extract_rvg(m.explored_mask(), m.obstacle_mask(), ctx.agent_rc, self.rvg_config)
        cell = m.grid.cell_m
        near = self.config.min_goal_distance_m / cell
        # Neighbors the agent already stands at (within the goal radius after node merging) are no subgoal.
        neighbors = [n for n in rvg.neighbors if not ctx.failed[rvg.node(n).row, rvg.node(n).col]
                     and math.hypot(rvg.node(n).row - ctx.agent_rc[0], rvg.node(n).col - ctx.agent_rc[1]) > near]
        if rvg.empty or rvg.agent_node is None or not neighbors or not rvg.exploratory_paths:
            return self._fallback(ctx, "no usable RVG neighbors" if rvg.exploratory_paths else "no exploratory path")
        agent = rvg.node(rvg.agent_node)
        if math.hypot(agent.row - ctx.agent_rc[0], agent.col - ctx.agent_rc[1]) * cell > 2 * self.config.goal_radius_m \
                and not ctx.failed[agent.row, agent.col]:
            # Algorithm 1 line 14: first go to the nearest node and decide from there.
            return Subgoal(_point(m.grid.shape, (agent.row, agent.col)), "node",
                           look_around_on_arrival=True, info={"node": agent.id, "reason": "agent node"})
        # A node counts as covered by the trajectory when the trail passed within the goal
        # radius (arrival is judged with that radius, so the node cell itself may stay unpainted).
        radius = self.config.goal_radius_m / cell
        visited = m.trail_mask()
        exhausted = self._exhausted(rvg, ctx.lookarounds, 2 * radius)
        open_paths = {n: [p for p in rvg.paths_via(n) if p.target not in exhausted] for n in neighbors}
        if not any(open_paths.values()):
            return self._fallback(ctx, "every exploratory node already looked around from")
        alpha = np.array([bool(open_paths[n]) for n in neighbors])
        beta = np.array([not (visited & _disk(visited.shape, (rvg.node(n).row, rvg.node(n).col), radius)).any()
                         for n in neighbors])
        cost = np.array([min((p.length_m for p in open_paths[n]), default=math.inf) for n in neighbors])
        result = None
        if self.scorer is not None:
            result = self.scorer.score(ctx.target, self._contexts(ctx, rvg, neighbors))
            _count_llm(ctx, result)
        decision = decide(alpha, beta, None if result is None else result.scores, tie_break=cost)
        chosen = rvg.node(neighbors[decision.choice])
        ctx.stats.log.append({
            "step_pose": [ctx.pose.x, ctx.pose.z], "agent_node": agent.id, "neighbors": neighbors,
            "P": decision.exploration.tolist(), "C": decision.efficiency.tolist(), "L": decision.semantic.tolist(),
            "chosen": chosen.id, **({"scorer": result.log} if result is not None and result.log else {}),
        })
        return Subgoal(_point(m.grid.shape, (chosen.row, chosen.col)), "node",
                       look_around_on_arrival=True, info={"node": chosen.id, "rvg": rvg})

    @staticmethod
    def _exhausted(rvg: RVG, lookarounds: list[tuple[int, int]], radius_cells: float) -> set[int]:
        """Exploratory nodes the agent has already looked around from: still next to unexplored
        space, but that space cannot be seen from there, so they no longer lead anywhere new."""
        if not lookarounds:
            return set()
        spots = np.array(lookarounds)
        return {n.id for n in rvg.nodes if n.exploratory
                and (np.hypot(spots[:, 0] - n.row, spots[:, 1] - n.col) <= radius_cells).any()}

    def _fallback(self, ctx: SelectionContext, reason: str) -> Subgoal | None:
        subgoal = self.fallback.choose(ctx)
        if subgoal is not None:
            subgoal.info["fallback"] = reason
        return subgoal

    def _contexts(self, ctx: SelectionContext, rvg: RVG, neighbors: list[int]) -> list[NeighborContext]:
        """Per neighbor: objects along its exploratory paths and the look-around view facing it."""
        m = ctx.map
        window, maps, names = _category_window(m, self.config.object_radius_m)
        offset = np.array([window[0].start, window[1].start])
        agent = rvg.node(rvg.agent_node)
        out = []
        for n in neighbors:
            node = rvg.node(n)
            paths = tuple(_path_objects(m, objects_along_path(p.path - offset, maps, names,
                                                              radius_m=self.config.object_radius_m,
                                                              cell_m=m.grid.cell_m), offset)
                          for p in rvg.paths_via(n))
            # The ray agent node -> neighbor on the floor: yaw = atan2(dx, dz), cols are x, rows are z.
            ray = math.atan2(node.col - agent.col, node.row - agent.row)
            view = min(ctx.panorama, key=lambda v: abs(wrap_angle(v[0] - ray)), default=None)
            x, z = m.grid.to_world(node.row, node.col)
            out.append(NeighborContext(n, float(x), float(z), tuple(paths),
                                       None if view is None else view[1], None if view is None else view[0]))
        return out
