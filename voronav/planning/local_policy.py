"""FMM local policy (paper section 3.4): the agent's map, pose and a goal -> one discrete action.

Each :meth:`LocalPolicy.act` builds a traversible map on a crop, runs the Fast Marching
Method (scikit-fmm) out from the goal, takes as waypoint the lowest-field cell within
``step_cells`` of the agent (that the agent reaches in a straight line, else the cell that
far down the FMM path) and turns towards it or steps forward (the SemExp / L3MVN local
planner). The paper (3.4) gives only "FMM shortest path, nearest path point as objective".

Coordinates: map cells. The agent position is continuous ``(row, col)`` in cell units,
cell ``(i, j)`` covering ``[i, i + 1) x [j, j + 1)``, i.e. ``row = (z - z0) / cell_m``,
``col = (x - x0) / cell_m`` for a :class:`~voronav.geometry.grid.GridFrame`. Yaw in radians,
0 facing +row (+z), growing towards +col (TURN_RIGHT); forward = ``(cos yaw, sin yaw)`` in
``(row, col)``.

Traversible map: obstacles (collision marks among them) dilated by the agent radius are
blocked; cells the agent's centre visited are free again (it stood there) unless an obstacle
lies on them; the agent's own cell, and when that is blocked its footprint, is always free.
Unknown cells count as free (the maps have no "unknown obstacle").

Goal: the goal cells are the FMM's zero level set; the cells whose centre lies within
``reach_m`` of a goal cell centre (the goal zone) are unmasked even when blocked, so a goal
on an obstacle can be approached, and the goal is reached when the agent's cell is in the zone.

Crop: a path of length at most L from the agent to the goal lies inside the ellipse
``|c - agent| + dist(c, goal box) <= L``, so the FMM runs on that ellipse only. L starts
from a guess (``crop_ratio`` times the last distance to the same goal or the straight-line
distance, plus ``crop_extra_m``); an arrival time above L means the ellipse may have cut the
best path, so L grows until the ellipse covers the bounding window (explored area, agent
and goal plus ``margin_m``). Outside that window every cell is free, so reachability inside
it is exact. The proximity cost lowers the speed near obstacles (speed <= 1, so travel time
>= path length) and an arrival time <= L still proves the best path lies in the ellipse.
The FMM field is recomputed on every call (the map changes every step; a call whose FMM
inputs are the very bytes of the last one's takes its field), and the ellipse keeps the cost
proportional to the path, not to the explored area. The clearance to the obstacles is kept
map-wide and computed again only near obstacle cells that changed.

Stuck handling lives in :mod:`voronav.planning.recovery`: the policy's :class:`Recovery`
ends a goal with status ``stuck`` (repeated collisions, no motion, or no progress towards
the goal), breaks left/right oscillations and shrinks the radius during an escape.
Collision marks are the caller's map's obstacles (``SemanticMap.mark_collision``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.ma as ma
import skfmm
from scipy import ndimage

from voronav.geometry.masks import Box, bounding_box, box_slices, box_union, disk_cells, grow_box, read_only, shift_box
from voronav.geometry.pose import wrap_angle
from voronav.planning.recovery import Recovery, RecoveryConfig
from voronav.sim.actions import Action

GridPose = tuple[float, float, float]  # (row, col) continuous cells, yaw radians

# 8-neighbourhood for following the FMM field downhill.
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


class PlanStatus(str, Enum):
    """Outcome of one :meth:`LocalPolicy.act` call (compares equal to its string value)."""

    MOVING = "moving"  # action leads towards the goal
    REACHED = "reached"  # the agent's cell is within reach of the goal
    UNREACHABLE = "unreachable"  # the goal zone is not connected to the agent (or lies off the map)
    STUCK = "stuck"  # repeated collisions, no motion or no progress: choose another goal


@dataclass(frozen=True)
class LocalPolicyConfig:
    """Local policy parameters (SemExp / L3MVN defaults; lengths in metres, angles in degrees)."""

    cell_m: float = 0.05  # map cell edge
    agent_radius_m: float = 0.18  # obstacles are dilated by this
    step_cells: int = 5  # waypoint: lowest-field cell within this many cells of the agent (SemExp's step)
    goal_reached_m: float = 0.25  # default reach: goal reached when this close to a goal cell
    turn_deg: float = 30.0  # one TURN_LEFT / TURN_RIGHT; heading errors within half of it step forward
    keep_forward_deg: float = 30.0  # right after a forward step, errors up to this may keep going (see _steer)
    forward_m: float = 0.25  # one MOVE_FORWARD
    proximity_cost: bool = True  # slow the FMM front near obstacles so paths keep clear of walls
    proximity_m: float = 0.30  # clearance beyond the agent radius where the speed is back to 1
    min_speed: float = 0.25  # speed at zero clearance (travel time x4)
    crop_ratio: float = 1.5  # first ellipse for a goal: path length guess = ratio * straight-line distance
    crop_extra_m: float = 0.5  # added to that guess (and to the last arrival time on later calls)
    margin_m: float = 1.0  # free margin around the bounding window (explored area, agent, goal)

    def __post_init__(self) -> None:
        positive = {
            "cell_m": self.cell_m, "turn_deg": self.turn_deg, "forward_m": self.forward_m,
            "proximity_m": self.proximity_m, "crop_extra_m": self.crop_extra_m, "step_cells": self.step_cells,
        }
        for name, value in positive.items():
            if not value > 0:
                raise ValueError(f"LocalPolicyConfig.{name} must be > 0, got {value!r}")
        non_negative = {"agent_radius_m": self.agent_radius_m, "goal_reached_m": self.goal_reached_m,
                        "margin_m": self.margin_m, "keep_forward_deg": self.keep_forward_deg}
        for name, value in non_negative.items():
            if not value >= 0:
                raise ValueError(f"LocalPolicyConfig.{name} must be >= 0, got {value!r}")
        if not 0 < self.min_speed <= 1:
            raise ValueError(f"LocalPolicyConfig.min_speed must be in (0, 1], got {self.min_speed!r}")
        if not self.crop_ratio >= 1:
            raise ValueError(f"LocalPolicyConfig.crop_ratio must be >= 1, got {self.crop_ratio!r}")


@dataclass(frozen=True)
class PlanStep:
    """One decision. ``action`` is STOP unless ``status`` is ``moving``: STOP ends an ObjectNav
    episode, so a caller that only wanted a subgoal must pick the next goal instead of sending it."""

    action: Action
    status: PlanStatus
    waypoint: tuple[int, int] | None  # map cell the agent heads for (moving only)
    distance_m: float  # FMM arrival time at the agent, metres at full speed (= geodesic distance
    # to the goal cells without the proximity cost); straight-line distance when reached; inf when
    # unreachable; the last planned distance (or inf) when stuck
    reason: str = ""  # why a goal ended stuck (see Recovery.stuck_reason)


@dataclass
class ClearanceCache:
    """Clearance of the map cells to the obstacles, kept between calls (see
    :meth:`LocalPolicy._clearance`); (H, W) arrays. A valid cell's value follows from
    ``obstacle`` within ``reach_cells`` of it; each crop of ``obstacle`` is brought up to date
    before use, and the cells within reach of what changed become invalid."""

    reach_cells: int  # values are exact up to this many cells, and at least that (or inf) beyond
    obstacle: np.ndarray  # bool: the obstacles as last seen, on every crop looked at so far
    valid: np.ndarray  # bool: cells whose value follows from ``obstacle``
    clearance_m: np.ndarray  # float, metres


@dataclass
class LocalPolicyState:
    """What the policy remembers between calls (besides its :class:`Recovery`)."""

    shape: tuple[int, int]  # (H, W) of the maps it plans on
    goal_key: tuple | None = None  # identifies the current goal (goal box, cell count, reach)
    last_distance_m: float | None = None  # distance planned at the previous call for this goal
    fmm_key: tuple | None = None  # the inputs of the last FMM run (see LocalPolicy._fmm)
    fmm_field: np.ndarray | None = None  # its arrival times, read-only
    clearance: ClearanceCache | None = None  # made on first use


class LocalPolicy:
    """FMM local policy over a fixed-size (H, W) map; ``reset(shape)`` before each episode
    (or pass ``shape`` here). Not thread-safe: one per agent."""

    def __init__(self, config: LocalPolicyConfig | None = None, shape: tuple[int, int] | None = None,
                 recovery: RecoveryConfig | None = None) -> None:
        self.config = config or LocalPolicyConfig()
        self.recovery = Recovery(recovery, self.config.cell_m)
        self.state = LocalPolicyState((0, 0))
        if shape is not None:
            self.reset(shape)

    def reset(self, shape: tuple[int, int]) -> None:
        """Forget everything (new episode) for a map of ``shape`` (rows, cols)."""
        rows, cols = (int(n) for n in shape)
        if rows <= 0 or cols <= 0:
            raise ValueError(f"LocalPolicy map shape must be two positive sizes, got {shape!r}")
        self.state = LocalPolicyState((rows, cols))
        self.recovery.reset()

    def escape(self) -> None:
        """Plan with the reduced escape radius for a few calls (see :class:`Recovery`)."""
        self.recovery.escape()

    # ------------------------------------------------------------------ acting

    def act(
        self,
        obstacle: np.ndarray,
        visited: np.ndarray,
        goal: np.ndarray,
        agent_rc: tuple[float, float],
        yaw: float,
        *,
        window: tuple[slice, slice] | None = None,
        reach_m: float | None = None,
    ) -> PlanStep:
        """Next action towards ``goal``.

        obstacle : (H, W) bool, obstacle cells (undilated).
        visited : (H, W) bool, cells the agent's centre has occupied (its trajectory line; a
            footprint-wide trail would free cells next to walls the centre cannot use).
        goal : (H, W) bool mask of goal cells, or (K, 2) (row, col) goal cells (may lie off the
            map: those are dropped; none left -> ``unreachable``).
        agent_rc : continuous (row, col) of the agent, cells; yaw : heading, radians.
        window : optional (row slice, col slice) of the explored area (e.g.
            ``SemanticMap.explored_bbox()``); default: the bounding box of the obstacles.
        reach_m : goal reached within this distance, metres (default ``goal_reached_m``).

        Map content never raises (an agent on an obstacle, a goal off the map or boxed in
        give a status); wrong shapes or a non-finite pose raise ValueError. Each call counts
        down an escape (see :meth:`escape`).
        """
        try:
            return self._plan_step(obstacle, visited, goal, agent_rc, yaw, window, reach_m)
        finally:
            self.recovery.tick()

    def _plan_step(self, obstacle, visited, goal, agent_rc, yaw, window, reach_m) -> PlanStep:
        cfg, st = self.config, self.state
        shape = st.shape
        for name, a in (("obstacle", obstacle), ("visited", visited)):
            if np.shape(a) != shape:
                raise ValueError(f"LocalPolicy.act: {name} has shape {np.shape(a)}, expected the policy's map "
                                 f"shape {shape} (call reset(shape) for another map)")
        ar, ac, yaw = float(agent_rc[0]), float(agent_rc[1]), float(yaw)
        if not (math.isfinite(ar) and math.isfinite(ac) and math.isfinite(yaw)):
            raise ValueError(f"LocalPolicy.act: agent pose must be finite, got rc={agent_rc!r}, yaw={yaw!r}")
        reach = cfg.goal_reached_m if reach_m is None else float(reach_m)
        if not reach >= 0:
            raise ValueError(f"LocalPolicy.act: reach_m must be >= 0, got {reach_m!r}")
        agent = (math.floor(ar), math.floor(ac))
        goal_rc = _goal_cells(goal, shape)
        if not (0 <= agent[0] < shape[0] and 0 <= agent[1] < shape[1]) or len(goal_rc) == 0:
            return PlanStep(Action.STOP, PlanStatus.UNREACHABLE, None, math.inf)
        goal_box = (int(goal_rc[:, 0].min()), int(goal_rc[:, 0].max()) + 1,
                    int(goal_rc[:, 1].min()), int(goal_rc[:, 1].max()) + 1)
        key = (goal_box, len(goal_rc), reach)
        if key != st.goal_key:  # the crop guess only holds for the same goal
            st.goal_key, st.last_distance_m = key, None

        self.recovery.note_position((ar, ac))
        straight_m = float(np.hypot(goal_rc[:, 0] - agent[0], goal_rc[:, 1] - agent[1]).min()) * cfg.cell_m
        if straight_m <= reach:
            return self._finish(PlanStatus.REACHED, straight_m)
        reason = self.recovery.stuck_reason()
        if reason is not None:
            return self._finish(PlanStatus.STUCK, st.last_distance_m or math.inf, reason)

        bounds = self._bounds(obstacle, window, agent, goal_box)
        plan = self._plan(obstacle, visited, goal_rc, goal_box, bounds, agent, straight_m, reach)
        if plan is None:
            return PlanStep(Action.STOP, PlanStatus.UNREACHABLE, None, math.inf)
        dist, box, start = plan
        st.last_distance_m = distance_m = float(dist[start[0] - box[0], start[1] - box[2]])
        self.recovery.note_distance(distance_m)
        waypoint = self._waypoint(dist, box, start, (ar, ac))
        action = self._steer(waypoint, (ar, ac), yaw, lambda: self._forward_gain(dist, box, (ar, ac), yaw))
        return PlanStep(action, PlanStatus.MOVING, waypoint, distance_m)

    # ------------------------------------------------------------------ internals

    def distance_from(self, obstacle: np.ndarray, visited: np.ndarray, agent_rc: tuple[float, float], *,
                      window: tuple[slice, slice] | None = None) -> np.ndarray:
        """(H, W) path distance in metres from the agent over the traversible map that :meth:`act`
        plans on (obstacles dilated by the radius, collision marks, visited cells free), inf
        where unreachable or outside the crop (the explored ``window`` plus margin)."""
        cfg, shape = self.config, self.state.shape
        agent = (math.floor(agent_rc[0]), math.floor(agent_rc[1]))
        out = np.full(shape, np.inf)
        if not (0 <= agent[0] < shape[0] and 0 <= agent[1] < shape[1]):
            return out
        box = self._bounds(obstacle, window, agent, (agent[0], agent[0] + 1, agent[1], agent[1] + 1))
        trav, _ = self._traversible(obstacle, visited, box, agent)
        seeds = np.zeros_like(trav)
        seeds[agent[0] - box[0], agent[1] - box[2]] = True
        out[box[0]:box[1], box[2]:box[3]] = fmm_distance(seeds, trav | seeds, cfg.cell_m)
        return out

    def _finish(self, status: PlanStatus, distance_m: float, reason: str = "") -> PlanStep:
        """End the goal (reached or stuck): the next goal starts with a fresh history."""
        self.recovery.end_goal()
        self.state.goal_key, self.state.last_distance_m = None, None
        return PlanStep(Action.STOP, status, None, distance_m, reason)

    def _bounds(self, obstacle: np.ndarray, window: tuple[slice, slice] | None, agent: tuple[int, int],
                goal_box: Box) -> Box:
        """Bounding window: explored area (or obstacles), agent and goal, plus margin."""
        h, w = self.state.shape
        box = box_union((agent[0], agent[0] + 1, agent[1], agent[1] + 1), goal_box)
        if window is not None:
            rs, cs = (s.indices(n) for s, n in zip(window, (h, w)))
            if rs[1] > rs[0] and cs[1] > cs[0]:
                box = box_union(box, (rs[0], rs[1], cs[0], cs[1]))
        else:
            box = box_union(box, bounding_box(obstacle))
        m = math.ceil(self.config.margin_m / self.config.cell_m) + 2  # +2: a free ring even with zero margin
        return grow_box(box, m, (h, w))

    def _plan(self, obstacle, visited, goal_rc, goal_box, bounds, agent, straight_m, reach):
        """(field, box, start): the FMM arrival time (metres, inf where not reached) on the crop
        ``box`` and the map cell the path starts from; None when the goal is unreachable."""
        cfg, st = self.config, self.state
        # the last arrival time to this goal is a good guess (the agent moved one step at most since)
        guess = cfg.crop_ratio * straight_m if st.last_distance_m is None else max(st.last_distance_m, straight_m)
        length_m = guess + cfg.crop_extra_m
        connectivity_checked = False
        while True:
            box, ellipse = _ellipse_crop(bounds, agent, goal_box, length_m / cfg.cell_m)
            trav, speed = self._traversible(obstacle, visited, box, agent)
            zone, seeds = self._zone(goal_rc, goal_box, box, reach)
            domain = (trav | zone) & ellipse if ellipse is not None else trav | zone
            dist = self._fmm(seeds, domain, speed)
            start = self._start(dist, box, agent)
            d_start = math.inf if start is None else float(dist[start[0] - box[0], start[1] - box[2]])
            if ellipse is None or d_start <= length_m:
                break
            if math.isinf(d_start) and not connectivity_checked:  # a finite time proves a path
                if not self._connected(obstacle, visited, goal_rc, goal_box, bounds, agent, reach):
                    return None
                connectivity_checked = True
            # a finite arrival time bounds the best path, so an ellipse of that size holds it;
            # the extra keeps the growth finite against the FMM's rounding
            length_m = min(2.0 * length_m, d_start + cfg.crop_extra_m)
        return None if start is None else (dist, box, start)

    def _fmm(self, seeds: np.ndarray, domain: np.ndarray, speed: np.ndarray | None) -> np.ndarray:
        """Read-only :func:`fmm_distance` on the crop; the last field is given again when its inputs
        are the same bytes (a turn in place where the map near the path did not change)."""
        key = (seeds.shape, seeds.tobytes(), domain.tobytes(), None if speed is None else speed.tobytes())
        st = self.state
        if key != st.fmm_key:
            field = fmm_distance(seeds, domain, self.config.cell_m, speed)
            field.flags.writeable = False
            st.fmm_key, st.fmm_field = key, field
        return st.fmm_field

    @property
    def _radius_m(self) -> float:
        """The clearance the planner demands now (metres)."""
        cfg = self.config
        return cfg.agent_radius_m * self.recovery.radius_scale

    def _traversible(self, obstacle, visited, box: Box, agent: tuple[int, int]):
        """(trav, speed) on ``box``: bool traversible cells and the FMM speed (None without the
        proximity cost), from the clearance of every cell to the obstacles."""
        cfg = self.config
        r0, r1, c0, c1 = box
        clearance = self._clearance(obstacle, box, agent)
        # visited cells stay free (the agent stood there) unless an obstacle or collision mark is on them
        trav = (clearance >= self._radius_m) | (np.asarray(visited[r0:r1, c0:c1], bool) & (clearance > 0))
        ai, aj = agent[0] - r0, agent[1] - c0
        if 0 <= ai < r1 - r0 and 0 <= aj < c1 - c0 and not trav[ai, aj]:
            # the agent stands here (next to an obstacle or a collision mark): free its footprint
            rows, cols = disk_cells(agent, self._radius_m / cfg.cell_m, box)
            rows, cols = rows - r0, cols - c0
            trav[rows, cols] |= clearance[rows, cols] > 0
            trav[ai, aj] = True
        speed = None
        if cfg.proximity_cost:
            speed = np.clip((clearance - self._radius_m) / cfg.proximity_m, cfg.min_speed, 1.0)
        return trav, speed

    def _clearance(self, obstacle, box: Box, agent: tuple[int, int]) -> np.ndarray:
        """(h, w) metres from each cell of ``box`` to the nearest obstacle cell, the agent's
        footprint excluded (its body fills it, so obstacles mapped there are noise); read-only
        (a view of the cache). Exact up to ``e`` cells, at least that or inf beyond:
        ``e`` is the radius plus the proximity and a cell more, so every threshold in
        :meth:`_traversible` (> 0, >= radius, full speed) answers the same there.

        With no obstacle under the footprint the values come from the map-wide
        :class:`ClearanceCache`: a cell is computed again only when an obstacle within ``e``
        of it changed or it never was (the map grows a few cells a step, mostly off the crop)."""
        cfg, st = self.config, self.state
        h, w = st.shape
        r0, r1, c0, c1 = box
        e = math.ceil((self._radius_m + cfg.proximity_m) / cfg.cell_m) + 1
        g0, g1, h0, h1 = grown = grow_box(box, e, st.shape)
        rows, cols = disk_cells(agent, self._radius_m / cfg.cell_m, grown)
        if obstacle[rows, cols].any():  # cleared for this call only: computed apart
            occupied = np.array(obstacle[g0:g1, h0:h1], bool)
            occupied[rows - g0, cols - h0] = False
            return _clearance_m(occupied, shift_box(box, -g0, -h0), cfg.cell_m)
        cache = st.clearance
        if cache is None or cache.reach_cells != e:
            cache = st.clearance = ClearanceCache(e, np.zeros((h, w), bool), np.zeros((h, w), bool), np.empty((h, w)))
        seen = np.asarray(obstacle[g0:g1, h0:h1], bool)
        changed = seen != cache.obstacle[g0:g1, h0:h1]
        if changed.any():
            cache.obstacle[g0:g1, h0:h1] = seen
            q0, q1, p0, p1 = grow_box(shift_box(bounding_box(changed), g0, h0), e, st.shape)
            cache.valid[q0:q1, p0:p1] = False
        stale = ~cache.valid[r0:r1, c0:c1]
        if stale.any():
            todo = shift_box(bounding_box(stale), r0, c0)
            around = grow_box(todo, e, st.shape)
            cache.clearance_m[box_slices(todo)] = _clearance_m(cache.obstacle[box_slices(around)],
                                                               shift_box(todo, -around[0], -around[2]), cfg.cell_m)
            cache.valid[box_slices(todo)] = True
        return read_only(cache.clearance_m[r0:r1, c0:c1])

    def _zone(self, goal_rc: np.ndarray, goal_box: Box, box: Box, reach: float) -> tuple[np.ndarray, np.ndarray]:
        """(zone, goal) bool on ``box``: cells whose centre is within ``reach`` metres of a goal cell
        centre, and the goal cells."""
        cell = self.config.cell_m
        n = math.floor(reach / cell)
        r0, r1, c0, c1 = box
        zone = np.zeros((r1 - r0, c1 - c0), bool)
        goal = zone.copy()
        # goal cells that can reach into the box, on their own little grid
        g0, g1 = max(goal_box[0], r0 - n), min(goal_box[1], r1 + n)
        h0, h1 = max(goal_box[2], c0 - n), min(goal_box[3], c1 + n)
        if g1 <= g0 or h1 <= h0:
            return zone, goal
        near = goal_rc[(goal_rc[:, 0] >= g0) & (goal_rc[:, 0] < g1) & (goal_rc[:, 1] >= h0) & (goal_rc[:, 1] < h1)]
        if len(near) == 0:
            return zone, goal
        s0, s1, t0, t1 = max(g0 - n, r0), min(g1 + n, r1), max(h0 - n, c0), min(h1 + n, c1)
        if s1 <= s0 or t1 <= t0:
            return zone, goal
        # goal mask on the goal box grown by the reach (covers s0:s1, t0:t1)
        q0, p0 = g0 - n, h0 - n
        mask = np.zeros((g1 - g0 + 2 * n, h1 - h0 + 2 * n), bool)
        mask[near[:, 0] - q0, near[:, 1] - p0] = True
        within = ndimage.distance_transform_edt(~mask) * cell <= reach
        zone[s0 - r0:s1 - r0, t0 - c0:t1 - c0] = within[s0 - q0:s1 - q0, t0 - p0:t1 - p0]
        goal[s0 - r0:s1 - r0, t0 - c0:t1 - c0] = mask[s0 - q0:s1 - q0, t0 - p0:t1 - p0]
        return zone, goal

    def _start(self, dist: np.ndarray, box: Box, agent: tuple[int, int]) -> tuple[int, int] | None:
        """Map cell the path starts from: the agent's own cell when the FMM reached it, else the
        lowest reached cell within ``step_cells`` (the agent stands in an isolated pocket)."""
        r0, c0 = box[0], box[2]
        ai, aj = agent[0] - r0, agent[1] - c0
        if np.isfinite(dist[ai, aj]):
            return agent
        n = self.config.step_cells
        i0, j0 = max(ai - n, 0), max(aj - n, 0)
        sub = dist[i0:ai + n + 1, j0:aj + n + 1]
        sub = np.where(_disk_window(n, ai - i0, aj - j0, sub.shape), sub, np.inf)
        k = int(np.argmin(sub))
        if not np.isfinite(sub.flat[k]):
            return None
        i, j = np.unravel_index(k, sub.shape)
        return int(i0 + i + r0), int(j0 + j + c0)

    def _waypoint(self, dist: np.ndarray, box: Box, start: tuple[int, int],
                  agent_rc: tuple[float, float]) -> tuple[int, int]:
        """Lowest-field cell within ``step_cells`` of the agent, among the cells its pocket of the
        window connects to ``start`` (so never across a thin wall or collision mark), when the
        straight segment to it stays on reached cells (so corners are not cut); else the cell
        ``step_cells`` down the FMM path."""
        n = self.config.step_cells
        r0, c0 = box[0], box[2]
        ai, aj = math.floor(agent_rc[0]) - r0, math.floor(agent_rc[1]) - c0
        i0, j0 = max(ai - n, 0), max(aj - n, 0)
        sub = dist[i0:ai + n + 1, j0:aj + n + 1]
        disk = _disk_window(n, ai - i0, aj - j0, sub.shape)
        reached = np.isfinite(sub) & disk
        if not np.array_equal(reached, disk):  # else all of the (connected) disk is start's pocket
            labels, _ = ndimage.label(reached)
            reached = labels == labels[start[0] - r0 - i0, start[1] - c0 - j0]
        k = int(np.argmin(np.where(reached, sub, np.inf)))
        i, j = np.unravel_index(k, sub.shape)
        best = (int(i0 + i), int(j0 + j))
        # sample the segment from the agent to the cell centre at half-cell steps
        pr, pc = agent_rc[0] - r0, agent_rc[1] - c0
        t = _samples(1.0, 2 * n + 2)
        rows = np.floor(pr + t * (best[0] + 0.5 - pr)).astype(int)
        cols = np.floor(pc + t * (best[1] + 0.5 - pc)).astype(int)
        if np.isfinite(dist[rows, cols]).all():
            return best[0] + r0, best[1] + c0
        return self._descend(dist, box, start, (ai + r0, aj + c0))

    def _descend(self, dist: np.ndarray, box: Box, start: tuple[int, int], agent: tuple[int, int]) -> tuple[int, int]:
        """Follow the field downhill from ``start`` until ``step_cells`` from the agent or a goal cell."""
        n = self.config.step_cells
        r0, c0 = box[0], box[2]
        h, w = dist.shape
        i, j = start[0] - r0, start[1] - c0
        ai, aj = agent[0] - r0, agent[1] - c0
        for _ in range(4 * n):  # diagonal steps cover more ground, so this always suffices
            here = dist[i, j]
            if here == 0.0 or (i - ai) ** 2 + (j - aj) ** 2 >= n * n:
                break
            best, bi, bj = here, i, j
            for di, dj in _NEIGHBOURS:
                y, x = i + di, j + dj
                if 0 <= y < h and 0 <= x < w and dist[y, x] < best:
                    best, bi, bj = dist[y, x], y, x
            if (bi, bj) == (i, j):
                break
            i, j = bi, bj
        return int(i + r0), int(j + c0)

    def _connected(self, obstacle, visited, goal_rc, goal_box, bounds: Box, agent, reach) -> bool:
        """Whether the goal zone shares a 4-connected traversible component (the FMM's
        neighbourhood) with the agent's cell or a traversible cell within ``step_cells`` of it."""
        trav, _ = self._traversible(obstacle, visited, bounds, agent)
        zone, _ = self._zone(goal_rc, goal_box, bounds, reach)
        labels, _ = ndimage.label(trav | zone)
        n = self.config.step_cells
        ai, aj = agent[0] - bounds[0], agent[1] - bounds[2]
        near = labels[max(ai - n, 0):ai + n + 1, max(aj - n, 0):aj + n + 1]
        mine = np.unique(near[near > 0])
        return bool(np.isin(labels[zone], mine).any())

    def _forward_gain(self, dist: np.ndarray, box: Box, agent_rc: tuple[float, float], yaw: float) -> float:
        """How much a forward step would lower the field (metres); -inf when the straight step
        leaves the reached cells of the crop."""
        cfg = self.config
        n = cfg.forward_m / cfg.cell_m
        t = _samples(n, math.ceil(2 * n) + 1)  # half-cell samples
        rows = np.floor(agent_rc[0] - box[0] + t * math.cos(yaw)).astype(int)
        cols = np.floor(agent_rc[1] - box[2] + t * math.sin(yaw)).astype(int)
        h, w = dist.shape
        if rows.min() < 0 or rows.max() >= h or cols.min() < 0 or cols.max() >= w:
            return -math.inf
        values = dist[rows, cols]
        if not np.isfinite(values).all():
            return -math.inf
        return float(values[0] - values[-1])

    def _steer(self, waypoint: tuple[int, int], agent_rc: tuple[float, float], yaw: float,
               forward_gain: Callable[[], float]) -> Action:
        """Step forward when the heading error to the waypoint's centre is within half a turn, or,
        right after a forward step, within ``keep_forward_deg`` while the straight step stays on
        reached cells and gains at least ``forward_m * cos(keep_forward_deg)`` (so a goal between
        two headings costs a turn now and then, not every other step); else turn towards it.
        After ``oscillation_turns`` alternating turns keep turning the same way until aligned.
        ``forward_gain`` gives the forward gain in metres (:meth:`_forward_gain`), asked only when it decides."""
        cfg = self.config
        error = wrap_angle(math.atan2(waypoint[1] + 0.5 - agent_rc[1], waypoint[0] + 0.5 - agent_rc[0]) - yaw)
        keep = math.radians(cfg.keep_forward_deg)
        recent = self.recovery.state.actions
        keep_going = (bool(recent) and recent[-1] == Action.MOVE_FORWARD and abs(error) <= keep
                      and forward_gain() >= cfg.forward_m * math.cos(keep))
        if abs(error) <= math.radians(cfg.turn_deg) / 2 or keep_going:
            action = Action.MOVE_FORWARD
        else:
            action = Action.TURN_RIGHT if error > 0 else Action.TURN_LEFT
        return self.recovery.break_oscillation(action)


