"""What ``voronav-plus`` adds to VoroNav, each part a setting that can be switched off.

The step breakdown of VoroNav on the dev houses shows where its steps go beyond the
frontier baseline's: LookArounds (a full 12-turn circle at every node reached, about 30 %
of its steps) and decisions that tie on P + C and then take the nearest exploratory node,
however little unexplored space lies behind it. ``voronav-plus`` keeps the RVG, the
hierarchical reward W = P + C + L and the semantic scoring, and adds:

- **Sector look-around** (``sector_lookaround``): on arrival at a node, turn only as far as
  needed to face the 30 deg sectors where rays from the agent, stopped by mapped obstacles,
  still cross at least ``sector_min_unexplored_m2`` of unexplored floor within
  ``sector_radius_m``; turn the shorter way round. No such sector: no turn at all. The
  farsight panorama is then the frames taken here (the facing view of a sector skipped is the
  one nearest in heading).
- **Straight to the exploratory node** (``direct_to_exploratory``, off by default: on the dev
  houses it lowered SPL, see docs/results.md): SPL counts path length,
  not turns, and going node by node along the graph zig-zags through room centres. The
  decision is VoroNav's (the neighbor with the largest W); the subgoal is the exploratory
  node its best path leads to, reached by the FMM planner on a direct path, without
  re-deciding at the nodes passed on the way (it still re-decides when that node leaves the
  graph).
- **Unexplored gain** (``unexplored_gain``): the semantic term becomes
  L' = (1 - w) L + w G, G in [0, 1] the unexplored area within ``gain_radius_m`` of the
  exploratory nodes a neighbor leads to, over the largest such area among the neighbors.
  L' stays in [0, 1], so the hierarchy (exploration, then efficiency, then L') is unchanged.
- **Decide from the start** (``decide_from_start``): the episode's first decision is an
  ordinary one (neighbors of the agent node, reached directly), not Algorithm 1 line 14's
  trip to the nearest node first. The nearest node is the nearest *visible* one and often
  lies behind the agent or in a corner of the start room: on the large tier that trip
  moved the agent 1.0 m on average and up to 3.0 m (generated-large-0-0:1, -0-12:1,
  -0-7:1), usually away from where the next decision then sent it, so the metres were paid
  twice.
- **Continue the exploration** (``continue_exploration``): L'' = (1 - u) L' + u K, K = 1 for
  the neighbors whose open exploratory paths go on toward the exploratory node the previous
  decision headed for, else 0. VoroNav keeps such a route only on exact ties of L (the
  paper's "inclined to continue its ongoing exploration", 3.3); L' is continuous and
  changes with every step's map, so in a hallway of visited nodes (P and C equal) the agent
  turned back and forth between the two ends (generated-large-0-11:1: 42 decisions, the
  hallway walked end to end four times, the target never found). With u = 0.5 a started
  route is kept until its exploratory node is reached or leaves the graph.

- **Wide openings first** (``wide_openings_first``): the exploration reward P counts the
  exploratory paths that end at wide openings (``RVGNode.wide_opening``: a frontier of at least
  ``rvg.min_frontier_m``); paths that end only at passages (narrower openings the passage rule
  keeps exploratory) count once no neighbor leads to a wide opening. The passage rule's false
  passages, pockets and strips behind furniture, sent plus on detours at its first decisions
  (generated-large-0-8:0); on the large tier this is +4.3 SPL (docs/results.md).

- **Follow a sighting** (``follow_sighting``): when the scorer's evidence shows the target
  itself for some but not all of the neighbors with an open exploratory path (the target's
  category along a path, or in a farsight view where it stands beyond the depth range and so
  is not on the map: ``ScoreResult.sighted``), the exploration reward P goes to those
  neighbors alone, so the decision is among them (by C and L' as usual). On the agreement
  benchmark's recorded dev decisions such a neighbor was the oracle's 72 % of the time (27
  decisions of 565), where no reading of the objects around the target did better than
  chance (docs/results.md). It fires rarely, and its gain in SPL is small. Scorers that do not
  read the evidence this way (``none``, the oracle, the prior, LLMs) report no sightings.

- **Semantic override** (``semantic_override``): in VoroNav's hierarchy L only orders
  neighbors tied on P + C. When the scorer's L singles one exploratory neighbor out
  (``semantic_is_decisive``: max / mean of L over the exploratory neighbors at least
  ``semantic_min_ratio`` and their standard deviation at least ``semantic_min_spread``, the
  test ApexNav uses, arXiv 2504.14478), the neighbor with the largest L among those with an
  open exploratory path is chosen, whatever the efficiency reward and the geometric terms
  say; otherwise the decision is the geometric one above. With ``--llm none`` (every L 0.5)
  it never fires, so plus with ``none`` is plus without semantics. Off by default: with the
  offline MiniLM scorer it lowered SPL (docs/results.md).

Cells and metres as in the map; yaw in radians (0 = +row, growing towards +col).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from voronav.geometry.masks import inflate


@dataclass(frozen=True)
class PlusConfig:
    """Settings of voronav-plus's additions (metres, m^2)."""

    sector_lookaround: bool = True
    direct_to_exploratory: bool = False  # tried, and off: on the dev houses it cost SPL (docs/results.md)
    sector_radius_m: float = 3.0  # how far a look-around is expected to reveal floor (within the 5 m depth range)
    sector_min_unexplored_m2: float = 0.5  # a sector with less unexplored floor is not worth a turn
    unexplored_gain: bool = True
    gain_weight: float = 0.5  # w in L' = (1 - w) L + w G
    gain_radius_m: float = 2.0  # unexplored area counted around each exploratory node
    decide_from_start: bool = True  # no trip to the nearest node first (Algorithm 1 line 14)
    continue_exploration: bool = True
    continuation_weight: float = 0.5  # u in L'' = (1 - u) L' + u K
    # A decisive L chooses among the exploratory neighbors by itself (semantic_is_decisive). Off
    # by default: it pays with a scorer that is right more often than chance (the prior, the
    # oracle) and costs SPL with MiniLM, whose picks agree with the oracle's at chance level
    # (docs/results.md); switch it on with a better scorer.
    semantic_override: bool = False
    # Follow a sighting: when the scorer says the target itself shows in the evidence of some
    # but not all neighbors with an open exploratory path (ScoreResult.sighted), P goes to
    # those alone. With --llm none (no sightings) it never fires.
    follow_sighting: bool = True
    # The exploration reward P counts exploratory paths to wide openings first; those that end
    # only at passages (openings of at least rvg.passage_width_m) count once no wide one is left.
    wide_openings_first: bool = True
    semantic_min_ratio: float = 1.1  # max L over mean L must reach this ...
    semantic_min_spread: float = 0.06  # ... and the standard deviation of L this (both read off 67 decisions of 12 dev episodes)
    # L counts only for neighbors whose unexplored gain G is within this fraction of the best
    # (0: for all): a wrong L then cannot send the agent into a nook (within_gain_band).
    semantic_gain_band: float = 0.0

    def __post_init__(self) -> None:
        for name in ("sector_radius_m", "sector_min_unexplored_m2", "gain_radius_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PlusConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not self.semantic_min_ratio >= 1:
            raise ValueError(f"PlusConfig.semantic_min_ratio must be >= 1, got {self.semantic_min_ratio!r}")
        if not 0 <= self.semantic_gain_band <= 1:
            raise ValueError(f"PlusConfig.semantic_gain_band must be in [0, 1], got {self.semantic_gain_band!r}")
        if not self.semantic_min_spread >= 0:
            raise ValueError(f"PlusConfig.semantic_min_spread must be >= 0, got {self.semantic_min_spread!r}")
        for name in ("gain_weight", "continuation_weight"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"PlusConfig.{name} must be in [0, 1], got {getattr(self, name)!r}")


def sector_unexplored_m2(explored: np.ndarray, obstacle: np.ndarray, agent_rc: tuple[float, float], yaw: float,
                         radius_m: float, cell_m: float, sectors: int = 12) -> np.ndarray:
    """(sectors,) m^2 of unexplored cells that rays from the agent reach before a mapped
    obstacle, within ``radius_m``, per sector; sector k is centred on heading ``yaw + k * 2 pi /
    sectors`` (k = 1 is one right turn). ``explored``, ``obstacle``: (H, W) bool maps."""
    width = 2 * math.pi / sectors
    rays_per_sector = 15
    angles = yaw + width * (np.arange(sectors * rays_per_sector) / rays_per_sector - 0.5 + 0.5 / rays_per_sector)
    radii = np.arange(1.0, radius_m / cell_m, 1.0)
    rows = np.floor(agent_rc[0] + radii[None, :] * np.cos(angles)[:, None]).astype(int)
    cols = np.floor(agent_rc[1] + radii[None, :] * np.sin(angles)[:, None]).astype(int)
    h, w = explored.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    rows, cols = np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)
    blocked = obstacle[rows, cols] | ~inside
    open_ray = np.cumsum(blocked, axis=1) == 0  # samples before the first obstacle
    unseen = open_ray & ~explored[rows, cols]
    # each sample stands for the area of its ring slice: r dr dtheta (cells^2)
    area = (unseen * radii[None, :]).sum(axis=1) * (width / rays_per_sector) * cell_m**2
    return area.reshape(sectors, rays_per_sector).sum(axis=1)


