"""Agents and scorers from outside the project: MODULE:ATTR and entry points of an installed
package reach `voronav eval` and `voronav.evaluate`, their names reach the records and the
report, and a bad one is one line with exit status 2."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import voronav
from voronav import cli
from voronav.errors import InputError
from voronav.eval.report import markdown_report, summarize
from voronav.reasoning.config import LLMConfig, scorer_kind
from voronav.registry import AGENT_GROUP, SCORER_GROUP, load_factory, registered

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = {"env.camera.width": 64, "env.camera.height": 48, "env.max_steps": 120}
SMALL_ARGS = [a for k, v in SMALL.items() for a in ("--set", f"{k}={v}")]

PLUGIN = '''
from voronav.planning.agents import make_agent as builtin
from voronav.planning.scoring import NeutralScorer

def agent(settings):
    a = builtin("frontier", settings)
    a.uses_scorer = True  # say so: its records then name the run's scorer
    return a

def scorer(settings):
    return NeutralScorer(0.25)

def wrong(settings):
    return 42

def no_arguments():
    return None

NOT_CALLABLE = 3
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A package 'plugpkg' installed on sys.path (its dist-info registers one agent and one
    scorer), as `pip install` would leave it."""
    (tmp_path / "plugpkg.py").write_text(PLUGIN)
    info = tmp_path / "plugpkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: plugpkg\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent(f"""\
        [{AGENT_GROUP}]
        plug-agent = plugpkg:agent
        [{SCORER_GROUP}]
        plug-scorer = plugpkg:scorer
        broken = plugpkg_missing:scorer
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), str(EXAMPLES), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.syspath_prepend(str(EXAMPLES))
    return tmp_path


def test_entry_points_and_import_paths_resolve(plugin):
    assert {"plug-agent"} <= set(registered(AGENT_GROUP)) and {"plug-scorer", "broken"} <= set(registered(SCORER_GROUP))
    assert load_factory("plug-agent", AGENT_GROUP, "agent").__name__ == "agent"
    assert load_factory("plugpkg:scorer", SCORER_GROUP, "scorer").__name__ == "scorer"
    assert LLMConfig(backend="plug-scorer").backend == "plug-scorer"  # a registered name is a valid backend
    assert [scorer_kind(b) for b in ("plug-scorer", "plugpkg:scorer", "openai:gpt-4o", "local", "minilm")] == [
        "custom", "custom", "zero-shot", "zero-shot", "zero-shot"]
    with pytest.raises(InputError, match=r"cannot import 'scorer' from module 'plugpkg_missing'.*entry point"):
        load_factory("broken", SCORER_GROUP, "scorer")
    with pytest.raises(InputError, match=r"is a int, not a factory"):
        load_factory("plugpkg:NOT_CALLABLE", AGENT_GROUP, "agent")
    with pytest.raises(InputError, match=r"no_arguments\(\) cannot be called with one argument"):
        load_factory("plugpkg:no_arguments", AGENT_GROUP, "agent")
    with pytest.raises(ValueError, match="MODULE:ATTR"):
        LLMConfig(backend="not a backend")


def test_outside_agent_and_scorer_reach_records_and_report(plugin, tmp_path):
    out = tmp_path / "runs.jsonl"
    for agent, llm in (("plug-agent", "plug-scorer"), ("minimal_agent:make_agent", None),
                       ("voronav", "room_scorer:make_scorer")):
        summary = voronav.evaluate(agent, llm=llm, houses="generated:2:0", per_house=1, limit=1, overrides=SMALL,
                                   out=out, progress=False)
        assert summary.completed == 1 and summary.errors == 0
    records = voronav.load_results(out)
    by_agent = {r["agent"]: r for r in records}
    assert by_agent["plug-agent"]["scorer"] == "plug-scorer" and by_agent["plug-agent"]["scorer_kind"] == "custom"
    assert by_agent["minimal_agent:make_agent"]["scorer"] == ""  # no scorer, none said
    assert by_agent["voronav"]["scorer"] == "room_scorer:make_scorer"
    assert by_agent["voronav"]["scorer_kind"] == "custom"
    table = markdown_report(summarize(records))
    for name in ("plug-agent", "custom: plug-scorer", "minimal_agent:make_agent", "custom: room_scorer:make_scorer"):
        assert name in table


