"""Ray backend: a worker that dies has its house's episodes run again, not dropped."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import pytest

from tests.eval.test_runner import SMALL, WanderAgent, strip_time
from voronav.eval.results import read_results, result_key
from voronav.eval.runner import EpisodeRunner, evaluate, load_benchmark
from voronav.settings import load_settings


class DiesOnceAgent(WanderAgent):
    """The wanderer, except that the first episode anywhere kills its process (once: the
    ``marker`` file remembers)."""

    def __init__(self, settings, marker: str):
        super().__init__(settings)
        self.marker = Path(marker)

    def act(self, obs):
        if not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os._exit(1)  # as a crash or an OOM kill would: no exception, no result
        return super().act(obs)


def test_a_dead_ray_worker_has_its_episodes_run_again(tmp_path):
    pytest.importorskip("ray")
    settings = load_settings(None, SMALL)
    houses, episodes = load_benchmark(settings, "generated:3:0", per_house=2)
    marker = tmp_path / "died"
    runner = EpisodeRunner("wander", settings, seed=5, factory=functools.partial(DiesOnceAgent, marker=str(marker)))
    with pytest.warns(UserWarning, match="a Ray worker died running house"):
        summary = evaluate(runner, houses, episodes, tmp_path / "ray.jsonl", ray_address="local", workers=2,
                           progress=False)
    assert marker.exists() and summary.completed == len(episodes)
    records = read_results(tmp_path / "ray.jsonl")
    assert sorted(result_key(r) for r in records) == sorted({result_key(r) for r in records})  # none twice
    evaluate(EpisodeRunner("wander", settings, seed=5, factory=WanderAgent), houses, episodes,
             tmp_path / "local.jsonl", progress=False)
    assert strip_time(records) == strip_time(read_results(tmp_path / "local.jsonl"))
