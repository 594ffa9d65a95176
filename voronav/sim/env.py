"""Gymnasium-style ObjectNav environment over one house of the built-in simulator.

Observations follow Habitat's ObjectNav sensor names: ``rgb`` (H, W, 3) uint8,
``depth`` (H, W, 1) float32 metres (0 = no reading), ``semantic`` (H, W) int32 class
label ids (see :class:`~voronav.sim.categories.LabelVocabulary`), ``gps`` (2,) float32
(forward, right) metres from the episode start in the start's frame, ``compass`` (1,)
float32 heading change since the start in radians, positive to the left (Habitat's
sign), ``objectgoal`` (1,) int64 task category id, plus ``instance`` (H, W) int32 and
``pose`` (5,) float32 world (x, z, yaw, tilt, y): y is the elevation of the surface the
agent stands on (metres; the height Habitat's GPS sensor gives with ``dimensionality: 3``),
which in a multi-floor home tells the floor; 0 throughout a single-floor house.

In a multi-floor home the agent walks on the :class:`~voronav.sim.walkable.WalkableSurface`:
MoveForward climbs or descends stairs along their ramp as on Habitat's navmesh, the camera
follows, ``path_length`` counts metres walked in 3D and distances run across floors.

Frames cost what their readers read. Whoever builds the env may name the pixels read in
every frame (``pixels``, e.g. those the agent's map keeps, one per k x k block: see
:class:`~voronav.sim.renderer.PixelGrid`); each step then casts only their rays, the
frames' other pixels hold 0 (depth: no reading; semantic, instance: nothing hit) and rgb
is black, until a reader asks for more with :func:`frames_at` (the captioners, the image
detectors, the harness's sighting check). Those are cast then, from the observation's own
pose, so they equal a full frame's; rgb, read only as a whole image, comes with the whole
frame. ``EnvConfig.full_frames`` (or no ``pixels``) casts every pixel of every frame, rgb
included, instead; the results do not change.

Such partly cast frames are written into arrays the env keeps and reuses once nothing
outside it refers to them any more (no observation, array or view of theirs is held, see
:class:`FramePool`): a fresh 640x480 frame set costs more in page faults than its rays.
The frames of every observation are read-only arrays (copy one to change it).

Actions are Habitat's ids: 0 Stop, 1 MoveForward, 2 TurnLeft, 3 TurnRight, 4 LookUp,
5 LookDown. Another backend (Habitat) can implement the same reset/step contract.
"""

from __future__ import annotations

import copy
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import gymnasium
import numpy as np
from gymnasium import spaces

from voronav.geometry.camera import CameraConfig
from voronav.geometry.pose import Pose, wrap_angle
from voronav.sim.actions import Action
from voronav.sim.assets import load_asset_database
from voronav.sim.categories import GOAL_TASK_IDS, LabelVocabulary
from voronav.sim.episode_config import EpisodeConfig
from voronav.sim.episodes import Episode
from voronav.sim.goals import GoalDistanceCache
from voronav.sim.house import House
from voronav.sim.renderer import Frame, PixelGrid, RaySet, Renderer
from voronav.sim.scene import build_scene_mesh
from voronav.sim.walkable import try_move_on

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = Action
ACTION_NAMES = tuple(a.name.lower() for a in Action)
EVERY_PIXEL = PixelGrid()
# Frames per second a rendered episode plays at (Gymnasium's render_fps; the MP4 videos of
# voronav.viz.episode_plot): 8 steps a second shows each 0.25 m move and 30 degree turn.
RENDER_FPS = 8


@dataclass(frozen=True)
class EnvConfig:
    """Agent motion and episode limits (Habitat ObjectNav challenge 2022 defaults)."""

    camera: CameraConfig = field(default_factory=CameraConfig)
    forward_m: float = 0.25
    turn_deg: float = 30.0
    tilt_step_deg: float = 30.0
    # LookUp/LookDown stop at these tilts (degrees, > 0 looks up).
    min_tilt_deg: float = -60.0
    max_tilt_deg: float = 60.0
    max_steps: int = 500
    # Habitat's ObjectNav reward: progress in geodesic distance + slack per step + success bonus.
    slack_reward: float = -0.01
    success_reward: float = 2.5
    # Cast every pixel of every frame, RGB included, even where the env knows which pixels
    # are read (see the module doc). The results are the same, only slower: for comparison,
    # and for readers that take the frames without asking through frames_at.
    full_frames: bool = False