@pytest.mark.parametrize("flags, message", [
    (["--agent", "no_such_module:make"], "agent 'no_such_module:make': cannot import 'make' from module 'no_such_module'"),
    (["--agent", "no-such-agent"], "unknown agent 'no-such-agent'"),
    (["--agent", "plugpkg:wrong"], "the factory returned a int, not an agent"),
    (["--agent", "plugpkg:no_arguments"], "cannot be called with one argument"),
    (["--llm", "no_such_module:make"], "scorer 'no_such_module:make': cannot import"),
    (["--llm", "plugpkg:wrong"], "the factory returned a int, not a scorer"),
    (["--llm", "broken"], "scorer 'broken': cannot import 'scorer' from module 'plugpkg_missing'"),
])
def test_a_bad_factory_is_one_line_exit_2(plugin, tmp_path, capsys, flags, message):
    code = cli.main(["eval", *flags, "--houses", "generated:1:0", "--per-house", "1", "--quiet",
                     "--out", str(tmp_path / "r.jsonl"), *SMALL_ARGS])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err


def test_the_examples_run(plugin, tmp_path):
    frame = tmp_path / "frame.png"
    done = subprocess.run([sys.executable, str(EXAMPLES / "step_env.py"), "--steps", "5", "--frame", str(frame)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "find a" in done.stdout and "after 5 steps" in done.stdout and frame.stat().st_size > 0
    lines = len((EXAMPLES / "minimal_agent.py").read_text().splitlines())
    assert lines < 60, f"examples/minimal_agent.py has {lines} lines; the README promises under 60"


def test_extensions_reach_the_factory_and_the_run_id(plugin, tmp_path):
    from voronav.eval.identity import identity_digest, run_identity
    from voronav.settings import load_settings

    plain = load_settings()
    tuned = load_settings(None, ["extensions.mine.gain=2.5", "extensions.mine.name=fast"])
    assert tuned.extensions == {"mine": {"gain": 2.5, "name": "fast"}}
    assert "extensions" not in run_identity("a", plain, 0)["settings"]  # ids of runs from before the section stay
    assert identity_digest(run_identity("a", plain, 0)) != identity_digest(run_identity("a", tuned, 0))
    with pytest.raises(Exception, match="extensions: expected a mapping"):
        load_settings(None, ["extensions=3"])
    (tmp_path / "tunedpkg.py").write_text(
        "from voronav.planning.agents import make_agent\n"
        "SEEN = []\n"
        "def agent(settings):\n"
        "    SEEN.append(settings.extensions['mine']['gain'])\n"
        "    return make_agent('random', settings)\n")
    first = voronav.evaluate("tunedpkg:agent", houses="generated:1:0", per_house=1, settings=tuned, overrides=SMALL,
                             out=tmp_path / "t.jsonl", progress=False)
    again = voronav.evaluate("tunedpkg:agent", houses="generated:1:0", per_house=1, settings=tuned, overrides=SMALL,
                             out=tmp_path / "t.jsonl", progress=False)
    import tunedpkg

    assert tunedpkg.SEEN == [2.5] and first.completed == 1 and again.skipped == 1 and again.completed == 0


def test_an_agent_without_a_scorer_starts_no_local_model(tmp_path):
    """--llm local with an agent that asks no scorer: nothing to serve, so a missing model file
    does not matter; with one that does, it is one clear error before any episode."""
    missing = f"local:{tmp_path / 'none.gguf'}"
    summary = voronav.evaluate("frontier", llm=missing, houses="generated:1:0", per_house=1, overrides=SMALL,
                               out=tmp_path / "f.jsonl", progress=False)
    assert summary.completed == 1 and not (tmp_path / "f.jsonl.llm-server.log").exists()
    with pytest.raises(InputError, match="none.gguf"):
        voronav.evaluate("voronav", llm=missing, houses="generated:1:0", per_house=1, overrides=SMALL,
                         out=tmp_path / "v.jsonl", progress=False)
