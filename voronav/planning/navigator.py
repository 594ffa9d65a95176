"""The navigation loop every agent shares (paper appendix A.3, Algorithm 1).

Per step: map the observation; if the target category is on the map, approach it and
Stop when close enough; otherwise finish any pending look-around (12 right turns), ask
the agent's :class:`GoalSelector` for a subgoal when there is none, and let the FMM local
policy turn the subgoal into an action. Agents differ only in their selector: random
points, the nearest frontier, or RVG neighbor nodes chosen by the reward hierarchy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import ndimage

from voronav.geometry.camera import CameraConfig
from voronav.geometry.pose import Pose
from voronav.mapping.config import MapConfig
from voronav.mapping.semantic_map import SemanticMap
from voronav.perception.detector import Detector
from voronav.sim.actions import Action
from voronav.planning.agent_api import AgentStats
from voronav.planning.local_policy import LocalPolicy, LocalPolicyConfig


@dataclass(frozen=True)
class NavigatorConfig:
    """Behaviour of the shared loop (lengths in metres)."""

    look_around_turns: int = 12  # a full turn of 30 deg steps (Algorithm 2)
    target_min_cells: int = 3  # map cells of the target category before it counts as found
    # Stop when the agent's centre is this close to a mapped target cell. Success needs a
    # Stop within 1 m of the object's footprint (Habitat view points); mapped target cells
    # lie on the object's surface, so any margin below 1 m is safe; 0.75 leaves room for a
    # cell of mapping error while letting the agent stop before furniture blocks it.
    stop_distance_m: float = 0.75
    max_goal_attempts: int = 4  # subgoals tried in one step before turning in place
    max_target_attempts: int = 3  # failed approaches to a target region before it is ignored
    revisit_radius_m: float = 0.5  # arriving this close to an earlier look-around skips a new one
    record_frames: bool = False  # keep every RGB frame of the episode (for videos)


@dataclass
class Subgoal:
    """Where the agent is heading: ``mask`` (H, W) bool goal cells on the map, ``kind``
    ("node", "frontier", "random", "target"), and whether to look around on arrival."""

    mask: np.ndarray
    kind: str
    look_around_on_arrival: bool = False
    info: dict = field(default_factory=dict)


@dataclass
class SelectionContext:
    """What a selector may use to choose the next subgoal."""

    map: SemanticMap
    policy: LocalPolicy
    pose: Pose
    agent_rc: tuple[int, int]
    target: str
    rng: np.random.Generator
    failed: np.ndarray  # (H, W) bool: cells of subgoals that proved unreachable
    panorama: list[tuple[float, dict]]  # (yaw, observation) of the last look-around
    lookarounds: list[tuple[int, int]]  # map cells where the agent has looked around
    stats: AgentStats


class GoalSelector(Protocol):
    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        """The next exploration subgoal, or None when this selector has nothing to offer."""


@dataclass
class _EpisodeMemory:
    target: str
    rng: np.random.Generator
    map: SemanticMap | None = None
    subgoal: Subgoal | None = None
    look_around_left: int = 0
    panorama: list = field(default_factory=list)
    lookarounds: list = field(default_factory=list)
    failed: np.ndarray | None = None
    ignored_target: np.ndarray | None = None
    target_failures: int = 0
    idle_turns: int = 0  # consecutive turns taken because no subgoal was left
    frames: list = field(default_factory=list)  # RGB frames, when NavigatorConfig.record_frames
    last_pose: Pose | None = None
    last_action: int | None = None
    stats: AgentStats = field(default_factory=AgentStats)


class Navigator:
    """An ObjectNav agent: the shared loop with one goal selector (see module doc)."""

    def __init__(self, name: str, selector: GoalSelector, detector: Detector, camera: CameraConfig,
                 map_config: MapConfig, policy_config: LocalPolicyConfig, config: NavigatorConfig):
        self.name = name
        self.selector = selector
        self.detector = detector
        self.camera = camera
        self.map_config = map_config
        self.config = config
        self.policy = LocalPolicy(policy_config)
        self.memory: _EpisodeMemory | None = None

    # -- Agent protocol ---------------------------------------------------------------------

    def reset(self, target_category: str, seed: int) -> None:
        if hasattr(self.detector, "reset"):  # detectors with per-episode randomness (noise models)
            self.detector.reset(seed)
        self.memory = _EpisodeMemory(target_category, np.random.default_rng(seed),
                                     look_around_left=self.config.look_around_turns)

    def stats(self) -> AgentStats:
        m = self.memory
        if m.map is not None:
            m.stats.explored_area_m2 = m.map.explored_area_m2()
        return m.stats

    def act(self, observation: dict) -> int:
        m = self.memory
        pose = Pose(*(float(v) for v in observation["pose"]))
        if m.map is None:
            m.map = SemanticMap.create(self.map_config, self.camera, pose.x, pose.z)
            shape = m.map.grid.shape
            m.failed = np.zeros(shape, bool)
            m.ignored_target = np.zeros(shape, bool)
            self.policy.reset(shape)
        if m.last_pose is not None:
            # The policy marks the patch ahead of a blocked forward step on its own collision map.
            self.policy.observe_step((*self._rcf(m.last_pose), m.last_pose.yaw), (*self._rcf(pose), pose.yaw),
                                     m.last_action)
        m.map.update(observation["depth"][..., 0], pose, self.detector.labels(observation))
        if self.config.record_frames:
            m.frames.append(observation["rgb"])
        action = self._decide(observation, pose)
        m.last_pose, m.last_action = pose, action
        return int(action)

    # -- the loop ---------------------------------------------------------------------------

    def _rc(self, pose: Pose) -> tuple[int, int]:
        """The map cell (row, col) holding the agent."""
        row, col = self._rcf(pose)
        return math.floor(row), math.floor(col)

    def _rcf(self, pose: Pose) -> tuple[float, float]:
        """The agent's continuous map position (row, col) in cells."""
        g = self.memory.map.grid
        return (pose.z - g.z0) / g.cell_m, (pose.x - g.x0) / g.cell_m

    def _decide(self, observation: dict, pose: Pose) -> Action:
        m = self.memory
        target = self._target_goal()
        if target is not None:
            m.stats.target_detected = True
            if target.mask[self._rc(pose)]:
                self._record_target_location()
                return Action.STOP
            if m.subgoal is None or m.subgoal.kind != "target":
                m.subgoal, m.look_around_left = target, 0
            else:
                m.subgoal.mask = target.mask  # the target region grows as more of it is seen
        if m.look_around_left > 0:
            if m.look_around_left == self.config.look_around_turns:
                m.lookarounds.append(self._rc(pose))
            m.look_around_left -= 1
            m.panorama.append((pose.yaw, observation))
            return Action.TURN_RIGHT
        action = self._pursue_subgoal(observation, pose)
        if action is None and self.policy.state.escape_left == 0:
            # Every subgoal failed: the mapped obstacles (and collision marks) seem to box the
            # agent in, though it got here. Plan with a smaller clearance for a few steps.
            self.policy.escape()
            action = self._pursue_subgoal(observation, pose)
        if action is not None:
            m.idle_turns = 0
            return action
        # Nothing to go to: turn in place so new views may open the map up; after a full turn
        # that opened nothing, the reachable space is exhausted and the agent gives up.
        m.idle_turns += 1
        return Action.STOP if m.idle_turns > self.config.look_around_turns else Action.TURN_RIGHT

    def _pursue_subgoal(self, observation: dict, pose: Pose) -> Action | None:
        """The action towards the current subgoal, choosing new ones (up to ``max_goal_attempts``)
        as subgoals are reached or fail; None when no subgoal works."""
        m = self.memory
        for _ in range(self.config.max_goal_attempts):
            if m.subgoal is None:
                m.subgoal = self._choose(pose)
                if m.subgoal is None:
                    break
            # The target mask already holds the stop band: reaching it means reaching its cells.
            reach = 0.0 if m.subgoal.kind == "target" else None
            step = self.policy.act(m.map.obstacle_mask(), m.map.trail_mask(), m.subgoal.mask, self._rcf(pose), pose.yaw,
                                   window=m.map.explored_bbox(), reach_m=reach)
            if step.status == "moving":
                return step.action
            finished, m.subgoal = m.subgoal, None
            if step.status == "reached":
                if finished.kind == "target":
                    self._record_target_location()
                    return Action.STOP
                if finished.look_around_on_arrival and not self._looked_around_near(pose):
                    m.look_around_left = self.config.look_around_turns - 1
                    m.panorama = [(pose.yaw, observation)]
                    m.lookarounds.append(self._rc(pose))
                    return Action.TURN_RIGHT
            elif finished.kind == "target":
                m.target_failures += 1
                if m.target_failures >= self.config.max_target_attempts:
                    m.ignored_target |= self._nearest_target_region(pose)
                    m.target_failures = 0
            else:
                m.failed |= finished.mask
        return None

    def _looked_around_near(self, pose: Pose, last_only: bool = False) -> bool:
        """Whether the agent already turned a full circle within ``revisit_radius_m`` of here
        (another turn there would see nothing new, so Algorithm 1's LookAround is skipped);
        ``last_only``: whether its latest look-around was here."""
        m, (row, col) = self.memory, self._rc(pose)
        radius = self.config.revisit_radius_m / m.map.grid.cell_m
        spots = m.lookarounds[-1:] if last_only else m.lookarounds
        return any(math.hypot(r - row, c - col) <= radius for r, c in spots)

    def _choose(self, pose: Pose) -> Subgoal | None:
        m = self.memory
        # Farsight views must face out from where the agent is now: only the last look-around's,
        # and only when it was taken here.
        panorama = m.panorama if self._looked_around_near(pose, last_only=True) else []
        ctx = SelectionContext(m.map, self.policy, pose, self._rc(pose), m.target, m.rng, m.failed, panorama,
                               m.lookarounds, m.stats)
        subgoal = self.selector.choose(ctx)
        if subgoal is not None:
            m.stats.decisions += 1
        return subgoal

    def _target_goal(self) -> Subgoal | None:
        """Goal cells near the mapped target (None until enough of it is on the map)."""
        m = self.memory
        cells = m.map.category_mask(m.target) & ~m.ignored_target
        if np.count_nonzero(cells) < self.config.target_min_cells:
            return None
        window = m.map.explored_bbox(margin_cells=int(math.ceil(self.config.stop_distance_m / m.map.grid.cell_m)) + 1)
        near = ndimage.distance_transform_edt(~cells[window]) * m.map.grid.cell_m <= self.config.stop_distance_m
        mask = np.zeros_like(cells)
        mask[window] = near
        return Subgoal(mask, "target")

    def _nearest_target_region(self, pose: Pose) -> np.ndarray:
        """(H, W) bool: the connected region of target cells nearest the agent, the one a failed
        approach was heading for (other sightings of the category stay goals)."""
        m = self.memory
        cells = m.map.category_mask(m.target) & ~m.ignored_target
        labels, n = ndimage.label(cells, structure=np.ones((3, 3), bool))
        if n == 0:
            return cells
        rows, cols = np.nonzero(labels)
        row, col = self._rc(pose)
        nearest = labels[rows, cols][np.argmin((rows - row) ** 2 + (cols - col) ** 2)]
        return labels == nearest

    def _record_target_location(self) -> None:
        m = self.memory
        rows, cols = np.nonzero(m.map.category_mask(m.target) & ~m.ignored_target)
        x, z = m.map.grid.to_world(rows, cols)
        m.stats.target_world_xz = [(float(a), float(b)) for a, b in zip(x, z)]
