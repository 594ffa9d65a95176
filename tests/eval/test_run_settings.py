"""The runs file beside a results file: what each run id stands for, written by evaluate, read
back by the report to name an agent's rows by the settings that set them apart."""

import json

import pytest

from voronav import cli
from voronav.errors import InputError
from voronav.eval.identity import identity_digest
from voronav.eval.report import MixedRunsWarning, load_results, row_labels, summarize
from voronav.eval.results import ResultsFileError, read_results
from voronav.eval.run_settings import read_runs, record_run, run_identities, runs_path, settings_apart
from voronav.eval.runner import EpisodeRunner, evaluate, load_benchmark
from voronav.settings import load_settings
from tests.eval.test_runner import SMALL, WanderAgent

AGENT = "tests.eval.test_runner:WanderAgent"


def _identity(seed=0, **settings):
    return {"agent": "a", "seed": seed, "settings": {"agent": {"plus": dict(settings)}, "env": {"max_steps": 30}}}


def test_settings_apart_names_only_what_differs():
    base, gain, both = _identity(x=1, y=True), _identity(x=1, y=False), _identity(seed=3, x=2, y=False)
    assert settings_apart([base, gain]) == ["agent.plus.y=true", "agent.plus.y=false"]
    assert settings_apart([base, gain, both]) == ["agent.plus.x=1, agent.plus.y=true, seed=0",
                                                  "agent.plus.x=1, agent.plus.y=false, seed=0",
                                                  "agent.plus.x=2, agent.plus.y=false, seed=3"]
    assert settings_apart([base, base]) == ["", ""]
    # A setting one run lacks (an older version's file) counts as a difference, named where present.
    newer = _identity(x=1, y=True, z="rooms")
    assert settings_apart([base, newer]) == ["", 'agent.plus.z="rooms"']


def test_evaluate_writes_each_run_once_and_resumes_with_it(tmp_path):
    settings = load_settings(None, SMALL)
    houses, episodes = load_benchmark(settings, "generated:2:0", per_house=1)
    out = tmp_path / "r.jsonl"
    runner = EpisodeRunner("wander", settings, seed=5, factory=WanderAgent)
    with pytest.raises(InputError):  # a run that fails before any episode leaves no runs file
        evaluate(runner, [], episodes, out, progress=False)
    assert not runs_path(out).exists()
    evaluate(runner, houses, episodes[:1], out, progress=False)
    written = runs_path(out).read_bytes(), runs_path(out).stat().st_mtime_ns
    evaluate(runner, houses, episodes, out, progress=False)  # resumes: the file is not written again
    assert (runs_path(out).read_bytes(), runs_path(out).stat().st_mtime_ns) == written
    other = EpisodeRunner("wander", load_settings(None, [*SMALL, "env.max_steps=20"]), seed=5, factory=WanderAgent)
    evaluate(other, houses, episodes[:1], out, progress=False)
    runs = read_runs(out)
    assert set(runs) == {runner.run, other.run} == {r["run"] for r in read_results(out)}
    assert all(identity_digest(identity) == run for run, identity in runs.items())  # the ids are the digests
    assert runs[runner.run]["settings"]["env"]["max_steps"] == 30 and runs[runner.run]["seed"] == 5
    assert settings_apart([runs[runner.run], runs[other.run]]) == ["env.max_steps=30", "env.max_steps=20"]
    before = runs_path(out).stat().st_mtime_ns
    assert record_run(out, runs[runner.run]) == runner.run and runs_path(out).stat().st_mtime_ns == before


def test_a_bad_runs_file_is_named_and_the_results_stay(tmp_path):
    settings = load_settings(None, SMALL)
    houses, episodes = load_benchmark(settings, "generated:1:0", per_house=1)
    out = tmp_path / "r.jsonl"
    runner = EpisodeRunner("wander", settings, seed=5, factory=WanderAgent)
    evaluate(runner, houses, episodes, out, progress=False)
    before = out.read_text()
    for text in ("{not json", '{"runs": [1, 2]}', "[]"):
        runs_path(out).write_text(text)
        with pytest.raises(ResultsFileError, match=r"r\.jsonl\.runs\.json: .*delete it to start it again"):
            evaluate(runner, houses, episodes, out, progress=False)
        assert out.read_text() == before
    runs_path(out).unlink()
    assert evaluate(runner, houses, episodes, out, progress=False).skipped == len(episodes)  # and it comes back
    assert set(read_runs(out)) == {runner.run}


def test_report_names_the_runs_of_one_file_by_their_settings(tmp_path, capsys):
    out = tmp_path / "sweep.jsonl"
    base = ["eval", "--houses", "generated:1:0", "--per-house", "1", "--agent", AGENT, "--seed", "5", "--quiet",
            "--out", str(out), *(f"--set={s}" for s in SMALL)]
    assert cli.main(base) == 0
    assert cli.main([*base, "--set=env.max_steps=20"]) == 0
    capsys.readouterr()
    records = load_results([out])
    with pytest.warns(MixedRunsWarning):
        summaries = summarize(records, identities=run_identities([out]), n_resamples=20)
    assert row_labels(summaries) == [f"{AGENT} (env.max_steps=30)", f"{AGENT} (env.max_steps=20)"]
    assert cli.main(["report", str(out), "--resamples", "20"]) == 0
    text = capsys.readouterr().out
    assert f"| {AGENT} (env.max_steps=20) |" in text
    runs = json.loads(runs_path(out).read_text())["runs"]
    assert {r["agent"] for r in runs.values()} == {AGENT}
    # A runs file the report cannot read only costs the names: a warning that names it, run ids instead.
    runs_path(out).write_text("{")
    with pytest.warns(MixedRunsWarning), pytest.warns(UserWarning, match=r"sweep\.jsonl\.runs\.json: not a runs file"):
        assert row_labels(summarize(records, identities=run_identities([out]), n_resamples=20)) == [
            f"{AGENT} ({r})" for r in dict.fromkeys(r["run"] for r in records)]
