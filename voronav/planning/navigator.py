"""The navigation loop every agent shares (paper appendix A.3, Algorithm 1).

Per step: map the observation; if the target category is on the map, approach it and
Stop once it is within ``stop_distance_m`` along free space; otherwise finish any pending
look-around (12 right turns), let the agent's :class:`GoalSelector` review the current
subgoal (Algorithm 1 line 16: re-decide on reaching a node of the current RVG; the
frontier baselines re-decide at a fixed interval), ask it for a subgoal when there is none,
and let the FMM local policy turn the subgoal into an action. Agents differ only in their
selector: random points, the nearest frontier, or RVG neighbor nodes chosen by the reward
hierarchy.

Every action is counted in one of four phases for the step breakdown of the results:
``lookaround`` (the turns of a LookAround), ``travel`` (towards exploration subgoals),
``approach`` (towards the target once it is on the map) and ``recovery`` (escape with a
reduced radius, and turning in place when no subgoal is left). The final Stop is not counted.

With ``floors`` (:mod:`voronav.planning.floors`, on for voronav-plus) the agent keeps one map
and exploration state per floor, sees stairs as ways to other floors and weighs them against
the rest of its floor at each decision; climbing is ``travel`` too.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import ndimage

from voronav.geometry.camera import CameraConfig
from voronav.geometry.masks import EIGHT, bounding_box, box_slices, disk_mask, grow_box, inflate
from voronav.geometry.pose import Pose, wrap_angle
from voronav.mapping.config import MapConfig
from voronav.mapping.semantic_map import SemanticMap
from voronav.perception.detector import Detector, detect_scored
from voronav.planning import floors as fl
from voronav.planning.agent_api import AgentStats
from voronav.planning.local_policy import LocalPolicy, LocalPolicyConfig, fmm_distance
from voronav.planning.plus import PlusConfig, lookaround_turns, sector_unexplored_m2
from voronav.planning.recovery import RecoveryConfig
from voronav.planning.target import Candidate, TargetConfig, TargetTracker
from voronav.sim.actions import Action

PHASES = ("lookaround", "travel", "approach", "recovery")


@dataclass(frozen=True)
class NavigatorConfig:
    """Behaviour of the shared loop (lengths in metres)."""

    look_around_turns: int = 12  # a full turn of 30 deg steps (Algorithm 2)
    target_min_cells: int = 3  # map cells of the target category before it counts as found
    # Stop when a mapped target cell is this close measured around the map's walls (geodesic,
    # so never through a wall; one sees over lower furniture). Success needs a Stop within
    # 0.1 m of a view point, and view points are navigable cells within 1 m of the object
    # measured around walls; mapped target cells lie on the object's surface, so 0.75 leaves
    # room for a cell of mapping error.
    stop_distance_m: float = 0.75
    max_goal_attempts: int = 4  # subgoals tried in one step before turning in place
    max_target_attempts: int = 3  # failed approaches to a target region before it is ignored
    revisit_radius_m: float = 0.5  # arriving this close to an earlier look-around skips a new one
    failed_radius_m: float = 0.5  # a subgoal that failed keeps new subgoals this far away
    record_frames: bool = False  # keep every RGB frame of the episode (for videos)

    def __post_init__(self) -> None:
        for name in ("stop_distance_m", "revisit_radius_m", "failed_radius_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"NavigatorConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("look_around_turns", "target_min_cells", "max_goal_attempts", "max_target_attempts"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"NavigatorConfig.{name} must be >= 1, got {getattr(self, name)!r}")


@dataclass
class Subgoal:
    """Where the agent is heading.

    mask: (H, W) bool goal cells on the map. kind: "node", "frontier", "random" or "target".
    cell: the (row, col) of a point subgoal (a node, a random point), None for regions.
    node: the RVG node id at the decision (ids change with the graph; ``cell`` is what is
    tracked). toward: the cell of the exploratory node a node subgoal leads to. reason: why the selector chose it.
    Floor-aware agents add kind "stairs": the cells of a staircase to climb. log: the selector's decision details
    (JSON values) for the decision log. origin_rc and step: the agent's cell and the step
    when it was chosen (set by the navigator).
    """

    mask: np.ndarray
    kind: str
    look_around_on_arrival: bool = False
    cell: tuple[int, int] | None = None
    node: int | None = None
    toward: tuple[int, int] | None = None
    reason: str = ""
    log: dict = field(default_factory=dict)
    origin_rc: tuple[int, int] | None = None
    step: int = 0
    stairs: fl.StairOption | None = None  # the staircase a "stairs" subgoal stands in front of


@dataclass
class SelectionContext:
    """What a selector may use to choose or review a subgoal."""

    map: SemanticMap
    policy: LocalPolicy
    pose: Pose
    agent_rc: tuple[int, int]
    target: str
    rng: np.random.Generator
    failed: np.ndarray  # (H, W) bool: cells near subgoals that proved unreachable
    panorama: list[tuple[float, dict]]  # (yaw, observation) of the last look-around, when taken here
    lookarounds: list[tuple[int, int]]  # map cells where the agent has looked around
    stats: AgentStats
    step: int  # agent steps so far in this episode
    first_decision: bool  # no subgoal has been chosen yet in this episode
    previous: Subgoal | None = None  # the last exploration subgoal (its direction, for continuing it)


class GoalSelector(Protocol):
    def choose(self, ctx: SelectionContext) -> Subgoal | None:
        """The next exploration subgoal, or None when this selector has nothing to offer."""

    def review(self, ctx: SelectionContext, subgoal: Subgoal) -> str | None:
        """Once per step while ``subgoal`` is pursued: "arrived" (treat as reached: look around
        and decide), "redecide" (choose again now) or None (keep going)."""


@dataclass
class _EpisodeMemory:
    target: str
    rng: np.random.Generator
    map: SemanticMap | None = None
    subgoal: Subgoal | None = None
    previous: Subgoal | None = None  # the last exploration subgoal
    look_around_left: int = 0
    look_around_action: Action = Action.TURN_RIGHT
    panorama: list = field(default_factory=list)
    lookarounds: list = field(default_factory=list)
    failed: np.ndarray | None = None
    ignored_target: np.ndarray | None = None
    target_failures: int = 0
    idle_turns: int = 0  # consecutive turns taken because no subgoal was left
    steps: int = 0
    frames: list = field(default_factory=list)  # RGB frames, when NavigatorConfig.record_frames
    last_pose: Pose | None = None
    last_action: int | None = None
    stats: AgentStats = field(default_factory=AgentStats)
    # floor-aware agents: the floor it is on (index into floor_elevations, metres), the
    # other floors' states (_FLOOR_FIELDS), staircases that failed, a climb under way
    floor: int = 0
    floor_elevations: list = field(default_factory=list)
    floor_states: dict = field(default_factory=dict)
    stairs_failed: np.ndarray | None = None
    transit: fl.Transit | None = None
    level: bool = True  # the last forward move that moved the agent kept its height
    floor_since: int = 0  # the step the agent arrived on its floor
    step_off: int = 0  # forward moves left to step off the stairs it arrived by


# What each floor has of its own (swapped in and out as the agent changes floors).
_FLOOR_FIELDS = ("map", "subgoal", "previous", "panorama", "lookarounds", "failed", "ignored_target", "target_failures",
                 "idle_turns", "stairs_failed")


class Navigator:
    """An ObjectNav agent: the shared loop with one goal selector (see module doc)."""

    def __init__(self, name: str, selector: GoalSelector, detector: Detector, camera: CameraConfig,
                 map_config: MapConfig, policy_config: LocalPolicyConfig, config: NavigatorConfig,
                 recovery_config: RecoveryConfig | None = None, plus: PlusConfig | None = None,
                 target: TargetConfig | None = None, floors: fl.FloorsConfig | None = None):
        self.name = name
        self.selector = selector
        self.detector = detector
        self.camera = camera
        self.map_config = map_config
        self.config = config
        self.policy = LocalPolicy(policy_config, recovery=recovery_config)
        self.plus = plus  # voronav-plus's sector look-around (None: the paper's full turn)
        self.floors = floors  # floor-aware navigation (None: one 2D map, as the paper's agents)
        if floors is not None and not {fl.UP, fl.DOWN} <= set(map_config.walkable):
            raise ValueError("Navigator: floor-aware navigation needs the map categories 'stairs up' and "
                             "'stairs down', walkable (see voronav.planning.agents.make_agent)")
        # How detections of the target become a goal and a Stop (voronav.planning.target).
        self.target = target or TargetConfig(mode="first")
        if self.target.mode not in ("first", "verified"):
            raise ValueError(f"Navigator: agent.target.mode must be resolved to first or verified, got {self.target.mode!r}")
        self.tracker = (TargetTracker(self.target, camera, map_config.downscale)
                        if self.target.mode == "verified" else None)
        self.memory: _EpisodeMemory | None = None

    # -- Agent protocol ---------------------------------------------------------------------

    def reset(self, target_category: str, seed: int) -> None:
        if hasattr(self.detector, "reset"):  # detectors with per-episode randomness (noise models)
            self.detector.reset(seed)
        self.memory = _EpisodeMemory(target_category, np.random.default_rng(seed),
                                     look_around_left=self.config.look_around_turns)
        if self.tracker is not None:
            self.tracker.reset()

    @property
    def privileged(self) -> bool:
        """Whether the agent's scorer reads the true goals (the oracle): the harness then grants
        them each episode (:meth:`grant_oracle`) and marks its results ``privileged``."""
        return bool(getattr(getattr(self.selector, "scorer", None), "privileged", False))

    def load_models(self) -> None:
        """Load now what the agent would load at its first decision (an embedding scorer's
        sentence model), so that worker processes forked afterwards inherit it instead of each
        loading its own (:func:`voronav.eval.parallel.run_processes`)."""
        scorer = getattr(self.selector, "scorer", None)
        if scorer is None:
            return
        from voronav.reasoning.embedding_scorer import EmbeddingScorer

        if isinstance(scorer, EmbeddingScorer):
            scorer.encoder  # noqa: B018 (the property loads the model)

    def grant_oracle(self, oracle) -> None:
        """Hand the episode's :class:`voronav.sim.goals.GoalOracle` to a privileged scorer."""
        self.selector.scorer.set_oracle(oracle)

    def stats(self) -> AgentStats:
        m = self.memory
        if m.map is not None:
            maps = [m.map] if m.transit is None else [m.transit.origin_state["map"]]
            maps += [s["map"] for s in m.floor_states.values()]
            m.stats.explored_area_m2 = sum(sm.explored_area_m2() for sm in maps)
        return m.stats

    def act(self, observation: dict) -> int:
        m = self.memory
        pose = Pose(*(float(v) for v in observation["pose"]))
        if m.map is None:
            self._new_map(pose)
            m.floor_elevations = [pose.y]
        if self.floors is not None:
            self._track_floor(pose)
        if m.last_pose is not None and self.policy.recovery.observe_step(
                self._rcf(m.last_pose), self._rcf(pose), m.last_action):
            m.map.mark_collision(pose.x, pose.z, pose.yaw)  # before the update: the frame may not show it
        labels, confidence = detect_scored(self.detector, observation)
        if self.target.min_confidence > 0:
            labels = np.where(confidence >= self.target.min_confidence, labels, -1)
        depth = observation["depth"][..., 0]
        if self.floors is not None:
            cats = self.map_config.categories
            labels = fl.split_stairs(labels, depth, self.camera, pose.tilt, cats.index(fl.UP), cats.index(fl.DOWN),
                                     self.floors.down_below_m, self.map_config.downscale)
        m.map.update(depth, pose, labels)
        if self.tracker is not None:
            self._track_target(observation, pose, labels, confidence)
        if self.config.record_frames:
            m.frames.append(observation["rgb"])
        action, phase = self._decide(observation, pose)
        if action != Action.STOP:
            setattr(m.stats, f"steps_{phase}", getattr(m.stats, f"steps_{phase}") + 1)
        m.steps += 1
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

    def _new_map(self, pose: Pose, config: MapConfig | None = None, climb: bool = False) -> None:
        """A fresh map centred on the agent, with its masks (an episode's start, a new floor, a
        ``climb``). A floor-aware agent's floor maps measure heights from the floor's elevation,
        a climb's from the agent's feet; the paper's agents keep one map that does the latter."""
        m = self.memory
        floor_y = pose.y if self.floors is not None and not climb else None
        m.map = SemanticMap.create(config or self.map_config, self.camera, pose.x, pose.z, floor_y)
        shape = m.map.grid.shape
        m.failed = np.zeros(shape, bool)
        m.ignored_target = np.zeros(shape, bool)
        m.stairs_failed = np.zeros(shape, bool)
        m.subgoal = m.previous = None
        m.panorama, m.lookarounds = [], []
        m.target_failures = m.idle_turns = 0
        self.policy.reset(shape)

    # -- floors (agent.floors) ---------------------------------------------------------------

    def _floor_state(self) -> dict:
        m = self.memory
        return {name: getattr(m, name) for name in _FLOOR_FIELDS}

    def _track_floor(self, pose: Pose) -> None:
        """Change floors when the agent stands level on another one (see voronav.planning.floors)."""
        m, f = self.memory, self.floors
        if m.last_pose is not None and fl.straight_m((pose.x, pose.z), (m.last_pose.x, m.last_pose.z)) > 0.1:
            m.level = abs(pose.y - m.last_pose.y) <= f.level_tolerance_m
        if not m.level:
            return  # on the stairs (turning there keeps the height too: only moves tell)
        home = m.floor if m.transit is None else m.transit.origin_floor
        if abs(pose.y - m.floor_elevations[home]) < f.level_change_m:
            if m.transit is not None and (m.transit.retreat or len(m.transit.moved) > 20) \
                    and abs(pose.y - m.floor_elevations[home]) <= f.down_below_m:
                self._abort_transit()  # back where the climb began
            return
        if m.transit is not None:
            t = m.transit
            if fl.stairs_ahead(m.map, pose.y, t.down):
                return  # on a landing
            if t.checked_y is None or abs(pose.y - t.checked_y) > f.level_tolerance_m:
                # Level with no stairs ahead in view: a floor, or a landing whose next flight
                # turns off to the side. A turn on the spot tells.
                t.checked_y, t.check_turns = pose.y, self.config.look_around_turns
                return
        k = fl.level_floor(m.floor_elevations, pose.y, f.level_change_m)
        if m.transit is None:
            m.floor_states[m.floor] = self._floor_state()
        elif k == m.transit.origin_floor:
            self._abort_transit()
            return
        else:  # the climb's map is dropped; the floor it left keeps its own
            m.floor_states[m.transit.origin_floor] = m.transit.origin_state
        m.transit = None
        if k is None:
            m.floor_elevations.append(pose.y)
            m.floor = len(m.floor_elevations) - 1
            self._new_map(pose)
        else:
            m.floor = k
            for name, value in m.floor_states.pop(k).items():
                setattr(m, name, value)
            m.subgoal = None
            self.policy.reset(m.map.grid.shape)
        m.map.open_walkable(False)
        m.floor_since = m.steps
        # off the stairs first: the planner sees them as an obstacle right behind the agent
        m.step_off = self.floors.step_off_moves
        # look around on arrival: the new floor's first view
        m.look_around_left, m.look_around_action = self.config.look_around_turns, Action.TURN_RIGHT
        m.stats.log.append({"step": m.steps, "pose": [pose.x, pose.z], "kind": "floor", "floor": m.floor,
                            "elevation_m": round(pose.y, 3)})

    def _start_transit(self, stairs: Subgoal, pose: Pose) -> None:
        """Begin climbing ``stairs`` (reached): the floor's state is kept, the climb maps on its own."""
        m = self.memory
        (approach, heading) = stairs.log["approach"]
        m.transit = fl.Transit(m.floor, self._floor_state(), (pose.x, pose.z), approach, heading, stairs.stairs.mask,
                               stairs.stairs.direction == fl.DOWN)
        # on the stairs the floors above and below are no drops: the climb maps without them
        self._new_map(pose, dataclasses.replace(self.map_config, drop_m=None), climb=True)
        m.map.open_walkable(True)
        m.look_around_left = 0

    def _abort_transit(self) -> None:
        """Give a climb up: back to the floor it left, its staircase marked failed there."""
        m = self.memory
        transit, m.transit = m.transit, None
        for name, value in transit.origin_state.items():
            setattr(m, name, value)
        m.stairs_failed |= transit.mask
        m.subgoal = None
        m.map.open_walkable(False)
        self.policy.reset(m.map.grid.shape)

    def _transit_step(self, pose: Pose) -> Action:
        """One step of a climb: toward the far end of the stairs on the climb's map, on past it."""
        m = self.memory
        m.transit.steps += 1
        if m.transit.check_turns > 0:  # looking around on a level spot (see _track_floor)
            m.transit.check_turns -= 1
            return Action.TURN_RIGHT
        if m.transit.aligned:  # a stall counts from the climb proper (lining up turns in place)
            m.transit.moved.append((pose.x, pose.z))
        goal = fl.transit_goal(m.map, m.transit.start_xz)
        blocked = m.last_action == Action.MOVE_FORWARD and m.last_pose is not None and fl.straight_m(
            (pose.x, pose.z), (m.last_pose.x, m.last_pose.z)) < 0.05
        t = m.transit
        if not t.aligned:  # first on the approach point, facing the stairs: climbs go in head on
            if fl.straight_m((pose.x, pose.z), t.approach_xz) > 0.2:  # within a step's reach
                row, col = m.map.world_to_cell(*t.approach_xz)
                near = disk_mask(m.map.grid.shape, (int(row), int(col)), 0.05 / m.map.grid.cell_m)
                step = self.policy.act(m.map.obstacle_mask(), m.map.trail_mask(), near, self._rcf(pose), pose.yaw,
                                       window=m.map.explored_bbox(), reach_m=0.0)
                if step.status == "moving":
                    return step.action
            error = wrap_angle(t.heading - pose.yaw)
            if abs(error) > math.radians(15):
                return Action.TURN_RIGHT if error > 0 else Action.TURN_LEFT
            t.aligned = True
        if t.down and pose.tilt > math.radians(-25):  # the steps down lie below the view
            return Action.LOOK_DOWN
        if t.retreat:
            row, col = m.map.world_to_cell(*t.start_xz)
            goal = disk_mask(m.map.grid.shape, (int(row), int(col)), 0.25 / m.map.grid.cell_m)
        if goal is not None and not goal[self._rc(pose)]:
            step = self.policy.act(m.map.obstacle_mask(), m.map.trail_mask(), goal, self._rcf(pose), pose.yaw,
                                   window=m.map.explored_bbox())
            if step.status == "moving":
                return step.action
        return Action.TURN_LEFT if blocked else Action.MOVE_FORWARD

    def _choose_floor(self, pose: Pose, subgoal: Subgoal | None) -> Subgoal | None:
        """``subgoal`` (the selector's choice on this floor) or a staircase (see voronav.planning.floors)."""
        m, f = self.memory, self.floors
        options = fl.stair_options(m.map, m.floor_elevations[m.floor], f.min_stair_cells, f.entrance_m, m.stairs_failed)
        if not options:
            return subgoal
        here = m.floor_elevations[m.floor]
        destinations = []
        for option in options:
            above = option.direction == fl.UP
            known = [k for k, e in enumerate(m.floor_elevations) if (e > here if above else e < here) and k != m.floor]
            k = min(known, key=lambda k: abs(m.floor_elevations[k] - here), default=None)
            destinations.append(None if k is None else m.floor_states[k]["map"])
        scorer = getattr(self.selector, "scorer", None)
        scores, log = None, {}
        if scorer is not None:
            result = scorer.score(m.target, fl.floor_contexts(m.map, pose, options, destinations))
            for name in ("llm_calls", "llm_tokens", "llm_fallbacks"):
                setattr(m.stats, name, getattr(m.stats, name) + getattr(result, name))
            m.stats.llm_prompt_tokens += result.prompt_tokens
            m.stats.llm_completion_tokens += result.completion_tokens
            scores = result.scores
            log = {"floor_scores": [round(float(v), 4) for v in scores]}
        distances = [fl.straight_m(o.xz, (pose.x, pose.z)) for o in options]
        pick = fl.choose_floor_option(scores, destinations, subgoal is not None, distances, f.semantic_margin,
                                      m.steps - m.floor_since >= f.floor_steps)
        if pick is None:
            return subgoal
        option = options[pick]
        way = "unexplored" if destinations[pick] is None else "explored"
        approach = fl.approach_point(m.map, option, f.approach_m)
        if approach is None:  # no free floor in front of it (yet)
            m.stairs_failed |= option.mask
            return subgoal
        row, col = (int(v) for v in m.map.world_to_cell(*approach[0]))
        log = {**log, "approach": [list(approach[0]), approach[1]]}
        # near it is enough: the climb turns to the stairs and walks in from there
        mask = disk_mask(m.map.grid.shape, (int(row), int(col)), 0.3 / m.map.grid.cell_m)
        return Subgoal(mask, "stairs", cell=(int(row), int(col)), reason=f"{option.direction} to an {way} floor"
                       + ("" if subgoal is not None else " (this floor is done)"), log=log, stairs=option)

    def _decide(self, observation: dict, pose: Pose) -> tuple[Action, str]:
        m = self.memory
        if m.transit is not None:
            t, f = m.transit, self.floors
            stalled = len(t.moved) >= f.transit_stall_steps and fl.straight_m(
                t.moved[-f.transit_stall_steps], (pose.x, pose.z)) < 0.1
            if stalled or t.steps >= f.transit_max_steps:
                if t.retreat or abs(pose.y - m.floor_elevations[t.origin_floor]) <= f.down_below_m:
                    self._abort_transit()  # given up where it began (or the way back failed too)
                else:  # given up on the stairs: walk back down (or up) to where the climb began first
                    t.retreat, t.steps, t.moved = True, 0, []
            if m.transit is not None:
                return self._transit_step(pose), "travel"
        if self.floors is not None and pose.tilt < -1e-3:  # looked down for a climb down: level again
            return Action.LOOK_UP, "travel"
        if m.step_off > 0:
            blocked = m.last_action == Action.MOVE_FORWARD and m.last_pose is not None and fl.straight_m(
                (pose.x, pose.z), (m.last_pose.x, m.last_pose.z)) < 0.05
            m.step_off = 0 if blocked else m.step_off - 1
            if not blocked:
                return Action.MOVE_FORWARD, "travel"
        target = self._target_goal()
        if target is None and m.subgoal is not None and m.subgoal.kind == "target":
            m.subgoal = None  # its candidates were all dropped
        if target is not None:
            m.stats.target_detected = True
            if target.mask[self._rc(pose)]:
                return self._at_target(pose), "approach"
            if m.subgoal is None or m.subgoal.kind != "target":
                self._set_subgoal(target, pose)
                m.look_around_left = 0
            else:
                m.subgoal.mask = target.mask  # the target region grows as more of it is seen
        if m.look_around_left > 0:
            if m.look_around_left == self.config.look_around_turns:
                m.lookarounds.append(self._rc(pose))
            m.look_around_left -= 1
            m.panorama.append((pose.yaw, observation))
            return m.look_around_action, "lookaround"
        action, phase = self._pursue_subgoal(observation, pose)
        if action is None and not self.policy.recovery.escaping:
            # Every subgoal failed: the mapped obstacles seem to box the agent in, though it
            # got here. Forget the collision marks (guesses) and plan with a smaller clearance
            # for a few steps.
            m.map.clear_collisions()
            self.policy.escape()
            action, phase = self._pursue_subgoal(observation, pose)
        if action is not None:
            m.idle_turns = 0
            return action, "recovery" if self.policy.recovery.escaping and phase == "travel" else phase
        # Nothing to go to: turn in place so new views may open the map up; after a full turn
        # that opened nothing, the reachable space is exhausted and the agent gives up.
        m.idle_turns += 1
        return (Action.STOP if m.idle_turns > self.config.look_around_turns else Action.TURN_RIGHT), "recovery"

    def _pursue_subgoal(self, observation: dict, pose: Pose) -> tuple[Action | None, str]:
        """The action towards the current subgoal and its phase, choosing new subgoals (up to
        ``max_goal_attempts``) as subgoals are reached, reviewed away or fail; (None, "") when
        no subgoal works."""
        m = self.memory
        for _ in range(self.config.max_goal_attempts):
            if m.subgoal is None:
                subgoal = self._choose(pose)
                if subgoal is None:
                    break
                self._set_subgoal(subgoal, pose)
            elif m.subgoal.kind not in ("target", "stairs"):
                verdict = self.selector.review(self._context(pose), m.subgoal)
                if verdict == "redecide":
                    m.subgoal = None
                    continue
                if verdict == "arrived":
                    finished, m.subgoal = m.subgoal, None
                    if self._arrive(finished, observation, pose):
                        return m.look_around_action, "lookaround"
                    continue
            # The target mask already holds the stop band: reaching it means reaching its cells.
            reach = 0.0 if m.subgoal.kind == "target" else None
            step = self.policy.act(m.map.obstacle_mask(), m.map.trail_mask(), m.subgoal.mask, self._rcf(pose), pose.yaw,
                                   window=m.map.explored_bbox(), reach_m=reach)
            if step.status == "moving":
                return step.action, "approach" if m.subgoal.kind == "target" else "travel"
            finished, m.subgoal = m.subgoal, None
            if step.status == "reached":
                if finished.kind == "target":
                    m.subgoal = finished  # still the goal while it is verified
                    return self._at_target(pose), "approach"
                if finished.kind == "stairs":
                    self._start_transit(finished, pose)
                    return self._transit_step(pose), "travel"
                if self._arrive(finished, observation, pose):
                    return m.look_around_action, "lookaround"
            elif finished.kind == "target":
                m.target_failures += 1
                if m.target_failures >= self.config.max_target_attempts:
                    m.ignored_target |= self._nearest_target_region(pose)
                    m.target_failures = 0
            else:
                self._block(finished)
                if finished.kind == "stairs":
                    m.stairs_failed |= finished.stairs.mask
        return None, ""

    def _set_subgoal(self, subgoal: Subgoal, pose: Pose) -> None:
        """Make ``subgoal`` current: its progress timeout starts now; logged for the decision log."""
        m = self.memory
        subgoal.origin_rc, subgoal.step = self._rc(pose), m.steps
        m.subgoal = subgoal
        if subgoal.kind != "target":
            m.previous = subgoal
        else:  # a target chase: where it heads, for the false-target count of the results
            rows, cols = np.nonzero(self._nearest_target_region(pose))
            if rows.size:
                x, z = m.map.grid.to_world(rows.mean(), cols.mean())
                m.stats.target_candidates_xz.append((float(x), float(z)))
        self.policy.recovery.begin_goal()
        m.stats.decisions += 1
        m.stats.log.append({"step": m.steps, "pose": [pose.x, pose.z], "kind": subgoal.kind,
                            "cell": None if subgoal.cell is None else list(subgoal.cell), "node": subgoal.node,
                            "reason": subgoal.reason, **subgoal.log})

    def _arrive(self, finished: Subgoal, observation: dict, pose: Pose) -> bool:
        """Arrival at an exploration subgoal: start a LookAround (True) unless the subgoal asks
        for none or one was already taken near here; with the sector look-around, only as
        many turns as face still unseen sectors (maybe none)."""
        m = self.memory
        if not finished.look_around_on_arrival or self._looked_around_near(pose):
            return False
        turns, direction = self.config.look_around_turns, +1
        if self.plus is not None and self.plus.sector_lookaround:
            unseen = sector_unexplored_m2(m.map.explored_mask(), m.map.obstacle_mask(), self._rcf(pose), pose.yaw,
                                          self.plus.sector_radius_m, m.map.grid.cell_m, self.config.look_around_turns)
            turns, direction = lookaround_turns(unseen, self.plus.sector_min_unexplored_m2)
        m.panorama = [(pose.yaw, observation)]
        m.lookarounds.append(self._rc(pose))
        if turns == 0:
            return False
        m.look_around_left = turns - 1
        m.look_around_action = Action.TURN_RIGHT if direction > 0 else Action.TURN_LEFT
        return True

    def _block(self, finished: Subgoal) -> None:
        """A subgoal failed: keep new subgoals ``failed_radius_m`` away from its cells (a node
        that shifts by a cell must not be proposed again)."""
        m = self.memory
        radius = self.config.failed_radius_m / m.map.grid.cell_m
        if finished.cell is not None:
            m.failed |= disk_mask(m.failed.shape, finished.cell, radius)
            return
        box = bounding_box(finished.mask)
        if box is None:
            return
        window = box_slices(grow_box(box, int(math.ceil(radius)) + 1, m.failed.shape))
        m.failed[window] |= inflate(finished.mask[window], radius)

    def _looked_around_near(self, pose: Pose, last_only: bool = False) -> bool:
        """Whether the agent already turned a full circle within ``revisit_radius_m`` of here
        (another turn there would see nothing new, so Algorithm 1's LookAround is skipped);
        ``last_only``: whether its latest look-around was here."""
        m, (row, col) = self.memory, self._rc(pose)
        radius = self.config.revisit_radius_m / m.map.grid.cell_m
        spots = m.lookarounds[-1:] if last_only else m.lookarounds
        return any(math.hypot(r - row, c - col) <= radius for r, c in spots)

    def _context(self, pose: Pose) -> SelectionContext:
        m = self.memory
        # Farsight views must face out from where the agent is now: only the last look-around's,
        # and only when it was taken here.
        panorama = m.panorama if self._looked_around_near(pose, last_only=True) else []
        return SelectionContext(m.map, self.policy, pose, self._rc(pose), m.target, m.rng, m.failed, panorama,
                                m.lookarounds, m.stats, m.steps, m.stats.decisions == 0, m.previous)

    def _choose(self, pose: Pose) -> Subgoal | None:
        subgoal = self.selector.choose(self._context(pose))
        return subgoal if self.floors is None else self._choose_floor(pose, subgoal)

    def _target_goal(self) -> Subgoal | None:
        """The stop band around the mapped target: cells within ``stop_distance_m`` of a target
        cell measured around the map's walls (None until enough of the target is on the map)."""
        m = self.memory
        box = m.map.explored_bbox()  # every category count lies inside it: no full-map scan per step
        found = m.map.category_mask(m.target, box) & ~m.ignored_target[box]
        if np.count_nonzero(found) < self.config.target_min_cells:
            return None
        cell_m = m.map.grid.cell_m
        rows, cols = np.nonzero(found)
        rows, cols = rows + box[0].start, cols + box[1].start
        pad = int(math.ceil(self.config.stop_distance_m / cell_m)) + 2
        r0, r1, c0, c1 = grow_box((rows.min(), rows.max() + 1, cols.min(), cols.max() + 1), pad, m.map.grid.shape)
        window = box_slices((r0, r1, c0, c1))
        seeds = np.zeros((r1 - r0, c1 - c0), bool)
        seeds[rows - r0, cols - c0] = True
        distance = fmm_distance(seeds, seeds | ~m.map.wall_mask(window), cell_m)
        mask = np.zeros(m.map.grid.shape, bool)
        mask[window] = distance <= self.config.stop_distance_m
        return Subgoal(mask, "target", reason="target on the map")

    def _nearest_target_region(self, pose: Pose) -> np.ndarray:
        """(H, W) bool: the connected region of target cells nearest the agent, the one a failed
        approach was heading for (other sightings of the category stay goals)."""
        m = self.memory
        cells = m.map.category_mask(m.target) & ~m.ignored_target
        labels, n = ndimage.label(cells, structure=EIGHT)
        if n == 0:
            return cells
        rows, cols = np.nonzero(labels)
        row, col = self._rc(pose)
        nearest = labels[rows, cols][np.argmin((rows - row) ** 2 + (cols - col) ** 2)]
        return labels == nearest

    def _at_target(self, pose: Pose) -> Action:
        """The action in the stop band of the mapped target: Stop (recording where) in the
        ``first`` mode or at a confirmed candidate, else the tracker's look at the candidate."""
        m = self.memory
        if self.tracker is not None:
            action, given_up = self.tracker.at_target(pose, m.last_action)
            if given_up is not None:
                self._mark_dropped(given_up)
            if action != Action.STOP:
                return action
        self._record_target_location()
        return Action.STOP

    def _track_target(self, observation: dict, pose: Pose, labels: np.ndarray, confidence: np.ndarray) -> None:
        """Verified mode: add this frame's detections of the target to the candidates' evidence
        and keep the places of dropped candidates off the map's target cells."""
        m = self.memory
        target = m.map.category_index(m.target)
        depth = observation["depth"][..., 0]
        for candidate in self.tracker.observe(labels, confidence, depth, target, pose):
            self._mark_dropped(candidate)

    def _mark_dropped(self, candidate: Candidate) -> None:
        """Mark a dropped candidate's place (``merge_radius_m`` around it) on the map as not
        the target, so that it is not chased again."""
        m = self.memory
        row, col = m.map.world_to_cell(float(candidate.xz[0]), float(candidate.xz[1]))
        m.ignored_target |= disk_mask(m.ignored_target.shape, (int(row), int(col)),
                                      self.target.merge_radius_m / m.map.grid.cell_m)
        m.stats.dropped_candidates += 1
        if m.subgoal is not None and m.subgoal.kind == "target":
            m.subgoal = None  # choose the next chase afresh (and count it)

    def _record_target_location(self) -> None:
        m = self.memory
        rows, cols = np.nonzero(m.map.category_mask(m.target) & ~m.ignored_target)
        x, z = m.map.grid.to_world(rows, cols)
        m.stats.target_world_xz = [(float(a), float(b)) for a, b in zip(x, z)]