@functools.lru_cache(maxsize=16)  # one (n, clipping) per agent position class, asked every step
def _disk_window(n: int, ai: int, aj: int, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) = ``shape`` bool, read-only: the cells of a window within ``n`` cells of its cell
    ``(ai, aj)`` (the disk around the agent, clipped where the window is)."""
    ii, jj = np.ogrid[:shape[0], :shape[1]]
    out = (ii - ai) ** 2 + (jj - aj) ** 2 <= n * n
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=4)
def _samples(stop: float, num: int) -> np.ndarray:
    """Read-only ``np.linspace(0, stop, num)`` (the sample positions along a segment)."""
    out = np.linspace(0.0, stop, num)
    out.flags.writeable = False
    return out


def _clearance_m(occupied: np.ndarray, inner: Box, cell_m: float) -> np.ndarray:
    """Metres from each cell of the ``inner`` box of ``occupied`` ((h, w) bool) to its nearest
    occupied cell; inf when there is none."""
    r0, r1, c0, c1 = inner
    if not occupied.any():  # the transform of an array without zeros is meaningless
        return np.full((r1 - r0, c1 - c0), np.inf)
    return ndimage.distance_transform_edt(~occupied)[r0:r1, c0:c1] * cell_m


def _goal_cells(goal: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """(K, 2) int (row, col) goal cells on the map, from a (H, W) bool mask or (K, 2) cells."""
    goal = np.asarray(goal)
    if goal.size == 0:
        return np.zeros((0, 2), int)
    if goal.dtype == bool:
        if goal.shape != shape:
            raise ValueError(f"LocalPolicy.act: goal mask has shape {goal.shape}, expected {shape}")
        # one pass over the map, then only the rows with goal cells (in row-major order, as np.argwhere)
        rows = np.flatnonzero(goal.any(axis=1))
        i, cols = np.divmod(np.flatnonzero(goal[rows]), shape[1])
        return np.stack((rows[i], cols), axis=1)
    if goal.ndim != 2 or goal.shape[1] != 2 or not np.issubdtype(goal.dtype, np.number):
        raise ValueError(f"LocalPolicy.act: goal must be a {shape} bool mask or (K, 2) cells, "
                         f"got {goal.dtype} array of shape {goal.shape}")
    goal = goal[np.isfinite(goal).all(axis=1)]
    cells = np.floor(goal).astype(int)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < shape[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < shape[1])
    return cells[inside]


def _ellipse_crop(bounds: Box, agent: tuple[int, int], goal_box: Box, length_cells: float):
    """(box, mask): bounding box of the cells c with |c - agent| + dist(c, goal box) <= length
    (cells, plus 2 cells of slack for the FMM stencil) inside ``bounds``, and that region on the
    box; mask None when it covers all of ``bounds`` (nothing left to grow)."""
    slack = length_cells + 2.0
    ar, ac = agent
    gr, gc = (goal_box[0] + goal_box[1] - 1) / 2, (goal_box[2] + goal_box[3] - 1) / 2
    # the region lies in the ellipse with foci agent and goal-box centre and string
    # slack + half the box diagonal, whose bounding box has a closed form
    a = (slack + 0.5 * math.hypot(goal_box[1] - 1 - goal_box[0], goal_box[3] - 1 - goal_box[2])) / 2
    f = 0.5 * math.hypot(gr - ar, gc - ac)
    b = math.sqrt(max(a * a - f * f, 0.0))
    ur, uc = ((gr - ar) / (2 * f), (gc - ac) / (2 * f)) if f > 0 else (1.0, 0.0)
    hr, hc = math.hypot(a * ur, b * uc), math.hypot(a * uc, b * ur)
    mr, mc = (ar + gr) / 2, (ac + gc) / 2
    r0, r1, c0, c1 = bounds
    cand = (max(r0, math.floor(mr - hr)), min(r1, math.ceil(mr + hr) + 1),
            max(c0, math.floor(mc - hc)), min(c1, math.ceil(mc + hc) + 1))
    rows = np.arange(cand[0], cand[1], dtype=np.float32)[:, None]
    cols = np.arange(cand[2], cand[3], dtype=np.float32)[None, :]
    to_goal = np.hypot(np.maximum(np.maximum(goal_box[0] - rows, rows - (goal_box[1] - 1)), 0),
                       np.maximum(np.maximum(goal_box[2] - cols, cols - (goal_box[3] - 1)), 0))
    inside = np.hypot(rows - ar, cols - ac) + to_goal <= slack
    if cand == bounds and inside.all():
        return bounds, None
    rr, cc = np.flatnonzero(inside.any(axis=1)), np.flatnonzero(inside.any(axis=0))
    box = (cand[0] + int(rr[0]), cand[0] + int(rr[-1]) + 1, cand[2] + int(cc[0]), cand[2] + int(cc[-1]) + 1)
    return box, inside[rr[0]:rr[-1] + 1, cc[0]:cc[-1] + 1]


def fmm_distance(seeds: np.ndarray, domain: np.ndarray, dx: float, speed: np.ndarray | None = None) -> np.ndarray:
    """(h, w) arrival time (metres at speed 1; the path length without ``speed``) from the ``seeds``
    cells over the ``domain`` cells (both (h, w) bool), cells ``dx`` metres wide; inf where not reached."""
    seeds = seeds & domain
    if not seeds.any():
        return np.full(seeds.shape, np.inf)
    phi = ma.MaskedArray(np.where(seeds, 0.0, 1.0), mask=~domain)
    try:
        d = skfmm.distance(phi, dx=dx) if speed is None else skfmm.travel_time(phi, speed, dx=dx)
    except ValueError:  # skfmm refuses e.g. a domain without a front to march
        return np.full(seeds.shape, np.inf)
    if isinstance(d, ma.MaskedArray):  # skfmm masks the cells it did not reach
        d = d.filled(np.inf)
    return d