def label_vocabulary() -> LabelVocabulary:
    """The simulator's semantic label ids: structure classes, then every ProcTHOR object type."""
    return LabelVocabulary(load_asset_database().object_types)


@dataclass
class EpisodeState:
    """What happened so far in the current episode (positions in world metres)."""

    episode: Episode
    pose: Pose
    start: Pose
    steps: int = 0
    collisions: int = 0
    forward_steps: int = 0
    path_length_m: float = 0.0
    layer: int = 0  # the walkable-surface layer under the agent (see voronav.sim.walkable)
    floors_visited: set[int] = field(default_factory=set)
    trajectory: list = field(default_factory=list)  # ((x, z), floor) at the start and after each move
    distance_to_goal_m: float = math.inf
    stopped: bool = False
    success: bool = False
    collided: bool = False


@dataclass(eq=False)
class FrameBuffer:
    """The (H, W) arrays of one frame, read-only while an observation hands them out; the
    grids cast into them so far (the other pixels hold 0); and whether a cast beyond the
    env's per-step grids was begun (``widened``: those pixels may hold values, also after an
    interrupted cast)."""

    frame: Frame
    grids: frozenset[PixelGrid] = frozenset()
    widened: bool = False

    def fill(self, renderer: Renderer, pose: Pose, rays: RaySet) -> None:
        """Cast ``rays`` from ``pose`` into the arrays (writable meanwhile)."""
        _writeable(self.frame, True)
        try:
            renderer.fill(self.frame, pose, rays)
        finally:
            _writeable(self.frame, False)


class FramePool:
    """Frame arrays of partly cast frames, handed out again once unused (:meth:`take`).

    A buffer is unused when only the pool refers to it and to its frame and arrays: no
    observation holds it, and no array or view of its arrays is kept anywhere (a view refers
    to its base array). CPython frees an object when its reference count drops to 0, so a
    count as low as that of a buffer nobody else has seen (measured once, at start) means
    nothing else can see the arrays; other interpreters get new arrays for every frame. (A
    weak reference is not counted: it may see a later frame.) The arrays are read-only
    while handed out, so no reader's writes can reach a later frame. ``size`` buffers are
    kept; when all are in use a new one replaces the oldest.
    """

    def __init__(self, height: int, width: int, size: int = 3):
        self.height, self.width, self.size = height, width, size
        self.buffers: list[FrameBuffer] = []
        self.reused = 0  # frames written into reused arrays (for tests and profiling)
        counting = sys.implementation.name == "cpython" and hasattr(sys, "getrefcount")
        self._unused = _reference_counts([self._new(frozenset())])[0] if counting else None

    def take(self, grids: frozenset[PixelGrid]) -> FrameBuffer:
        """A buffer whose arrays are 0 outside ``grids`` (the same grids at every call: an
        env's per-step pixels), which it is then marked to hold."""
        if self._unused is not None:
            for buffer, counts in zip(self.buffers, _reference_counts(self.buffers)):
                if counts == self._unused:
                    if buffer.widened:  # pixels beyond the grids were cast into it: clear it
                        _writeable(buffer.frame, True)
                        for array in _arrays(buffer.frame):
                            array.fill(0)
                        buffer.widened = False
                    buffer.grids = grids
                    self.reused += 1
                    return buffer
        buffer = self._new(grids)
        if self._unused is not None:
            self.buffers = self.buffers[len(self.buffers) + 1 - self.size:] + [buffer]
        return buffer

    def _new(self, grids: frozenset[PixelGrid]) -> FrameBuffer:
        h, w = self.height, self.width
        return FrameBuffer(Frame(rgb=np.zeros((h, w, 3), np.uint8), depth=np.zeros((h, w), np.float32),
                                 semantic=np.zeros((h, w), np.int32), instance=np.zeros((h, w), np.int32)), grids)


