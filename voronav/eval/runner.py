"""Run ObjectNav episodes with an agent and write one result per episode (paper section 4).

:func:`run_episode` runs one episode in an env and returns its result dict (the
RESULTS.jsonl record, :mod:`voronav.eval.records`). :class:`EpisodeRunner` is what a
worker needs (agent name, settings, seed; picklable) and runs all episodes of one house in
one env. :func:`evaluate` runs many episodes, skips those already in the results file,
spreads houses over worker processes or Ray actors (:mod:`voronav.eval.parallel`) and
appends each result as it arrives.

Reproducibility: the agent is reset with :func:`episode_seed` (:mod:`voronav.eval.identity`)
and the env is deterministic, so a result does not depend on the worker count, the backend
or the order, provided the agent's ``reset`` clears all of its episode state (one agent
serves all episodes of a worker).

Failure taxonomy (appendix B.2): the harness's sighting and detection checks are in
:mod:`voronav.eval.sighting`; :func:`voronav.eval.metrics.failure_class` turns them into
"detection", "planning" or "exploration". An exception inside an episode (agent bug) is
recorded with failure "error" and its message in ``error``; the evaluation goes on. A
:class:`voronav.errors.FatalError` (an LLM endpoint that answers nothing) is not an episode
failure: every later episode would meet it too, so :func:`evaluate` stops at once; the
episode it interrupted is not recorded, and the same call resumes once the cause is fixed.
"""

from __future__ import annotations

import functools
import os
import time
import traceback
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from voronav.errors import FatalError, InputError
from voronav.eval import parallel
from voronav.eval.benchmarks import DEFAULT_BENCHMARK
from voronav.eval.identity import (  # noqa: F401 (public here too)
    episode_digest,
    episode_seed,
    episode_set_digest,
    identity_digest,
    run_id,
    run_identity,
)
from voronav.eval.metrics import EvalConfig
from voronav.eval.records import build_record, error_text
from voronav.eval.results import ResultsWriter, latest_by_key, read_results, result_key
from voronav.eval.run_settings import record_run
from voronav.eval.sighting import (  # noqa: F401 (public here too)
    count_false_targets,
    detection_correct,
    footprint_distance,
    goal_instance_ids,
    goal_objects,
    sighting_pixels,
    target_visible,
)
from voronav.planning.agent_api import Agent, AgentStats
from voronav.planning.agents import scorer_backend
from voronav.reasoning.config import is_custom, scorer_kind
from voronav.registry import AGENT_GROUP, SCORER_GROUP, is_import_path, load_factory, registered
from voronav.sim.env import ObjectNavEnv, frames_at
from voronav.sim.episodes import Episode, load_episodes, sample_episodes
from voronav.sim.goals import GoalDistanceCache, GoalOracle
from voronav.sim.house import House
from voronav.sim.renderer import PixelGrid
from voronav.sim.sources import load_houses

if TYPE_CHECKING:
    from voronav.settings import Settings

DEFAULT_HOUSES = DEFAULT_BENCHMARK.houses  # the embedded default benchmark (voronav.eval.benchmarks)
DEFAULT_PER_HOUSE = DEFAULT_BENCHMARK.per_house
DEFAULT_AGENT = "voronav"

AgentFactory = Callable[["Settings"], Agent]  # episodes are seeded through Agent.reset
_ABORT = "abort"  # key of the item EpisodeRunner.run_house yields instead of a result on a FatalError
# Called after each episode in the worker with (env, agent, result), e.g. to save pictures.
EpisodeCallback = Callable[[ObjectNavEnv, Agent, dict], None]


# --- agents -------------------------------------------------------------------------------------


def load_agent_factory(name: str) -> AgentFactory:
    """Factory ``settings -> Agent`` of an agent name: one of
    ``voronav.planning.agents.AGENT_NAMES``, a name an installed package registers in the
    ``voronav.agents`` entry points, or ``MODULE:ATTR`` naming any importable callable
    (:mod:`voronav.registry`; whether it returns an agent is checked when it is called,
    :meth:`EpisodeRunner.make_agent`)."""
    from voronav.planning.agents import AGENT_NAMES, make_agent

    if name in AGENT_NAMES:
        return functools.partial(make_agent, name)
    installed = registered(AGENT_GROUP)
    if name not in installed and not is_import_path(name):
        raise InputError(f"unknown agent {name!r}; expected one of {list(AGENT_NAMES)}, a name registered in the "
                         f"{AGENT_GROUP} entry points ({', '.join(sorted(installed)) or 'none installed'}) or MODULE:ATTR")
    return load_factory(name, AGENT_GROUP, "agent")


