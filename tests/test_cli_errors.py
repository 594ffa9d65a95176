"""`voronav eval` fails loudly: exit status, one clear line without a traceback, and no
record passed off as an LLM result, against a local OpenAI-compatible stub that answers,
rejects the key, returns garbage, or is not there at all."""

from __future__ import annotations

import json
import os
import re
import socket
import sys
import time

import pytest

from tests.reasoning.conftest import FakeChatServer, Reply
from voronav import cli
from voronav.errors import FatalError
from voronav.eval.results import ResultsLock, read_results
from voronav.planning.agent_api import AgentStats
from voronav.sim.env import MOVE_FORWARD, STOP

KEY = "sk-test-CLIERRORS-0123456789"
SMALL = ["--set", "env.camera.width=64", "--set", "env.camera.height=48"]
# Houses and steps in which the voronav agent does ask the model (in the second house).
LLM_BENCH = ["--houses", "generated:2:0", "--per-house", "2", "--set", "env.max_steps=150", *SMALL,
             "--set", "reasoning.backoff_s=0.01"]


def answer(body: dict) -> Reply:
    """A model that answers what it is asked, in the format asked for."""
    kind, inner = re.findall(r'\{"(descriptions|probabilities)": \{(.*?)\}\}', body["messages"][-1]["content"])[-1]
    ids = re.findall(r'"([A-Z]{1,2})":', inner)
    return Reply(text=json.dumps({kind: {a: "a room" if kind == "descriptions" else 0.3 + 0.1 * i
                                         for i, a in enumerate(ids)}}))


def closed_port_url() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"http://127.0.0.1:{s.getsockname()[1]}/v1"


