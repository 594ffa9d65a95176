"""The ObjectNav task over many houses as one Gymnasium environment (``voronav/ObjectNav-v1``).

:class:`~voronav.sim.env.ObjectNavEnv` holds one house and is handed each episode; this env
holds a set of houses and episodes and picks the next episode itself at every ``reset``, as
habitat-lab's episode iterator does, so that ``gymnasium.make`` and any Gymnasium loop work
without knowing about houses. Each house's env (scene mesh, BVH, navigable grid: the costly
part) is built when an episode first needs it; the last few are kept.

Observations, actions, rewards and ``info`` are the single-house env's (see its module doc),
every frame cast in full, as plain dicts; ``info`` also names the episode's ``house_index``
and ``episode_index``.
"""

from __future__ import annotations

from collections import Counter, OrderedDict
from collections.abc import Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from voronav.sim.env import EnvConfig, ObjectNavEnv
from voronav.sim.episode_config import EpisodeConfig
from voronav.sim.episodes import Episode
from voronav.sim.goals import GoalDistanceCache
from voronav.sim.house import House



class ObjectNavTaskEnv(gymnasium.Env):
    """ObjectNav over ``episodes`` (each in one of ``houses``).

    ``reset(seed=..., options=...)`` starts the episode ``options["episode"]`` names (an
    :class:`Episode`, an index into :attr:`episodes` or an episode id, unique among them),
    else the next one: drawn from the env's random generator when ``shuffle`` (so the same
    seed gives the same episodes), else the following one in order (a seed restarts the order
    at the first). ``keep_houses``: how many houses' simulators stay built. ``render_mode``
    "rgb_array": ``render()`` returns the view's (H, W, 3) uint8 frame.
    """

    metadata = ObjectNavEnv.metadata

    def __init__(self, houses: Sequence[House], episodes: Sequence[Episode], config: EnvConfig | None = None,
                 episode_config: EpisodeConfig | None = None, *, shuffle: bool = True, keep_houses: int = 2,
                 render_mode: str | None = None):
        if not episodes:
            raise ValueError("ObjectNavTaskEnv: no episodes to run")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"ObjectNavTaskEnv: render_mode should be None or 'rgb_array', got {render_mode!r}")
        if keep_houses < 1:
            raise ValueError(f"ObjectNavTaskEnv: keep_houses should be >= 1, got {keep_houses}")
        self.houses = {h.id: h for h in houses}
        self._house_index = {house_id: i for i, house_id in enumerate(self.houses)}
        missing = sorted({ep.scene_id for ep in episodes} - set(self.houses))
        if missing:
            raise ValueError(f"ObjectNavTaskEnv: episodes in scenes not among the houses given: {', '.join(missing[:5])}")
        self.episodes = list(episodes)
        self.config = config or EnvConfig()
        self.goal_cache = GoalDistanceCache(episode_config or EpisodeConfig())
        self.shuffle = shuffle
        self.keep_houses = keep_houses
        self.render_mode = render_mode
        counts = Counter(ep.episode_id for ep in self.episodes)
        self._by_id = {ep.episode_id: i for i, ep in enumerate(self.episodes) if counts[ep.episode_id] == 1}
        self._duplicate_ids = {e for e, n in counts.items() if n > 1}
        self._envs: OrderedDict[str, ObjectNavEnv] = OrderedDict()
        self._env: ObjectNavEnv | None = None
        self._cursor = 0
        self.episode_index = -1
        self.action_space = spaces.Discrete(6)
        # The single-house env's spaces, with instance ids bounded by the largest house.
        space = self._house_env(self.episodes[0].scene_id).observation_space
        most = max(len(h.objects) for h in self.houses.values())
        self.observation_space = spaces.Dict({**space.spaces, "instance": spaces.Box(0, most, space["instance"].shape,
                                                                                      np.int32)})

    @property
    def episode(self) -> Episode | None:
        """The current episode (None before the first reset)."""
        return self.episodes[self.episode_index] if self.episode_index >= 0 else None

    @property
    def house_env(self) -> ObjectNavEnv | None:
        """The single-house env of the current episode (its house, navgrid and goal oracle)."""
        return self._env

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._cursor = 0
        index = self._pick((options or {}).get("episode"))
        episode = self.episodes[index]
        self.episode_index = index
        self._env = self._house_env(episode.scene_id)
        observation, info = self._env.reset(options={"episode": episode})
        return dict(observation), self._info(info)

    def step(self, action):
        if self._env is None:
            raise RuntimeError("call reset() before step()")
        observation, reward, terminated, truncated, info = self._env.step(action)
        return dict(observation), reward, terminated, truncated, self._info(info)

    def render(self) -> np.ndarray | None:
        return None if self._env is None or self.render_mode is None else self._env.render()

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()
        self._env = None

    def _pick(self, wanted) -> int:
        """Index of the episode ``wanted`` names, else of the next one."""
        if wanted is None:
            if self.shuffle:
                return int(self.np_random.integers(len(self.episodes)))
            index, self._cursor = self._cursor % len(self.episodes), self._cursor + 1
            return index
        if isinstance(wanted, Episode):
            for i, ep in enumerate(self.episodes):
                if ep is wanted or ep == wanted:
                    return i
            raise ValueError(f"reset: episode {wanted.episode_id!r} of scene {wanted.scene_id!r} is not among this "
                             "env's episodes")
        if isinstance(wanted, (int, np.integer)) and not isinstance(wanted, bool):
            if not 0 <= wanted < len(self.episodes):
                raise ValueError(f"reset: options['episode'] = {wanted} is outside 0..{len(self.episodes) - 1}")
            return int(wanted)
        if isinstance(wanted, str):
            if wanted in self._duplicate_ids:
                raise ValueError(f"reset: episode id {wanted!r} names several episodes (of different houses); "
                                 "pass the Episode or its index")
            if wanted not in self._by_id:
                raise ValueError(f"reset: no episode with id {wanted!r} among this env's {len(self.episodes)}")
            return self._by_id[wanted]
        raise ValueError("reset: options['episode'] should be an Episode, an index or an episode id, got "
                         f"{type(wanted).__name__}")

    def _house_env(self, scene_id: str) -> ObjectNavEnv:
        env = self._envs.pop(scene_id, None)
        if env is None:
            env = ObjectNavEnv(self.houses[scene_id], self.config, goal_cache=self.goal_cache)
        self._envs[scene_id] = env  # most recently used last
        while len(self._envs) > self.keep_houses:
            _, dropped = self._envs.popitem(last=False)
            dropped.close()
            for key in [k for k in self.goal_cache.goal_sets if k[0] == dropped.house.id]:
                del self.goal_cache.goal_sets[key]
            self.goal_cache.surfaces.pop(dropped.house.id, None)
        return env

    def _info(self, info: dict) -> dict:
        return {**info, "episode_index": self.episode_index,
                "house_index": self._house_index[self.episodes[self.episode_index].scene_id]}
