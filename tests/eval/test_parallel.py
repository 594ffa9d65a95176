"""Worker processes: episodes dispatched one at a time, each recorded exactly once and equal to a
local run's, resumable; a run that makes no progress stops."""

import dataclasses
import json
import os
import subprocess
import sys
import time

import pytest

from voronav.eval.parallel import StalledError, _episode_chunks, run_in_process, run_processes
from voronav.eval.results import read_results, result_key
from voronav.eval.runner import EpisodeRunner, evaluate
from voronav.settings import load_settings

from tests.eval.test_runner import SMALL, WanderAgent, bench, settings, strip_time, wander_runner  # noqa: F401 (fixtures)


@dataclasses.dataclass(frozen=True)
class Far:
    name: str
    geodesic_distance: float


def test_houses_are_split_into_single_episodes_the_farthest_first():
    a0, a1, a2, c0 = Far("a:0", 2.0), Far("a:1", 5.0), Far("a:2", 2.0), Far("c:0", 3.0)
    chunks = [("a", [a0, a1, a2]), ("b", []), ("c", [c0])]
    assert _episode_chunks(chunks) == [("a", [a1]), ("c", [c0]), ("a", [a0]), ("a", [a2])]


@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_every_episode_comes_back_once_from_the_workers(settings, bench, start_method):
    houses, episodes = bench
    runner = wander_runner(settings)
    chunks = [(h, [ep for ep in episodes if ep.scene_id == h.id]) for h in houses]
    records = list(run_processes(runner, chunks, 2, start_method=start_method))
    assert sorted((r["scene_id"], r["episode_id"]) for r in records) == sorted(
        (ep.scene_id, ep.episode_id) for ep in episodes)
    local = list(run_in_process(runner, chunks))
    assert strip_time(records) == strip_time(local)


def test_a_worker_that_makes_no_progress_stops_the_run(settings, bench):
    houses, episodes = bench
    runner = EpisodeRunner("hangs", load_settings(None, [*SMALL, "eval.stall_timeout_s=1"]), factory=HangingAgent)
    stream = run_processes(runner, [(houses[0], episodes[:2])], 2, start_method="fork")
    with pytest.raises(StalledError, match=r"no episode finished for 1 s \(eval.stall_timeout_s\): waiting for "
                                           r"2 worker process\(es\), 2 of 2 episodes not finished"):
        next(stream)


class HangingAgent(WanderAgent):
    def act(self, obs):
        time.sleep(3600)


def test_agents_without_a_language_model_import_no_torch():
    """Heavy libraries load only where an agent needs them: a worker of the frontier agent
    builds it and runs an episode without importing torch, transformers or
    sentence-transformers (about 5 s of start-up)."""
    code = (
        "import sys; from voronav.eval.runner import EpisodeRunner, load_benchmark; "
        "from voronav.settings import load_settings; "
        f"s = load_settings(None, {SMALL!r}); houses, eps = load_benchmark(s, 'generated:1:0', per_house=1); "
        "r = EpisodeRunner('frontier', s); list(r.run_house(houses[0], eps, r.make_agent())); "
        "print(sorted(m for m in ('torch', 'transformers', 'sentence_transformers') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_an_interrupted_parallel_run_resumes_without_repeats(settings, bench, tmp_path):
    houses, episodes = bench
    out = tmp_path / "r.jsonl"
    assert [ep.scene_id for ep in episodes[:4]] == [houses[0].id] * 2 + [houses[1].id] * 2
    # Stop after three results, in the middle of a house: the parent closes the stream, the workers stop.
    stream = run_processes(wander_runner(settings), [(houses[0], episodes[:2]), (houses[1], episodes[2:4])], 2)
    with out.open("w") as f:
        for _, record in zip(range(3), stream):
            f.write(json.dumps(record) + "\n")
    stream.close()
    summary = evaluate(wander_runner(settings), houses, episodes, out, workers=2, progress=False)
    assert (summary.skipped, summary.completed) == (3, len(episodes) - 3)
    records = read_results(out)
    assert len({result_key(r) for r in records}) == len(records) == len(episodes)
    evaluate(wander_runner(settings), houses, episodes, tmp_path / "one.jsonl", progress=False)
    assert strip_time(records) == strip_time(read_results(tmp_path / "one.jsonl"))


class LazyModelAgent(WanderAgent):
    """Loads a "model" at its first step unless ``load_models`` ran before; its records carry
    the id of the process that loaded it (in ``llm_tokens``)."""

    model_pid = None

    def load_models(self):
        self.model_pid = os.getpid()

    def act(self, obs):
        if self.model_pid is None:
            self.model_pid = os.getpid()
        return super().act(obs)

    def stats(self):
        return dataclasses.replace(super().stats(), llm_tokens=self.model_pid)


@pytest.mark.parametrize("start_method, loaded_in_parent", [("fork", True), ("spawn", False)])
def test_forked_workers_inherit_the_models_their_parent_loaded(settings, bench, start_method, loaded_in_parent):
    houses, episodes = bench
    runner = EpisodeRunner("lazy", settings, seed=5, factory=LazyModelAgent)
    records = list(run_processes(runner, [(houses[0], episodes[:2]), (houses[1], episodes[2:4])], 2,
                                 start_method=start_method))
    assert len(records) == 4
    assert all((r["llm_tokens"] == os.getpid()) == loaded_in_parent for r in records)
