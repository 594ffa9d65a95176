"""voronav from Python: the environment, an evaluation and its results, as ``voronav eval`` and
``voronav report`` see them (the command line runs these same functions).

>>> import gymnasium, voronav
>>> env = gymnasium.make("voronav/ObjectNav-v1", houses="generated:2:0")  # doctest: +SKIP
>>> summary = voronav.evaluate("my_pkg.agent:make_agent", benchmark="small")  # doctest: +SKIP

Settings are given as a :class:`voronav.settings.Settings`, a YAML file's path or None (the
defaults), and ``overrides`` as ``voronav eval --set`` takes them: ``["env.max_steps=200"]`` or
``{"env.max_steps": 200}``, applied last.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Union

if TYPE_CHECKING:
    from voronav.eval.benchmarks import Benchmark
    from voronav.eval.runner import EpisodeCallback, EvalSummary
    from voronav.settings import Settings
    from voronav.sim.episodes import Episode
    from voronav.sim.house import House
    from voronav.sim.task_env import ObjectNavTaskEnv

SettingsLike = Union["Settings", str, os.PathLike, None]
Overrides = Union[Sequence[str], Mapping[str, object], None]


@dataclass(frozen=True)
class Task:
    """What an evaluation or an env runs: the ``benchmark`` (None outside any), the settings
    (the benchmark's over the given ones, then the overrides), the houses and the episodes
    (all of them: ``--limit`` is applied by the caller, after the run id is taken)."""

    benchmark: Benchmark | None
    settings: Settings
    houses: list[House]
    episodes: list[Episode]


def override_list(overrides: Overrides) -> list[str]:
    """``overrides`` as ``NAME=VALUE`` strings (a mapping's values written as JSON, which the
    settings parse as YAML)."""
    if overrides is None:
        return []
    if isinstance(overrides, str):
        raise TypeError(f"overrides: expected a list of 'NAME=VALUE' strings or a mapping, got the string {overrides!r}")
    if isinstance(overrides, Mapping):
        return [f"{name}={json.dumps(value)}" for name, value in overrides.items()]
    return [str(item) for item in overrides]


def load_task(*, benchmark: str | None = None, houses: str | None = None, episodes: str | os.PathLike | None = None,
              per_house: int | None = None, episode_seed: int | None = None, settings: SettingsLike = None,
              overrides: Overrides = None) -> Task:
    """The task of ``benchmark`` (a name, see ``voronav.eval.benchmarks``), or of ``houses`` (a
    HOUSES spec) with the ``episodes`` file or ``per_house`` episodes sampled with
    ``episode_seed``; with none of these, the embedded default benchmark (``large``)."""
    from voronav.eval.benchmarks import select_benchmark
    from voronav.eval.runner import DEFAULT_PER_HOUSE, load_benchmark
    from voronav.settings import Settings, load_settings

    bench = select_benchmark(benchmark, houses=houses, episodes=episodes, per_house=per_house,
                             episode_seed=episode_seed)
    # The benchmark's settings go over the given ones, the caller's overrides over both.
    layered = [*(bench.overrides if bench else ()), *override_list(overrides)]
    if isinstance(settings, Settings):
        from voronav.config import apply_overrides

        resolved = apply_overrides(settings, layered) if layered else settings
    else:
        resolved = load_settings(None if settings is None else os.fspath(settings), layered)
    if bench is not None:
        house_list, episode_list = load_benchmark(resolved, bench.houses, per_house=bench.per_house,
                                                  episode_seed=bench.episode_seed)
    else:
        house_list, episode_list = load_benchmark(
            resolved, houses, episodes, per_house=DEFAULT_PER_HOUSE if per_house is None else per_house,
            episode_seed=episode_seed or 0)
    return Task(bench, resolved, house_list, episode_list)


def make_env(*, benchmark: str | None = None, houses: str | None = None, episodes: str | os.PathLike | None = None,
             per_house: int | None = None, episode_seed: int | None = None, settings: SettingsLike = None,
             overrides: Overrides = None, shuffle: bool = True, render_mode: str | None = None) -> ObjectNavTaskEnv:
    """The ObjectNav environment (:class:`voronav.sim.task_env.ObjectNavTaskEnv`) over the task
    :func:`load_task` gives for these arguments: with none, the embedded default benchmark's
    houses and episodes. Each ``reset`` starts the next episode (drawn with the env's seed when
    ``shuffle``, else in order); ``reset(options={"episode": i})`` a given one.
    ``gymnasium.make("voronav/ObjectNav-v1", **kwargs)`` calls this."""
    from voronav.sim.task_env import ObjectNavTaskEnv

    task = load_task(benchmark=benchmark, houses=houses, episodes=episodes, per_house=per_house,
                     episode_seed=episode_seed, settings=settings, overrides=overrides)
    return ObjectNavTaskEnv(task.houses, task.episodes, task.settings.env, task.settings.episodes, shuffle=shuffle,
                            render_mode=render_mode)


def evaluate(agent: str = "voronav", *, out: str | os.PathLike | None = None, benchmark: str | None = None,
             houses: str | None = None, episodes: str | os.PathLike | None = None, per_house: int | None = None,
             episode_seed: int | None = None, settings: SettingsLike = None, overrides: Overrides = None,
             llm: str | None = None, **options) -> EvalSummary:
    """Run ``agent`` (a built-in name, a ``voronav.agents`` entry point's name or
    ``MODULE:ATTR`` of a factory settings -> Agent) as ``voronav eval`` does, on the task
    :func:`load_task` gives for the task arguments. ``llm``: the scorer (``reasoning.backend``:
    minilm, none, prior, oracle, openai:MODEL, local[:PATH], a ``voronav.scorers`` name or
    MODULE:ATTR). ``options``: those of :func:`evaluate_task`."""
    extra = override_list(overrides) + ([f"reasoning.backend={json.dumps(llm)}"] if llm is not None else [])
    task = load_task(benchmark=benchmark, houses=houses, episodes=episodes, per_house=per_house,
                     episode_seed=episode_seed, settings=settings, overrides=extra)
    return evaluate_task(agent, task, out, **options)


def evaluate_task(agent: str, task: Task, out: str | os.PathLike | None = None, *, limit: int | None = None,
                  seed: int = 0, workers: int | None = None, ray_address: str | None = None,
                  retry_errors: bool = False, wait: bool = False, progress: bool = True,
                  on_episode: EpisodeCallback | None = None) -> EvalSummary:
    """Run ``agent`` on ``task``, appending one record per episode to ``out`` (default
    ``results/<agent>.jsonl``) and resuming what is there. ``limit``: the first N episodes
    (of the same run: raising it later resumes). ``seed``: the run seed. ``workers``,
    ``ray_address``, ``retry_errors``, ``wait``, ``progress``, ``on_episode``: as
    :func:`voronav.eval.runner.evaluate` and :class:`~voronav.eval.runner.EpisodeRunner`
    take them. Raises :class:`voronav.errors.InputError` on bad input and
    :class:`voronav.errors.FatalError` when the run cannot go on (the records so far stay in
    ``out``, and the same call resumes). A ``local`` scorer's llama.cpp server is started for the
    run and stopped after it, its log in ``<out>.llm-server.log``."""
    from voronav.errors import InputError
    from voronav.eval.runner import EpisodeRunner, episode_set_digest
    from voronav.eval.runner import evaluate as run_evaluation
    from voronav.planning.agents import AGENT_NAMES, scorer_backend
    from voronav.reasoning.local_server import serve_for_run

    if limit is not None and limit < 0:
        raise InputError(f"--limit must be >= 0, got {limit}")
    # The run id covers the whole episode set, so growing the limit later resumes the same run.
    episode_set = episode_set_digest(task.episodes)
    out = Path(out if out is not None else default_results_path(agent))
    # --llm local[:PATH]: a llama.cpp server for the run, its log beside the results; none for a
    # built-in agent without a scorer (an outside agent may build one: it gets the server).
    needs_scorer = agent not in AGENT_NAMES or bool(scorer_backend(agent, task.settings))
    serving = serve_for_run(task.settings, f"{out}.llm-server.log") if needs_scorer else nullcontext(task.settings)
    with serving as settings:
        runner = EpisodeRunner(agent, settings, seed, on_episode=on_episode,
                               benchmark=task.benchmark.id if task.benchmark else "", episode_set=episode_set)
        return run_evaluation(runner, task.houses, task.episodes[:limit], out, workers=workers,
                              ray_address=ray_address, retry_errors=retry_errors, progress=progress, wait=wait)


def default_results_path(agent: str) -> Path:
    """Where an evaluation of ``agent`` writes without an ``out``: ``results/<agent>.jsonl``."""
    return Path("results") / f"{agent.replace(':', '.')}.jsonl"


def load_results(*paths: str | os.PathLike | Iterable[str | os.PathLike]) -> list[dict]:
    """The records of RESULTS.jsonl files (one dict per episode, the latest record of each
    episode of each run; fields in the README's "Results"), checked as ``voronav report``
    checks them: :class:`voronav.errors.InputError` names the file and line of a bad one."""
    from voronav.eval.report import load_results as read_all

    flat: list[str | os.PathLike] = []
    for p in paths:
        flat.extend([p] if isinstance(p, (str, os.PathLike)) else p)
    return read_all(flat)