def lookaround_turns(unexplored_m2: np.ndarray, min_m2: float, views_per_side: int = 1) -> tuple[int, int]:
    """(turns, direction): how many 30 deg turns face every sector worth seeing, and which way
    (+1 right, -1 left), the shorter way round. A view covers the sectors within
    ``views_per_side`` of its heading (79 deg field of view: one sector each side); sector 0 is
    the view the agent already has. (0, +1) when no sector is worth a turn."""
    n = len(unexplored_m2)
    wanted = [k for k in range(1, n) if unexplored_m2[k] >= min_m2]
    if not wanted:
        return 0, +1
    right = max(0, max(wanted) - views_per_side)
    left = max(0, max(n - k for k in wanted) - views_per_side)
    return (right, +1) if right <= left else (left, -1)


def unexplored_near(explored: np.ndarray, obstacle: np.ndarray, cells: np.ndarray, radius_cells: float) -> float:
    """Unexplored, non-obstacle cells within ``radius_cells`` of any of ``cells`` ((N, 2) int
    (row, col)), counted once each."""
    if len(cells) == 0:
        return 0.0
    r = int(math.ceil(radius_cells))
    h, w = explored.shape
    r0, r1 = max(int(cells[:, 0].min()) - r, 0), min(int(cells[:, 0].max()) + r + 1, h)
    c0, c1 = max(int(cells[:, 1].min()) - r, 0), min(int(cells[:, 1].max()) + r + 1, w)
    near = np.zeros((r1 - r0, c1 - c0), bool)
    near[cells[:, 0] - r0, cells[:, 1] - c0] = True
    near = inflate(near, radius_cells)
    return float(np.count_nonzero(near & ~explored[r0:r1, c0:c1] & ~obstacle[r0:r1, c0:c1]))