def _arrays(frame: Frame) -> tuple[np.ndarray, ...]:
    return frame.rgb, frame.depth, frame.semantic, frame.instance


def _writeable(frame: Frame, flag: bool) -> None:
    for array in _arrays(frame):
        array.flags.writeable = flag


def _reference_counts(buffers: list[FrameBuffer]) -> list[tuple[int, ...]]:
    """Per buffer of ``buffers``: the reference counts of it, its frame and its four arrays."""
    return [(sys.getrefcount(b), sys.getrefcount(b.frame), *map(sys.getrefcount, _arrays(b.frame))) for b in buffers]


class Observation(dict):
    """An observation of :class:`ObjectNavEnv`: a dict with the names of the module doc whose
    frames may hold only some of their pixels so far, those of the grids in ``cast_grids``.

    :meth:`cast` (what :func:`frames_at` calls) casts more of them from this observation's
    pose, also steps later, into the same arrays; pixels already cast never change.
    """

    def __init__(self, values: dict, env: ObjectNavEnv, pose: Pose, buffer: FrameBuffer):
        super().__init__(values)
        self._env, self._pose, self._buffer = env, pose, buffer

    @property
    def cast_grids(self) -> frozenset[PixelGrid]:
        return self._buffer.grids

    def cast(self, grid: PixelGrid) -> Observation:
        """This observation, with the pixels of ``grid`` cast in its frames (every pixel: rgb too)."""
        b = self._buffer
        if grid not in b.grids and EVERY_PIXEL not in b.grids:
            rays = self._env._missing_rays(b.grids, frozenset({grid}))
            b.widened = True
            b.fill(self._env.renderer, self._pose, rays)
            b.grids = frozenset({EVERY_PIXEL}) if grid == EVERY_PIXEL else b.grids | {grid}
        return self

    # A copy or a pickle is a plain dict of the arrays as cast so far: the env it could cast
    # more from (renderer, BVH) neither copies nor travels.
    def __deepcopy__(self, memo: dict) -> dict:
        return {key: copy.deepcopy(value, memo) for key, value in self.items()}

    def __reduce__(self):
        return dict, (dict(self),)


def frames_at(observation: Mapping, grid: PixelGrid = EVERY_PIXEL) -> Mapping:
    """``observation`` with at least the pixels of ``grid`` in its frames (every pixel by
    default): what a reader of pixels the env does not cast every step asks for first. An
    :class:`Observation` casts the missing rays now; any other mapping (full frames from
    another backend) is returned as it is."""
    return observation.cast(grid) if isinstance(observation, Observation) else observation


