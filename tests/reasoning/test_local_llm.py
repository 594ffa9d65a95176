"""A real language model in the loop, offline: llama-cpp-python's server with Gemma 3 270M (the
local-llm extra) on 127.0.0.1, driven by `voronav eval --llm local` and `voronav llm serve`.

Requests reach the model, constrained answers parse, the cache keeps them so a rerun on another
port sends none, and a server killed mid-run stops the evaluation with status 3, the finished
episodes kept. About a minute on two cores. Skipped, with the reason, where the extra is not
installed, unless CI is set (.ci/run sets CI=1): there a missing extra fails. Select these
tests with ``-m local_llm``."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from voronav import cli
from voronav.reasoning import prompts
from voronav.reasoning.cache import ResponseCache
from voronav.reasoning.config import LLMConfig
from voronav.reasoning.llm_client import make_client
from voronav.reasoning.local_server import SERVER_MODULES, GEMMA_MODULE, INSTALL_HINT, LocalServer, resolve_model
from voronav.reasoning.parsing import parse_probabilities

pytestmark = pytest.mark.local_llm

# Small frames and short episodes: the first of generated:2:0's episodes needs no decision
# request, the second makes four.
SMALL = ["--set", "env.camera.width=80", "--set", "env.camera.height=60", "--set", "env.max_steps=100"]
EVAL = ["eval", "--llm", "local", "--agent", "voronav", "--houses", "generated:2:0", "--quiet", *SMALL]


@pytest.fixture(scope="module")
def model():
    missing = [m for m in (*SERVER_MODULES, GEMMA_MODULE, "openai") if importlib.util.find_spec(m) is None]
    if missing:
        reason = f"the local-llm extra is not installed ({', '.join(missing)} missing): {INSTALL_HINT}"
        if os.environ.get("CI"):
            pytest.fail(f"{reason}; CI is set, so the local model must be tested")
        pytest.skip(reason)
    return resolve_model("local")


def records(path) -> list[dict]:
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def test_eval_asks_the_model_and_a_cached_rerun_sends_nothing(model, tmp_path):
    cache = tmp_path / "answers.sqlite"
    first, again = tmp_path / "first.jsonl", tmp_path / "again.jsonl"
    assert cli.main([*EVAL, "--limit", "2", "--llm-cache", str(cache), "--out", str(first)]) == cli.EXIT_OK
    runs = records(first)
    assert len(runs) == 2 and {r["scorer"] for r in runs} == {"local"}
    assert sum(r["llm_calls"] for r in runs) > 0 and sum(r["llm_tokens"] for r in runs) > 0
    assert all(0 <= r["llm_fallbacks"] <= r["decisions"] for r in runs)
    assert all(r["llm_cost_usd"] == 0.0 for r in runs)
    assert len(ResponseCache(cache)) > 0
    log = (tmp_path / "first.jsonl.llm-server.log").read_text()
    assert "--model_alias gemma-3-270m-q4_k_m.gguf" in log and "--host 127.0.0.1" in log
    # A rerun starts a server on another port: same run id, every answer from the cache.
    assert cli.main([*EVAL, "--limit", "2", "--llm-cache", str(cache), "--out", str(again)]) == cli.EXIT_OK
    replay = records(again)
    assert [r["run"] for r in replay] == [r["run"] for r in runs]
    assert [r["llm_calls"] for r in replay] == [r["llm_calls"] for r in runs]
    assert sum(r["llm_tokens"] for r in replay) == 0
    assert [(r["spl"], r["steps"]) for r in replay] == [(r["spl"], r["steps"]) for r in runs]


def test_a_server_killed_mid_run_stops_eval_with_status_3_keeping_finished_episodes(model, tmp_path):
    out = tmp_path / "killed.jsonl"
    with LocalServer(model, tmp_path / "server.log") as server:
        command = [sys.executable, "-m", "voronav.cli", *EVAL, "--limit", "3", "--llm-base-url", server.base_url,
                   "--llm-cache", str(tmp_path / "fresh.sqlite"), "--set", "reasoning.max_retries=1",
                   "--out", str(out)]
        run = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 180
        while not (out.exists() and out.read_text().strip()):  # the first episode is recorded
            assert run.poll() is None and time.monotonic() < deadline, run.communicate()
            time.sleep(0.05)
        server.process.kill()  # the second episode's requests find no server
        _, err = run.communicate(timeout=180)
    assert run.returncode == cli.EXIT_STOPPED, err
    assert "voronav eval: error: LLM endpoint http://127.0.0.1:" in err and "the finished episodes are in" in err
    kept = records(out)
    assert len(kept) == 1 and kept[0]["episode_id"] == "generated-0-0:0" and not kept[0]["error"]


def test_llm_serve_prints_its_url_and_answers_constrained_json(model, tmp_path):
    serve = subprocess.Popen([sys.executable, "-m", "voronav.cli", "llm", "serve", "--log", str(tmp_path / "s.log")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = serve.stdout.readline()
        assert "as model 'gemma-3-270m-q4_k_m.gguf' at http://127.0.0.1:" in line, serve.stderr.read()
        url = line.split(" at ", 1)[1].split()[0]
        client = make_client(LLMConfig(backend="local", base_url=url, cache_path=None))
        ids = ["A", "B"]
        messages = [{"role": "system", "content": prompts.SYSTEM_PROMPT},
                    {"role": "user", "content": f"The robot looks for a bed. Area A: a bedroom with a wardrobe. Area B: "
                                                f"a kitchen. Answer with {prompts.probabilities_format(ids)}"}]
        answer = client.complete(messages, schema=("probabilities", prompts.probabilities_schema(ids)))
        assert parse_probabilities(answer.text, ids).ok, answer.text
        assert answer.model == "gemma-3-270m-q4_k_m.gguf" and answer.completion_tokens > 0
    finally:
        # SIGTERM: a SIGINT would be ignored where the suite runs in a background job.
        serve.send_signal(signal.SIGTERM)
        serve.wait(timeout=30)
    assert serve.returncode == cli.EXIT_OK