def agent_pixels(settings: Settings) -> tuple[PixelGrid, ...] | None:
    """The pixels an agent reads in every frame, the only ones the env casts each step: those
    its semantic map keeps (one per k x k block for ``agent.map.downscale`` k, as
    SemanticMap.update subsamples). Everything else, agents and the harness ask for through
    :func:`voronav.sim.env.frames_at`. None (every pixel, every step) while the RGB frames
    are recorded for a video."""
    if settings.agent.navigator.record_frames:
        return None
    k = settings.agent.map.downscale
    return (PixelGrid(k, k // 2),)


# --- one episode --------------------------------------------------------------------------------


def run_episode(
    env: ObjectNavEnv,
    agent: Agent,
    episode: Episode,
    *,
    agent_name: str,
    run: str,
    seed: int,
    config: EvalConfig | None = None,
) -> dict:
    """Run ``episode`` in ``env`` until the agent stops or the step limit; return its result
    (the RESULTS.jsonl record). An exception from the agent or the env ends the episode as
    failed, with ``failure`` "error" and the exception in ``error`` and ``traceback``; a
    FatalError is raised instead (it is no fault of this episode)."""
    config = config or EvalConfig()
    started = time.perf_counter()
    goal_ids = goal_instance_ids(env, episode.object_category)
    info: dict | None = None
    seen_step = -1
    error, tb = "", ""
    try:
        # The agent first, so an env that fails to reset cannot leave the last episode's stats behind.
        agent.reset(episode.object_category, episode_seed(seed, episode.scene_id, episode.episode_id))
        obs, info = env.reset(options={"episode": episode})
        if getattr(agent, "privileged", False):  # an analysis-only oracle: it is handed the true goals
            agent.grant_oracle(GoalOracle(env.goal_cache.goals(env.house, episode.object_category)))
        terminated = truncated = False
        while True:
            if seen_step < 0 and goal_ids.size:  # without goal objects there is nothing to look for
                view = frames_at(obs, sighting_pixels(obs["instance"].shape[1], config))
                if target_visible(view["instance"], view["depth"], goal_ids, config):
                    seen_step = info["steps"]
            if terminated or truncated:
                break
            obs, _, terminated, truncated, info = env.step(agent.act(obs))
    except FatalError:
        raise
    except Exception as exc:  # an agent bug must not end the whole evaluation
        error, tb = error_text(exc), traceback.format_exc()
    try:
        stats = agent.stats()
    except Exception as exc:
        error, tb = error or error_text(exc), tb or traceback.format_exc()
        stats = AgentStats()
    objects = goal_objects(env.house, episode.object_category)
    correct = detection_correct(stats.target_world_xz, objects, config.detection_radius_m)
    false_targets = count_false_targets(stats.target_candidates_xz, objects, config.detection_radius_m)
    return build_record(episode, agent_name, run, seed, config.metrics, info, stats, seen_step, correct, error, tb,
                        time.perf_counter() - started, false_targets)



# --- many episodes ------------------------------------------------------------------------------


@dataclass
class EpisodeRunner:
    """Everything a worker needs to run episodes (picklable: sent to worker processes and Ray
    actors). ``factory`` overrides the agent registry (``agent`` is then only its name in the
    results); ``on_episode`` is called in the worker after each episode; ``benchmark`` is the
    benchmark id written into each record ("" outside any benchmark); ``episode_set`` the
    :func:`episode_set_digest` of the whole set the run draws from (both go into the run id)."""

    agent: str
    settings: Settings
    seed: int = 0
    factory: AgentFactory | None = None
    on_episode: EpisodeCallback | None = None
    benchmark: str = ""
    episode_set: str = ""
    run: str = field(init=False)

    def __post_init__(self) -> None:
        self.run = identity_digest(self.identity())

    def identity(self) -> dict:
        """What the run id covers (:func:`~voronav.eval.identity.run_identity`)."""
        return run_identity(self.agent, self.settings, self.seed, self.benchmark, self.episode_set)

    def make_agent(self) -> Agent:
        """One agent for all episodes of a worker; InputError when the factory gives no agent."""
        factory = self.factory or load_agent_factory(self.agent)
        agent = factory(self.settings)
        missing = [m for m in ("reset", "act", "stats") if not callable(getattr(agent, m, None))]
        if missing:
            raise InputError(f"agent {self.agent!r}: the factory returned a {type(agent).__name__}, not an agent "
                             f"(it lacks {', '.join(missing)}); expected a callable settings -> Agent "
                             "(see voronav.planning.agent_api)")
        return agent

    def run_house(self, house: House, episodes: Sequence[Episode], agent: Agent) -> Iterator[dict]:
        """Results of ``episodes`` (all in ``house``), one env for all of them, yielded as each ends.
        A FatalError ends the chunk with one ``{"abort": message}`` item instead of a result: it
        travels back to :func:`evaluate` through every backend like a result does, and there
        stops the evaluation."""
        try:
            env = ObjectNavEnv(house, self.settings.env, goal_cache=GoalDistanceCache(self.settings.episodes),
                               pixels=agent_pixels(self.settings))
        except Exception as exc:  # a house that cannot be built fails its episodes, not the evaluation
            error = f"building the env of house {house.id!r} failed: {error_text(exc)}"
            tb = traceback.format_exc()
            for ep in episodes:
                record = build_record(ep, self.agent, self.run, self.seed, self.settings.eval.metrics, None,
                                      AgentStats(), -1, None, error, tb, 0.0)
                record["benchmark"] = self.benchmark
                yield record
            return
        for ep in episodes:
            try:
                record = run_episode(env, agent, ep, agent_name=self.agent, run=self.run, seed=self.seed,
                                     config=self.settings.eval)
            except FatalError as exc:
                yield {_ABORT: str(exc)}
                return
            stats = agent.stats()
            record["llm_cost_usd"] = self.settings.reasoning.cost_usd(
                getattr(stats, "llm_prompt_tokens", 0), getattr(stats, "llm_completion_tokens", 0))
            record["benchmark"] = self.benchmark
            # Built-in agents with a scorer, and agents from outside that say they use one.
            backend = scorer_backend(self.agent, self.settings) or (
                self.settings.reasoning.backend if getattr(agent, "uses_scorer", False) else "")
            record.update(scorer=backend, scorer_kind=scorer_kind(backend) if backend else "",
                          privileged=bool(getattr(agent, "privileged", False)))
            if self.on_episode is not None:
                try:
                    self.on_episode(env, agent, record)
                except Exception as exc:
                    warnings.warn(f"episode {ep.episode_id!r}: the on_episode callback raised {error_text(exc)}")
            yield record


@dataclass(frozen=True)
class EvalSummary:
    """What :func:`evaluate` did: episodes asked for, already in the file, run now, failed with
    an error now; Success and SPL means (0..1) over all asked-for episodes of this run;
    ``failed``: asked-for episodes whose result (earlier or now) is an error, the first of
    those errors in ``first_error``."""

    out: Path
    run: str
    total: int
    skipped: int
    completed: int
    errors: int
    success: float
    spl: float
    failed: int = 0
    first_error: str = ""


def load_benchmark(
    settings: Settings,
    houses: str | None = None,
    episodes: str | os.PathLike | None = None,
    *,
    per_house: int = DEFAULT_PER_HOUSE,
    episode_seed: int = 0,
    limit: int | None = None,
) -> tuple[list[House], list[Episode]]:
    """Houses (``houses`` spec, default :data:`DEFAULT_HOUSES`) and the episodes to run: from the
    ``episodes`` file, else ``per_house`` sampled in each house with ``episode_seed``; the
    first ``limit`` of them when given. InputError, with the reason, when there are no
    houses or no episodes (before ``limit``)."""
    if limit is not None and limit < 0:
        raise InputError(f"--limit must be >= 0, got {limit}")
    spec = houses or DEFAULT_HOUSES
    house_list = load_houses(spec, settings.generator)
    if not house_list:
        raise InputError(f"{spec}: no houses, so no episodes to run")
    if episodes is not None:
        dataset = load_episodes(episodes, house_list)
        if not dataset.episodes:
            raise InputError(f"{episodes}: the episode file holds no episodes")
    else:
        dataset = sample_episodes(house_list, per_house, episode_seed, settings.episodes)
        if not dataset.episodes:
            skipped = sorted({a for h in house_list for a in h.skipped_assets})
            reason = "--per-house is 0" if not per_house else (
                "no goal object is reachable from a start between episodes.min_geodesic_m="
                f"{settings.episodes.min_geodesic_m:g} and max_geodesic_m={settings.episodes.max_geodesic_m:g}"
                + (f" (objects skipped for unknown assets: {', '.join(skipped[:5])})" if skipped else ""))
            raise InputError(f"{spec}: no episodes in its {len(house_list)} house(s): {reason}")
    eps = list(dataset.episodes)
    return house_list, eps if limit is None else eps[:limit]


def _house_chunks(houses: Sequence[House], episodes: Sequence[Episode]) -> list[tuple[House, list[Episode]]]:
    """Episodes grouped by house, houses in order of their first episode."""
    by_id = {h.id: h for h in houses}
    groups: dict[str, list[Episode]] = {}
    for ep in episodes:
        if ep.scene_id not in by_id:
            raise InputError(f"episode {ep.episode_id!r} is in scene {ep.scene_id!r}, which is not among the houses given")
        groups.setdefault(ep.scene_id, []).append(ep)
    return [(by_id[sid], eps) for sid, eps in groups.items()]


def _means(records: Sequence[dict]) -> tuple[float, float]:
    if not records:
        return 0.0, 0.0
    return float(np.mean([r["success"] for r in records])), float(np.mean([r["spl"] for r in records]))


def evaluate(
    runner: EpisodeRunner,
    houses: Sequence[House],
    episodes: Sequence[Episode],
    out: str | os.PathLike,
    *,
    workers: int | None = None,
    ray_address: str | None = None,
    retry_errors: bool = False,
    progress: bool = True,
    wait: bool = False,
) -> EvalSummary:
    """Run every episode of ``episodes`` not yet in ``out`` for this run and append its result
    to ``out`` as it finishes.

    ``workers``: processes (default 1, which runs in this process); ``ray_address``: run on
    Ray instead (``"local"`` starts a local Ray) with ``workers`` actors (default one per
    cluster CPU).
    ``retry_errors``: run again episodes whose earlier result is an error. ``wait``: when
    another process writes ``out``, wait for it (else ResultsFileLocked); the episodes it
    recorded are then skipped. On an interrupt (Ctrl-C) or a FatalError (raised, e.g. a dead
    LLM endpoint) the results so far stay in the file and the same call resumes."""
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be >= 1, got {workers}")
    if runner.factory is None:
        load_agent_factory(runner.agent)  # a bad agent name fails here, before any worker starts
    if is_custom(runner.settings.reasoning.backend):  # likewise a scorer's import path
        load_factory(runner.settings.reasoning.backend, SCORER_GROUP, "scorer")
    out = Path(out)
    # Opened (and locked) first: it repairs a cut-off last line, and what is done is read under the lock.
    with ResultsWriter(out, wait=wait) as writer:
        previous = latest_by_key(r for r in read_results(out, missing_ok=True) if r["run"] == runner.run)
        done = {result_key(r): r for r in previous if not (retry_errors and r["error"])}
        wanted: dict[tuple, Episode] = {}
        for ep in episodes:
            wanted.setdefault((runner.run, ep.scene_id, ep.episode_id, episode_digest(ep)), ep)
        todo = [ep for key, ep in wanted.items() if key not in done]
        finished = [done[key] for key in wanted if key in done]
        chunks = _house_chunks(houses, todo)
        if todo or finished:  # RESULTS.jsonl.runs.json: what the run id stands for, once it has results
            record_run(out, runner.identity())
        if ray_address is not None:
            stream = parallel.run_ray(runner, chunks, ray_address, workers)
        elif (workers or 1) > 1 and len(chunks) > 1:
            stream = parallel.run_processes(runner, chunks, workers)
        else:
            stream = parallel.run_in_process(runner, chunks)
        from tqdm import tqdm

        new: list[dict] = []
        with tqdm(total=len(todo), desc=runner.agent, unit="ep", disable=not progress or not todo) as bar:
            try:
                for record in stream:
                    if _ABORT in record:
                        raise FatalError(record[_ABORT])
                    writer.write(record)
                    new.append(record)
                    if record["error"]:
                        warnings.warn(f"episode {record['scene_id']} {record['episode_id']!r}: {record['error']}; "
                                      "recorded as failed (failure 'error')")
                    sr, mean_spl = _means(finished + new)
                    bar.set_postfix({"Success": f"{100 * sr:.1f}", "SPL": f"{100 * mean_spl:.1f}"}, refresh=False)
                    bar.update(1)
            finally:
                stream.close()
    sr, mean_spl = _means(finished + new)
    failed = [r["error"] for r in finished + new if r["error"]]
    return EvalSummary(out, runner.run, len(wanted), len(finished), len(new),
                       sum(1 for r in new if r["error"]), sr, mean_spl, len(failed), failed[0] if failed else "")