class ObjectNavEnv(gymnasium.Env):
    """ObjectNav in one house. Pass the episode with ``reset(options={"episode": ep})``.

    Building an env costs a scene mesh, a BVH and the navigable grid, so make one per house
    and run all of that house's episodes in it. ``goal_cache`` may be shared between envs
    (it keys its grids and fields by house id). ``pixels``: the pixel grids read in every
    frame, the only ones cast each step (see the module doc); None casts every pixel.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def __init__(
        self,
        house: House,
        config: EnvConfig | None = None,
        episode_config: EpisodeConfig | None = None,
        goal_cache: GoalDistanceCache | None = None,
        pixels: Sequence[PixelGrid] | None = None,
    ):
        self.house = house
        self.config = config or EnvConfig()
        self.goal_cache = goal_cache or GoalDistanceCache(episode_config or EpisodeConfig())
        self.episode_config = self.goal_cache.config
        self.vocab = label_vocabulary()
        self.mesh = build_scene_mesh(house, self.vocab)
        self.renderer = Renderer(self.mesh, self.config.camera)
        self.surface = self.goal_cache.surface(house)
        self.navgrid = self.surface.layers[0]  # floor 0's grid (a single-floor house's only one)
        self.state: EpisodeState | None = None
        cam = self.config.camera
        h, w = cam.height, cam.width
        self.action_space = spaces.Discrete(6)
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
                "depth": spaces.Box(0.0, cam.max_depth_m, (h, w, 1), np.float32),
                "semantic": spaces.Box(0, len(self.vocab) - 1, (h, w), np.int32),
                "instance": spaces.Box(0, len(house.objects), (h, w), np.int32),
                "gps": spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "compass": spaces.Box(-np.pi, np.pi, (1,), np.float32),
                "objectgoal": spaces.Box(0, len(GOAL_TASK_IDS) - 1, (1,), np.int64),
                "pose": spaces.Box(-np.inf, np.inf, (5,), np.float32),
            }
        )
        # The grids cast at every step (EVERY_PIXEL: full frames), and the rays of the pixels
        # one grid adds to others already cast: a few combinations recur every step.
        self.pixels = frozenset({EVERY_PIXEL} if self.config.full_frames or pixels is None else pixels)
        self._rays: dict[tuple[frozenset[PixelGrid], frozenset[PixelGrid]], RaySet] = {}
        self._observation: Observation | None = None
        self.frames = FramePool(h, w)

    # -- gymnasium API ---------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode = (options or {}).get("episode")
        if not isinstance(episode, Episode):
            raise ValueError("ObjectNavEnv.reset needs options={'episode': Episode}")
        if episode.scene_id != self.house.id:
            raise ValueError(f"episode {episode.episode_id!r} is in scene {episode.scene_id!r}, this env holds {self.house.id!r}")
        x, y, z = episode.start_position
        try:
            layer = self.surface.locate(x, z, y)
        except ValueError as e:
            raise ValueError(f"episode {episode.episode_id!r}: start position {episode.start_position}: {e}") from None
        start = Pose(x, z, episode.start_yaw, 0.0, self.surface.height(layer, x, z))
        floor = self.surface.floor_at(layer, x, z)
        self.state = EpisodeState(episode=episode, pose=start, start=start, layer=layer, floors_visited={floor},
                                  trajectory=[((x, z), floor)])
        self.state.distance_to_goal_m = self._distance_to_goal(start)
        return self._observe(), self._info()

    def step(self, action: int):
        s = self.state
        if s is None:
            raise RuntimeError("call reset() before step()")
        if s.stopped or s.steps >= self.config.max_steps:
            raise RuntimeError(f"episode {s.episode.episode_id!r} is over; call reset()")
        action = int(action)
        if not 0 <= action < 6:
            raise ValueError(f"action must be an integer in 0..5 ({', '.join(ACTION_NAMES)}), got {action}")
        cfg = self.config
        p = s.pose
        s.collided = False
        if action == STOP:
            s.stopped = True
        elif action == MOVE_FORWARD:
            x, z, s.layer, s.collided = try_move_on(self.surface, s.layer, p.x, p.z, p.yaw, cfg.forward_m)
            y = self.surface.height(s.layer, x, z)
            s.path_length_m += math.hypot(x - p.x, z - p.z, y - p.y)
            s.forward_steps += 1
            s.collisions += int(s.collided)
            s.pose = Pose(x, z, p.yaw, p.tilt, y)
            floor = self.surface.floor_at(s.layer, x, z)
            s.floors_visited.add(floor)
            s.trajectory.append(((x, z), floor))
        elif action in (TURN_LEFT, TURN_RIGHT):
            turn = math.radians(cfg.turn_deg) * (1 if action == TURN_RIGHT else -1)
            s.pose = Pose(p.x, p.z, wrap_angle(p.yaw + turn), p.tilt, p.y)
        else:
            tilt = math.degrees(p.tilt) + cfg.tilt_step_deg * (1 if action == LOOK_UP else -1)
            tilt = min(max(tilt, cfg.min_tilt_deg), cfg.max_tilt_deg)
            s.pose = Pose(p.x, p.z, p.yaw, math.radians(tilt), p.y)
        s.steps += 1
        previous = s.distance_to_goal_m
        s.distance_to_goal_m = self._distance_to_goal(s.pose)
        s.success = s.stopped and s.distance_to_goal_m <= self.episode_config.success_distance_m
        progress = previous - s.distance_to_goal_m if math.isfinite(previous) and math.isfinite(s.distance_to_goal_m) else 0.0
        reward = progress + cfg.slack_reward + (cfg.success_reward if s.success else 0.0)
        truncated = not s.stopped and s.steps >= cfg.max_steps
        return self._observe(), float(reward), s.stopped, truncated, self._info()

    def render(self) -> np.ndarray | None:
        """The current view's (H, W, 3) uint8 RGB frame (cast in full on demand), None before reset."""
        return None if self._observation is None else self._observation.cast(EVERY_PIXEL)["rgb"]

    # -- helpers ---------------------------------------------------------------------------

    def _missing_rays(self, cast: frozenset[PixelGrid], grids: frozenset[PixelGrid]) -> RaySet:
        """The rays of the pixels of ``grids`` that those of ``cast`` lack, or of every pixel when
        ``grids`` hold them all (kept: the same few combinations recur every step)."""
        key = (cast, grids)
        if key not in self._rays:
            if EVERY_PIXEL in grids:  # whole frames are cast whole: rgb is shaded for those only
                self._rays[key] = self.renderer.rays(None)
            else:
                want, have = self._pixel_index(grids), self._pixel_index(cast)
                self._rays[key] = self.renderer.rays(want[~np.isin(want, have)])
        return self._rays[key]

    def _pixel_index(self, grids: frozenset[PixelGrid]) -> np.ndarray:
        """Sorted flat indices (row * width + col) of the pixels of any of ``grids``."""
        cam = self.config.camera
        return np.unique(np.concatenate([np.empty(0, np.int64)] + [g.index(cam.height, cam.width) for g in grids]))

    def _distance_to_goal(self, pose: Pose) -> float:
        return self.goal_cache.distance_to_goal(self.house, self.state.episode.object_category, pose.x, pose.z,
                                                self.state.layer)

    def _observe(self) -> Observation:
        s = self.state
        rays = self._missing_rays(frozenset(), self.pixels)
        if EVERY_PIXEL in self.pixels:
            buffer = FrameBuffer(self.renderer.render(s.pose, rays), self.pixels)
            _writeable(buffer.frame, False)  # as partly cast frames are
        else:
            buffer = self.frames.take(self.pixels)
            buffer.fill(self.renderer, s.pose, rays)
        frame = buffer.frame
        dx, dz = s.pose.x - s.start.x, s.pose.z - s.start.z
        fx, fz = s.start.forward
        forward = dx * fx + dz * fz
        right = dx * fz - dz * fx  # right = (cos yaw, -sin yaw) = (fz, -fx)
        self._observation = Observation({
            "rgb": frame.rgb,
            "depth": frame.depth[..., None],
            "semantic": frame.semantic,
            "instance": frame.instance,
            "gps": np.array([forward, right], dtype=np.float32),
            "compass": np.array([-wrap_angle(s.pose.yaw - s.start.yaw)], dtype=np.float32),
            "objectgoal": np.array([GOAL_TASK_IDS[s.episode.object_category]], dtype=np.int64),
            "pose": np.array([s.pose.x, s.pose.z, s.pose.yaw, s.pose.tilt, s.pose.y], dtype=np.float32),
        }, self, s.pose, buffer)
        return self._observation

    def _info(self) -> dict:
        s = self.state
        return {
            "episode_id": s.episode.episode_id,
            "scene_id": s.episode.scene_id,
            "object_category": s.episode.object_category,
            "distance_to_goal": s.distance_to_goal_m,
            "geodesic_distance": s.episode.geodesic_distance,
            "success": s.success,
            "stopped": s.stopped,
            "collided": s.collided,
            "collisions": s.collisions,
            "forward_steps": s.forward_steps,
            "steps": s.steps,
            "path_length": s.path_length_m,
            "floor": self.surface.floor_at(s.layer, s.pose.x, s.pose.z),
            "floors_visited": sorted(s.floors_visited),
        }
