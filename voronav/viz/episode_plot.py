"""Per-episode pictures: what the agent built (its map, categories, RVG, trajectory) beside
the truth (the house plan, the goal view points and the same trajectory), and an optional
MP4 of the egocentric frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.mapping.config import SCENE_CATEGORIES, STAIR_CATEGORIES
from voronav.sim.env import RENDER_FPS
from voronav.sim.scene import category_colour
from voronav.viz.house_plot import draw_house
from voronav.viz.rvg_plot import plot_rvg
from voronav.viz.world_frame import window_limits


def episode_figure(env, agent, result: dict, rvg_config: RVGConfig) -> Figure:
    """The picture of a finished episode: the agent's map, categories, RVG and trajectory
    (left) beside the house plan with the goal view points and the same trajectory (right),
    both in world metres, x right and +z up (:mod:`voronav.viz.world_frame`), so a place
    sits at the same spot of both panels. In a multi-floor home, one such column per floor:
    the agent's map of that floor (a floor-aware agent keeps one per floor; another agent's
    single map stands under the floor it started on) over the floor's plan with the part of
    the trajectory walked there.

    ``env``: the ObjectNavEnv it ran in; ``agent``: a Navigator (its maps and trajectory);
    ``result``: the episode's results row (success, spl, ... shown in the title);
    ``rvg_config``: settings of the RVG drawn over the agent's final map.
    """
    memory, house = agent.memory, env.house
    goals = env.goal_cache.goals(house, memory.target)
    title = (f"{result['episode_id']}: success {result['success']}  SPL {result['spl']:.2f}  DTG {_metres(result['dtg'])}  "
             f"steps {result['steps']}  collisions {result['collisions']}  failure '{result['failure']}'")
    if house.num_floors == 1:
        fig = Figure(figsize=(14, 6.5))
        ax_map, ax_house = fig.subplots(1, 2)
        traj = _draw_agent_map(ax_map, memory.map, memory.target, agent.name, rvg_config)
        _draw_plan(ax_house, env, house, 0, goals, traj)
    else:
        maps = _floor_maps(memory, house)
        fig = Figure(figsize=(6 * house.num_floors, 11))
        axes = fig.subplots(2, house.num_floors, squeeze=False)
        for k in range(house.num_floors):
            if k in maps:
                traj = _draw_agent_map(axes[0, k], maps[k], memory.target, f"{agent.name}, floor {k}", rvg_config)
            else:
                axes[0, k].set_axis_off()
                traj = None
            on_floor = [p for p, f in _trajectory_floors(env) if f == k]
            _draw_plan(axes[1, k], env, house.floor_house(k), k, goals, np.array(on_floor) if on_floor else traj)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _draw_agent_map(ax, sem, target: str, label: str, rvg_config: RVGConfig) -> np.ndarray:
    """One agent map (its RVG, categories, trajectory) on ``ax``; returns the (N, 2) trajectory."""
    explored, obstacle = sem.explored_mask(), sem.obstacle_mask()
    traj = np.array(sem.trajectory)
    last = traj[-1]
    agent_rc = tuple(int(v) for v in sem.world_to_cell(last[0], last[1]))
    rvg = extract_rvg(explored, obstacle, agent_rc, rvg_config)
    plot_rvg(ax, rvg, explored, obstacle, frame=sem.grid, zoom=False, legend=True)
    for name in sem.config.categories:
        mask = sem.category_mask(name)
        if mask.any():
            x, z = sem.grid.to_world(*np.nonzero(mask))
            is_target = name == target
            ax.scatter(x, z, s=4 if is_target else 1, marker="s", color=_category_colour(name),
                       label=f"{name} (target)" if is_target else None, zorder=3)
    ax.plot(traj[:, 0], traj[:, 1], color="tab:purple", lw=1.2, zorder=4)
    window_limits(ax, sem.grid, sem.explored_bbox(margin_cells=20))
    ax.set_title(f"agent map: {label}, target {target}", fontsize=9)
    if ax.get_legend_handles_labels()[0]:  # the target may never have been mapped
        ax.legend(loc="upper right", fontsize=6)
    return traj


def _draw_plan(ax, env, house, layer: int, goals, traj: np.ndarray | None) -> None:
    """The plan of ``house`` (one floor of env's home: walkable-surface ``layer``) with the goal
    view points there and ``traj`` ((N, 2) world x, z, or None)."""
    draw_house(ax, house, env.surface.layers[layer], goals, env.state.episode, label_objects=True, layer=layer)
    if traj is not None and len(traj):
        ax.plot(traj[:, 0], traj[:, 1], color="tab:purple", lw=1.5, zorder=10, label="trajectory")
        ax.scatter(traj[-1:, 0], traj[-1:, 1], marker="X", s=60, color="tab:purple", zorder=11, label="end")
        ax.legend(loc="upper right", fontsize=6)


def _category_colour(name: str) -> np.ndarray:
    """A map category's colour: that of its first object type (the stairs': the simulator's stairs)."""
    types = SCENE_CATEGORIES.get(name) or STAIR_CATEGORIES.get(name) or ("stairs",)
    return category_colour(next(iter(types)))


def _floor_maps(memory, house) -> dict:
    """The agent's maps by the home's floor index: a floor-aware agent's maps of each floor it
    reached (matched by elevation; a climb under way: the floor it left), else its one map under
    the start floor."""
    states = dict(getattr(memory, "floor_states", {}) or {})
    transit = getattr(memory, "transit", None)
    current = transit.origin_state["map"] if transit is not None else memory.map
    elevations = getattr(memory, "floor_elevations", None)
    if not elevations:
        return {0: current}
    maps = {memory.floor if transit is None else transit.origin_floor: current}
    maps.update({k: state["map"] for k, state in states.items()})
    return {env_floor_of(house, elevations[k]): sem for k, sem in maps.items()}


def env_floor_of(house, env_y: float) -> int:
    """The floor of ``house`` whose elevation lies nearest ``env_y`` (metres)."""
    return min(range(house.num_floors), key=lambda k: abs(house.floors[k].elevation_m - env_y))


def _trajectory_floors(env) -> list[tuple[tuple[float, float], int]]:
    """Where the agent stood at each step, (x, z) with its floor (the env's record)."""
    return list(env.state.trajectory)


def _metres(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f} m"


def save_episode_picture(path: str | Path, env, agent, result: dict, rvg_config: RVGConfig) -> Path:
    """Write :func:`episode_figure` of a finished episode as a PNG; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    episode_figure(env, agent, result, rvg_config).savefig(path, dpi=100)
    return path


def save_episode_video(path: str | Path, frames: list[np.ndarray], fps: int = RENDER_FPS) -> Path:
    """Write the RGB frames of an episode as an MP4 (needs the ``video`` extra: imageio-ffmpeg)."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        import imageio_ffmpeg  # noqa: F401  (imageio would silently pick another writer without it)
    except ImportError:
        raise RuntimeError(f"cannot write {path}: MP4 needs imageio-ffmpeg (pip install 'voronav[video]')") from None
    imageio.mimwrite(path, frames, format="FFMPEG", fps=fps, macro_block_size=1)
    return path


def episode_stem(agent: str, episode_id: str) -> str:
    """File name stem of an episode's pictures, ``<agent>_<episode id>`` with ``/`` and ``:``
    as ``_`` (ids like ``dev/0:3`` stay one file name); ``voronav report --html`` finds the
    pictures by it."""
    return f"{agent}_{episode_id}".replace("/", "_").replace(":", "_")


class EpisodeVisualizer:
    """``voronav eval --save-viz DIR``: after each episode, a PNG (and with ``video`` an MP4)
    named after the episode, plus the agent's decision log as JSON lines. A plain class so it
    pickles into worker processes."""

    def __init__(self, out_dir: str | Path, rvg_config: RVGConfig, video: bool = False):
        self.out_dir = Path(out_dir)
        self.rvg_config = rvg_config
        self.video = video

    def __call__(self, env, agent, result: dict) -> None:
        import json

        stem = episode_stem(result["agent"], result["episode_id"])
        save_episode_picture(self.out_dir / f"{stem}.png", env, agent, result, self.rvg_config)
        log = agent.stats().log
        if log:
            with open(self.out_dir / f"{stem}.decisions.jsonl", "w") as f:
                for entry in log:
                    f.write(json.dumps(entry, default=_jsonable) + "\n")
        if self.video and agent.memory.frames:
            save_episode_video(self.out_dir / f"{stem}.mp4", agent.memory.frames)


def _jsonable(value):
    """JSON fallback for decision logs: numpy values as plain numbers/lists, anything else as text."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)
