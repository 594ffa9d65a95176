"""Ray backend under faults: a worker or a node lost mid-run has its episode run again on a
worker that exists, and a run that cannot progress stops (status 3) and resumes.

Every Ray node here listens on 127.0.0.1 only (RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 keeps Ray
from swapping it for the machine's interface address): no traffic beyond loopback.
"""

from __future__ import annotations

import functools
import os
import threading
import time
from pathlib import Path

import pytest

from tests.eval.test_runner import SMALL, WanderAgent, strip_time
from voronav import cli
from voronav.eval.parallel import StalledError
from voronav.eval.results import read_results, result_key
from voronav.eval.runner import EpisodeRunner, evaluate, load_benchmark
from voronav.settings import load_settings

HOUSES = "generated:3:0"
MARKER = "VORONAV_TEST_MARKER"  # a file the agents below write once, read through the environment by the Ray workers


@pytest.fixture
def ray(monkeypatch):
    """Ray, with every node on 127.0.0.1; shut down after the test."""
    monkeypatch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")  # read by the Ray processes the test starts
    ray = pytest.importorskip("ray")
    from ray._private import ray_constants

    monkeypatch.setattr(ray_constants, "ENABLE_RAY_CLUSTER", False)  # read by this process, imported already
    yield ray
    ray.shutdown()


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


class SlowWanderAgent(WanderAgent):
    """The wanderer, a second per episode slower (the same results): long enough for a node
    to go away while an episode runs on it. Each process that starts an episode leaves a
    file named by its pid in the folder $VORONAV_TEST_MARKER, where that is set."""

    def reset(self, target_category, seed):
        if MARKER in os.environ:
            (Path(os.environ[MARKER]) / str(os.getpid())).touch()
        time.sleep(1.0)
        return super().reset(target_category, seed)


class HangsOnceAgent(WanderAgent):
    """The wanderer, except that the first episode anywhere never ends (once: the file named
    by $VORONAV_TEST_MARKER remembers)."""

    def act(self, obs):
        marker = Path(os.environ[MARKER])
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            time.sleep(3600)  # a worker stuck, e.g. on a node cut off without being declared dead
        return super().act(obs)


def _local_records(tmp_path, settings, houses, episodes, seed):
    evaluate(EpisodeRunner("wander", settings, seed=seed, factory=WanderAgent), houses, episodes,
             tmp_path / "local.jsonl", progress=False)
    return strip_time(read_results(tmp_path / "local.jsonl"))


def _each_once(records) -> bool:
    return len(records) == len({result_key(r) for r in records})


def test_a_dead_ray_worker_has_its_episode_run_again(ray, tmp_path):
    settings = load_settings(None, SMALL)
    houses, episodes = load_benchmark(settings, HOUSES, per_house=2)
    marker = tmp_path / "died"
    runner = EpisodeRunner("wander", settings, seed=5, factory=functools.partial(DiesOnceAgent, marker=str(marker)))
    with pytest.warns(UserWarning, match="a Ray worker was lost running house"):
        summary = evaluate(runner, houses, episodes, tmp_path / "ray.jsonl", ray_address="local", workers=2,
                           progress=False)
    assert marker.exists() and summary.completed == len(episodes)
    records = read_results(tmp_path / "ray.jsonl")
    assert _each_once(records)
    assert strip_time(records) == _local_records(tmp_path, settings, houses, episodes, 5)


def _eval_command(agent: str, out: Path, *options: str) -> list[str]:
    """`voronav eval` of 6 small episodes (3 houses, 2 each) with ``agent``, seed 5."""
    return ["eval", "--houses", HOUSES, "--per-house", "2", "--agent", f"tests.eval.test_ray_recovery:{agent}",
            "--seed", "5", "--quiet", "--out", str(out), *(f"--set={s}" for s in SMALL), *options]