@pytest.fixture
def api_key(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", KEY)


def eval_llm(url: str, out, cache, capsys) -> tuple[int, str, float]:
    started = time.monotonic()
    code = cli.main(["eval", "--agent", "voronav", "--llm", "openai:M", "--llm-base-url", url,
                     "--llm-cache", str(cache), "--out", str(out), "--quiet", *LLM_BENCH])
    return code, capsys.readouterr().err, time.monotonic() - started


def assert_one_clear_error(err: str, *words: str) -> None:
    errors = [line for line in err.splitlines() if ": error: " in line]
    assert len(errors) == 1 and "Traceback" not in err, err
    assert KEY not in err and KEY[8:20] not in err
    for word in words:
        assert word in errors[0], errors[0]


def test_dead_endpoint_ends_the_run_even_when_the_cache_holds_another_endpoints_answers(api_key, tmp_path,
                                                                                        capsys):
    cache = tmp_path / "cache.sqlite"
    live = FakeChatServer(respond=answer)
    try:
        code, err, _ = eval_llm(live.url, tmp_path / "live.jsonl", cache, capsys)
    finally:
        live.close()
    records = read_results(tmp_path / "live.jsonl")
    assert code == 0, err
    assert sum(r["llm_calls"] for r in records) > 0 and all(r["llm_fallbacks"] == 0 for r in records)
    # Same model, same cache, the endpoint gone: no answer comes from the cache, the run stops.
    dead = closed_port_url()
    out = tmp_path / "dead.jsonl"
    code, err, seconds = eval_llm(dead, out, cache, capsys)
    assert code == cli.EXIT_STOPPED and seconds < 90
    assert_one_clear_error(err, dead, "Connection refused", str(out), "resume")
    finished = read_results(out, missing_ok=True)
    assert all(r["llm_calls"] == 0 for r in finished)  # only episodes that never asked were recorded
    assert len(finished) < len(records)


def test_rejected_key_ends_the_run(api_key, tmp_path, capsys):
    server = FakeChatServer()
    server.reply(Reply(status=401, error_message=f"Incorrect API key provided: {KEY}"))
    try:
        code, err, seconds = eval_llm(server.url, tmp_path / "r.jsonl", tmp_path / "c.sqlite", capsys)
    finally:
        server.close()
    assert code == cli.EXIT_STOPPED and seconds < 90
    assert_one_clear_error(err, server.url, "API key was rejected", "HTTP 401")
    assert len(server.requests) == 1  # not retried, and no second episode tried it again
    assert all(r["llm_calls"] == 0 for r in read_results(tmp_path / "r.jsonl", missing_ok=True))


def test_garbage_answers_finish_with_fallbacks_counted(api_key, tmp_path, capsys):
    server = FakeChatServer()
    server.reply("Sorry, I can't help with that {{{")
    try:
        code, err, _ = eval_llm(server.url, tmp_path / "r.jsonl", tmp_path / "c.sqlite", capsys)
    finally:
        server.close()
    assert code == 0, err
    records = read_results(tmp_path / "r.jsonl")
    asked = [r for r in records if r["llm_calls"]]
    assert asked and all(r["llm_fallbacks"] > 0 for r in asked)
    assert all("llm_fallbacks" in r for r in records)


# --- input errors: one line, status 2, nothing written ---------------------------------------------


@pytest.mark.parametrize("args, words", [
    (["--set", "env.camera.width=-5"], ["env.camera.width", "-5", ">= 1"]),
    (["--set", "env.max_steps=1.5"], ["env.max_steps", "integer", "1.5"]),
    (["--set", "env.camera.hfov_deg=.nan"], ["env.camera.hfov_deg", "finite"]),
    (["--agent", "builtins:str"], ["builtins:str", "not an agent"]),
    (["--agent", "os:sep"], ["os:sep", "not a factory"]),
    (["--houses", "EMPTY"], ["no houses"]),
    (["--per-house", "0"], ["no episodes", "--per-house is 0"]),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, args, words):
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    args = [str(empty) if a == "EMPTY" else a for a in args]
    if "--houses" not in args:
        args += ["--houses", "generated:1:0"]
    out = tmp_path / "r.jsonl"
    assert cli.main(["eval", "--agent", "random", "--quiet", "--out", str(out), *SMALL, *args]) == cli.EXIT_INPUT
    assert_one_clear_error(capsys.readouterr().err, *words)
    assert not out.exists()  # a run that fails before any episode leaves no results file


# --- exit status of finished runs --------------------------------------------------------------------


class BrokenAgent:
    """Raises in every step: every episode ends with an error."""

    name = "broken"

    def __init__(self, settings):
        pass

    def reset(self, target_category, seed):
        self.category = target_category

    def act(self, obs):
        raise RuntimeError("broken on purpose")

    def stats(self):
        return AgentStats()


class FirstEpisodeFails(BrokenAgent):
    """Raises in the first episode it runs, stops at once in the others."""

    episodes = 0

    def reset(self, target_category, seed):
        self.episodes += 1

    def act(self, obs):
        if self.episodes == 1:
            raise RuntimeError("first one fails")
        return STOP


class EndpointDownAgent(BrokenAgent):
    """Walks two steps, then meets a dead endpoint."""

    def reset(self, target_category, seed):
        self.steps = 0

    def act(self, obs):
        self.steps += 1
        if self.steps > 2:
            raise FatalError("LLM endpoint http://x/v1: cannot connect")
        return MOVE_FORWARD


def run_eval(tmp_path, agent, *extra):
    return cli.main(["eval", "--houses", "generated:3:0", "--per-house", "2",
                     "--agent", f"tests.test_cli_errors:{agent}", "--quiet", "--out", str(tmp_path / "r.jsonl"), *SMALL, "--set", "env.max_steps=20", *extra])


def test_every_episode_failing_is_status_1_with_the_reason(tmp_path, capsys):
    assert run_eval(tmp_path, "BrokenAgent") == cli.EXIT_FAILED_EPISODES
    assert_one_clear_error(capsys.readouterr().err, "every episode", "broken on purpose")
    assert len(read_results(tmp_path / "r.jsonl")) == 6


def test_partial_failure_is_status_1_and_says_how_many(tmp_path, capsys):
    assert run_eval(tmp_path, "FirstEpisodeFails") == cli.EXIT_FAILED_EPISODES
    err = capsys.readouterr().err
    records = read_results(tmp_path / "r.jsonl")
    failed = sum(1 for r in records if r["error"])
    assert failed == 1 and len(records) == 6
    assert_one_clear_error(err, "1 of 6 episodes", "first one fails", "--retry-errors")


def test_fatal_error_stops_the_run_without_recording_its_episode(tmp_path, capsys):
    assert run_eval(tmp_path, "EndpointDownAgent") == cli.EXIT_STOPPED
    assert_one_clear_error(capsys.readouterr().err, "cannot connect", "resume")
    assert not (tmp_path / "r.jsonl").exists()


def test_fatal_error_stops_worker_processes_too(tmp_path, capsys):
    assert run_eval(tmp_path, "EndpointDownAgent", "--workers", "2") == cli.EXIT_STOPPED
    assert_one_clear_error(capsys.readouterr().err, "cannot connect")
    assert not (tmp_path / "r.jsonl").exists()


# --- results-file lock and run identity --------------------------------------------------------------


def test_a_locked_results_file_names_the_holder_and_exits_4(tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    lock = ResultsLock(out)
    try:
        assert run_eval(tmp_path, "FirstEpisodeFails") == cli.EXIT_LOCKED
    finally:
        lock.release()
    assert_one_clear_error(capsys.readouterr().err, f"pid {os.getpid()}", "--wait")
    assert not out.exists()


def run_ids(text: str) -> list[str]:
    return re.findall(r"\(run ([0-9a-f]{12})\)", text)


def test_run_id_covers_the_houses_and_survives_a_growing_limit(tmp_path, capsys):
    args = ["eval", "--agent", "random", "--per-house", "2", "--quiet", *SMALL, "--set", "env.max_steps=5"]
    assert cli.main([*args, "--houses", "generated:1:0", "--out", str(tmp_path / "a.jsonl")]) == 0
    assert cli.main([*args, "--houses", "generated:1:1", "--out", str(tmp_path / "a.jsonl")]) == 0
    first, second = run_ids(capsys.readouterr().out)
    assert first != second
    # --limit 1, then all: one run, the first episode not run again.
    assert cli.main([*args, "--houses", "generated:1:0", "--limit", "1", "--out", str(tmp_path / "b.jsonl")]) == 0
    assert cli.main([*args, "--houses", "generated:1:0", "--out", str(tmp_path / "b.jsonl")]) == 0
    out = capsys.readouterr().out
    assert len(set(run_ids(out))) == 1 and run_ids(out)[0] == first and "1 run now, 1 already" in out


def test_a_house_whose_only_goal_has_an_unknown_asset(tmp_path, capsys):
    from tests.sim.test_houses import two_room_house

    house = two_room_house()
    house["objects"][0]["assetId"] = "objaverse_3fa9c0d1"  # the bed, its only goal object
    path = tmp_path / "house.json"
    path.write_text(json.dumps(house))
    out = tmp_path / "r.jsonl"
    assert cli.main(["eval", "--houses", str(path), "--agent", "random", "--quiet", "--out", str(out), *SMALL]) == 2
    err = capsys.readouterr().err
    assert_one_clear_error(err, "no episodes", "objaverse_3fa9c0d1")
    # The skipped asset is one warning line of the command, not a raw UserWarning with a source path.
    assert "voronav eval: warning: house" in err and "UserWarning" not in err and ".py:" not in err
    assert not out.exists()


def test_missing_openai_package_is_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "openai", None)  # import openai now raises ImportError
    assert cli.main(["eval", "--agent", "voronav", "--llm", "openai:M", "--llm-base-url", "http://127.0.0.1:1/v1",
                     "--houses", "generated:1:0", "--quiet", "--out", str(tmp_path / "r.jsonl"), *SMALL]) == 2
    assert_one_clear_error(capsys.readouterr().err, "pip install 'voronav[llm]'")


def test_set_help_example_is_a_valid_key(capsys):
    with pytest.raises(SystemExit):
        cli.main(["eval", "--help"])
    example = re.search(r"e\.g\. --set (\S+=\S+)", capsys.readouterr().out.replace("\n", " ")).group(1)
    assert cli.main(["config", "--set", example]) == 0