def blend_gain(semantic: np.ndarray | None, gain_cells: np.ndarray, weight: float) -> np.ndarray:
    """L' = (1 - w) L + w G with G = gain / max gain (0 when no neighbor has any); L = 0 when
    ``semantic`` is None. All (n,)."""
    gain = np.asarray(gain_cells, dtype=float)
    return _blend(semantic, gain / gain.max() if gain.size and gain.max() > 0 else np.zeros_like(gain), weight)


def within_gain_band(semantic: np.ndarray, gain_cells: np.ndarray, band: float) -> np.ndarray:
    """L (n,) with 0 for the neighbors whose unexplored gain (n,) is below (1 - ``band``) times
    the largest: semantics choose only among neighbors that lead to about as much unexplored
    space as the best. With an oracle right two times in three, an unrestricted L lost SPL: a
    wrong L outweighed the gain and sent the agent into small spaces (docs/results.md)."""
    semantic = np.nan_to_num(np.asarray(semantic, dtype=float))
    gain = np.asarray(gain_cells, dtype=float)
    if gain.size == 0 or gain.max() <= 0:
        return semantic
    return np.where(gain >= (1.0 - band) * gain.max(), semantic, 0.0)


def blend_continuation(semantic: np.ndarray | None, continues: np.ndarray, weight: float) -> np.ndarray:
    """L'' = (1 - u) L' + u K, K (n,) = 1 where a neighbor continues the previous route. ``semantic``
    (n,) in [0, 1] or None (all 0); stays in [0, 1], so the hierarchy is unchanged."""
    return _blend(semantic, np.asarray(continues, dtype=float), weight)


def sighted_choices(sighted: np.ndarray | None, open_paths: np.ndarray) -> np.ndarray | None:
    """The neighbors to choose among when a sighting is to be followed: (n,) bool, those both
    ``sighted`` and with ``open_paths`` (both (n,) bool), or None when that tells nothing (no
    sightings, none of them open, or every open neighbor sighted)."""
    if sighted is None:
        return None
    open_paths = np.asarray(open_paths, dtype=bool)
    seen = np.asarray(sighted, dtype=bool) & open_paths
    return seen if seen.any() and not np.array_equal(seen, open_paths) else None


def semantic_is_decisive(scores: np.ndarray, min_ratio: float, min_spread: float) -> bool:
    """Whether scores (n,) in [0, 1] of the candidates single one out: at least two candidates,
    max / mean >= ``min_ratio`` and standard deviation >= ``min_spread`` (ApexNav's test,
    arXiv 2504.14478: semantics decide only when they discriminate, geometry otherwise)."""
    scores = np.nan_to_num(np.asarray(scores, dtype=float))
    if scores.size < 2 or scores.mean() <= 0:
        return False
    return bool(scores.max() / scores.mean() >= min_ratio and scores.std() >= min_spread)


def _blend(semantic: np.ndarray | None, term: np.ndarray, weight: float) -> np.ndarray:
    """(1 - weight) L + weight ``term``, both (n,) in [0, 1]; L = 0 when ``semantic`` is None, NaN counts 0."""
    base = np.zeros_like(term) if semantic is None else np.nan_to_num(np.asarray(semantic, dtype=float))
    return (1.0 - weight) * base + weight * term