def test_a_node_lost_mid_run_leaves_every_episode_recorded_once(ray, tmp_path, monkeypatch, capsys):
    """Issue 21: with a house queued on a replacement actor that could never be placed, this
    run waited forever once the second node went away. Three actors on two CPUs: one of them
    is never placed, before the loss or after, and the run must not wait on it. The node goes
    once a record is in and both nodes' actors have started episodes: on a busy machine the
    second node's actor could still be starting when the first record came, and its loss then
    cost no episode."""
    from ray.cluster_utils import Cluster

    starts = tmp_path / "starts"
    starts.mkdir()
    monkeypatch.setenv(MARKER, str(starts))  # read by the nodes' Ray workers, which inherit it
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "node_ip_address": "127.0.0.1"},
                      enable_token_auth=False)
    try:
        second = cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
        cluster.wait_for_nodes()
        out = tmp_path / "ray.jsonl"
        removed = threading.Event()

        def remove_after_first_record():
            deadline = time.monotonic() + 180
            while time.monotonic() < deadline and not (out.exists() and out.read_text().count("\n") >= 1
                                                       and len(list(starts.iterdir())) >= 2):
                time.sleep(0.05)
            cluster.remove_node(second)
            removed.set()

        threading.Thread(target=remove_after_first_record, daemon=True).start()
        started = time.monotonic()
        # The stall timeout bounds the test: a run that hangs stops with status 3 instead.
        status = cli.main(_eval_command("SlowWanderAgent", out, "--ray", cluster.address, "--workers", "3",
                                        "--set=eval.stall_timeout_s=60"))
        elapsed = time.monotonic() - started
    finally:
        ray.shutdown()
        cluster.shutdown()
    err = capsys.readouterr().err
    assert status == 0, err
    assert removed.is_set() and "a Ray worker was lost running house" in err
    assert elapsed < 240
    records = read_results(out)
    assert len(records) == 6 and _each_once(records)
    assert cli.main(_eval_command("SlowWanderAgent", tmp_path / "local.jsonl")) == 0
    local = strip_time(read_results(tmp_path / "local.jsonl"))
    assert sorted(strip_time(records), key=result_key) == sorted(local, key=result_key)


def test_a_stalled_run_stops_with_status_3_and_resumes(ray, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(MARKER, str(tmp_path / "hung"))  # the local Ray workers inherit it
    out = tmp_path / "ray.jsonl"
    command = functools.partial(_eval_command, "HangsOnceAgent", out, "--ray", "local", "--workers", "2")
    assert cli.main(command("--set=eval.stall_timeout_s=45")) == 3
    err = capsys.readouterr().err
    assert "no episode finished and no Ray worker started for 45 s (eval.stall_timeout_s)" in err
    assert "waiting for 1 episode(s) running on Ray workers (house 'generated-0-" in err
    first = read_results(out)
    assert 0 < len(first) < 6 and _each_once(first)  # the other worker went on until it ran out of episodes
    # The same run resumes (the stall timeout is not part of the run's identity); the marker exists,
    # so nothing hangs now. A longer timeout: on a loaded machine starting the workers again can
    # take long, and that is not what this test is about.
    assert cli.main(command("--set=eval.stall_timeout_s=300")) == 0
    records = read_results(out)
    assert records[: len(first)] == first and len(records) == 6 and _each_once(records)
    assert cli.main(_eval_command("HangsOnceAgent", tmp_path / "local.jsonl")) == 0
    local = strip_time(read_results(tmp_path / "local.jsonl"))
    assert sorted(strip_time(records), key=result_key) == sorted(local, key=result_key)


def test_an_actor_that_cannot_be_placed_is_not_waited_on_forever(ray, tmp_path):
    ray.init(address="local", num_cpus=0, include_dashboard=False, _node_ip_address="127.0.0.1")  # no CPU: no actor can be placed
    settings = load_settings(None, [*SMALL, "eval.stall_timeout_s=2"])
    houses, episodes = load_benchmark(settings, HOUSES, per_house=1)
    runner = EpisodeRunner("wander", settings, factory=WanderAgent)
    with pytest.raises(StalledError, match=r"waiting for 1 Ray worker\(s\) to be placed .* the cluster has 0 of 0 "
                                           r"CPUs free\); 3 episode\(s\) not started"):
        evaluate(runner, houses, episodes, tmp_path / "r.jsonl", ray_address="auto", workers=1, progress=False)
