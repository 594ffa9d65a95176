"""Report tables against hand-computed means, their intervals and newer columns, and clear errors on bad
results files."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from voronav import cli
from voronav.eval.report import (
    STEP_PHASES,
    MixedRunsWarning,
    json_rows,
    load_results,
    markdown_report,
    row_labels,
    run_sources,
    summarize,
    write_csv,
)
from voronav.eval.results import (
    ResultsFileError,
    ResultsWriter,
    TruncatedResultsWarning,
    read_results,
)


def record(i, **kw):
    r = {
        "episode_id": f"h:{i}", "scene_id": "h", "object_category": "bed", "agent": "a", "run": "r1", "seed": 0,
        "episode_digest": f"d{i}", "success": 0, "spl": 0.0, "sca": 0.0, "sea": 0.0, "dtg": 1.0, "steps": 10,
        "path_length": 2.0, "geodesic_distance": 3.0, "collisions": 0, "forward_steps": 4, "explored_area_m2": 9.0,
        "failure": "exploration", "llm_calls": 0, "llm_tokens": 0, "error": "", "wall_time_s": 0.5,
    }
    r.update(kw)
    return r


RECORDS = [
    record(0, success=1, spl=0.8, sca=0.9, sea=0.3, dtg=0.0, steps=20, failure="", object_category="bed"),
    record(1, success=1, spl=0.6, sca=1.0, sea=0.1, dtg=0.05, steps=40, failure="", object_category="chair"),
    record(2, dtg=2.0, steps=100, failure="detection", object_category="chair"),
    record(3, dtg=None, steps=60, failure="planning", object_category="bed"),
    record(4, agent="b", run="r2", success=1, spl=0.5, sca=0.5, sea=0.5, dtg=0.1, steps=7, failure=""),
]


def write(path, records):
    with ResultsWriter(path) as w:
        for r in records:
            w.write(r)
    return path


def test_summary_matches_hand_computed_means():
    a, b = summarize(RECORDS)
    assert (a.agent, a.run, a.n, b.agent, b.n) == ("a", "r1", 4, "b", 1)
    assert a.success == pytest.approx(0.5)
    assert a.spl == pytest.approx((0.8 + 0.6) / 4)
    assert a.sca == pytest.approx((0.9 + 1.0) / 4)
    assert a.sea == pytest.approx((0.3 + 0.1) / 4)
    assert a.dtg == pytest.approx((0.0 + 0.05 + 2.0) / 3)  # the unreachable one (None) is left out
    assert a.steps == pytest.approx(55.0)
    assert a.per_category == {"chair": (2, 0.5), "bed": (2, 0.5)}
    assert list(a.per_category) == ["chair", "bed"]  # GOAL_CATEGORIES order
    assert a.failures == {"success": 0.5, "detection": 0.25, "planning": 0.25, "exploration": 0.0, "error": 0.0}
    assert b.success == 1.0 and b.failures["success"] == 1.0


def test_markdown_tables_show_percent_with_one_decimal():
    summaries = summarize(RECORDS, n_resamples=500)
    text = markdown_report(summaries)
    lo, hi = (f"{100 * x:.1f}" for x in summaries[0].intervals["success"])
    assert f"| a | r1 | 4 | 50.0 [{lo}, {hi}] | 35.0 [" in text
    assert "| b | r2 | 1 | 100.0 [100.0, 100.0] | 50.0 [50.0, 50.0] | 50.0 [50.0, 50.0] | 50.0 [50.0, 50.0] | " \
           "0.10 [0.10, 0.10] | 7.0 |" in text  # one episode: nothing to resample
    assert "Benchmark" not in text and "Where the steps go" not in text and "fallbacks" not in text  # old records
    assert "| a | r1 | 50.0 (2) | 50.0 (2) |" in text
    assert "| b | r2 | - | 100.0 (1) |" in text
    assert "| a | r1 | 50.0 | 25.0 | 25.0 | 0.0 | 0.0 |" in text


def test_csv_has_the_same_numbers(tmp_path):
    path = write_csv(summarize(RECORDS), tmp_path / "out" / "t.csv")
    rows = list(csv.DictReader(path.open()))
    assert [r["agent"] for r in rows] == ["a", "b"]
    assert float(rows[0]["spl"]) == pytest.approx(0.35) and float(rows[0]["failure_detection"]) == 0.25
    assert rows[0]["n_chair"] == "2" and float(rows[0]["success_bed"]) == 0.5
    assert rows[1]["n_chair"] == "0" and rows[1]["success_chair"] == ""


def test_duplicates_across_files_count_once_last_wins(tmp_path):
    first = write(tmp_path / "1.jsonl", RECORDS[:3])
    second = write(tmp_path / "2.jsonl", [record(2, success=1, spl=1.0, failure=""), *RECORDS[3:]])
    records = load_results([first, second])
    assert len(records) == 5
    assert next(r for r in records if r["episode_id"] == "h:2")["success"] == 1


def test_bad_line_names_file_and_line(tmp_path):
    path = write(tmp_path / "r.jsonl", RECORDS)
    lines = path.read_text().splitlines()
    lines[2] = lines[2][:30]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ResultsFileError, match=r"r\.jsonl: line 3: not valid JSON"):
        read_results(path)
    lines[2] = json.dumps({k: v for k, v in RECORDS[2].items() if k != "spl"})
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ResultsFileError, match=r"line 3: missing field 'spl'"):
        read_results(path)
    lines[2] = json.dumps({**RECORDS[2], "steps": "ten"})
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ResultsFileError, match=r"line 3: field 'steps' should be int"):
        read_results(path)
    lines[2] = json.dumps({**RECORDS[2], "failure": "bad luck"})
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ResultsFileError, match=r"line 3: field 'failure'"):
        read_results(path)


def test_truncated_last_line_is_a_warning_not_an_error(tmp_path):
    path = write(tmp_path / "r.jsonl", RECORDS)
    path.write_bytes(path.read_bytes()[:-25])
    with pytest.warns(TruncatedResultsWarning, match="line 5 is cut off"):
        assert len(read_results(path)) == 4
    with pytest.warns(TruncatedResultsWarning):
        write(path, [RECORDS[4]])  # appending first removes the cut-off line
    assert len(read_results(path)) == 5
    path.write_bytes(path.read_bytes()[:-1])  # a complete last line without its newline is kept
    assert len(read_results(path)) == 5
    write(path, [record(9)])
    assert len(read_results(path)) == 6


def test_writer_stores_strict_json(tmp_path):
    path = write(tmp_path / "r.jsonl", [record(0, dtg=float("inf"))])
    assert json.loads(path.read_text())["dtg"] is None
    with pytest.raises(ResultsFileError, match="missing field 'run'"):
        write(tmp_path / "s.jsonl", [{k: v for k, v in record(0).items() if k != "run"}])


def test_cli_report(tmp_path, capsys):
    path = write(tmp_path / "r.jsonl", RECORDS)
    assert cli.main(["report", str(path), "--csv", str(tmp_path / "t.csv")]) == 0
    out = capsys.readouterr().out
    assert "## Results" in out and "| a | r1 | 4 | 50.0 [" in out and (tmp_path / "t.csv").exists()
    bad = tmp_path / "bad.jsonl"
    bad.write_text("{}\n")
    assert cli.main(["report", str(path), str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.jsonl: line 1: missing field" in err
    assert cli.main(["report", str(tmp_path / "none.jsonl")]) == 2
    assert "none.jsonl: no such results file" in capsys.readouterr().err


def test_csv_carries_intervals_and_empty_cells_for_missing_fields(tmp_path):
    summaries = summarize(RECORDS, n_resamples=500)
    rows = list(csv.DictReader(write_csv(summaries, tmp_path / "t.csv").open()))
    assert float(rows[0]["success_lo"]) == pytest.approx(summaries[0].intervals["success"][0])
    assert float(rows[0]["dtg_m_lo"]) <= float(rows[0]["dtg_m"]) <= float(rows[0]["dtg_m_hi"])
    assert rows[0]["benchmark"] == rows[0]["steps_travel"] == rows[0]["llm_fallbacks"] == ""
    assert float(rows[1]["spl_lo"]) == float(rows[1]["spl_hi"]) == 0.5


DOCS_RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results" / "before"  # fixed files, not rewritten by runs


def test_json_means_are_plain_averages_and_intervals_contain_them(tmp_path, capsys):
    paths = [write(tmp_path / "r.jsonl", RECORDS), *(DOCS_RESULTS / f"hard_{a}.jsonl" for a in ("voronav", "random"))]
    assert cli.main(["report", *map(str, paths), "--json", "--resamples", "500"]) == 0
    out = capsys.readouterr().out
    rows = [json.loads(line) for line in out.splitlines()]  # nothing but JSON lines
    records = load_results(paths)
    assert [(r["agent"], r["run"], r["n"]) for r in rows] == \
           [(s.agent, s.run, s.n) for s in summarize(records, n_resamples=10)]
    for row in rows:
        mine = [r for r in records if r["run"] == row["run"]]
        for metric, scale in (("success", 100), ("spl", 100), ("sca", 100), ("sea", 100), ("dtg", 1)):
            values = [r[metric] for r in mine if r[metric] is not None]
            lo, hi = row[metric]["ci95"]
            assert row[metric]["mean"] == pytest.approx(scale * np.mean(values))
            assert lo <= row[metric]["mean"] <= hi
        assert row["steps_breakdown"] is None and row["llm_fallbacks"] is None and row["benchmark"] is None
    assert cli.main(["report", *map(str, paths), "--json", "--resamples", "500"]) == 0
    assert capsys.readouterr().out == out  # seeded: the same intervals every time
    assert cli.main(["report", *map(str, paths), "--json", "--resamples", "500", "--seed", "1"]) == 0
    assert capsys.readouterr().out != out


def with_new_fields(i, steps, phases, fallbacks, **kw):
    return record(i, steps=steps, llm_fallbacks=fallbacks, benchmark="small",
                  **{f"steps_{p}": n for p, n in zip(STEP_PHASES, phases)}, **kw)


NEW = [  # phases add up to steps minus the final Stop
    with_new_fields(0, 21, (8, 10, 2, 0), 0, agent="c", run="r3", success=1, spl=0.5, failure="", dtg=0.0),
    with_new_fields(1, 41, (20, 12, 4, 4), 3, agent="c", run="r3"),
]


def test_step_breakdown_fallbacks_and_benchmark_when_records_carry_them():
    old, new = summarize([*RECORDS, *NEW], n_resamples=200)[::2]
    assert old.phase_steps is None and old.llm_fallbacks is None and old.benchmark is None
    assert new.benchmark == "small"
    assert new.phase_steps == {"lookaround": 14.0, "travel": 11.0, "approach": 3.0, "recovery": 2.0}
    assert new.phase_shares["lookaround"] == pytest.approx(28 / 62)  # of all the row's steps
    assert sum(new.phase_shares.values()) == pytest.approx(60 / 62)  # the final Stops aside
    assert (new.llm_fallbacks, new.fallback_share) == (1.5, 0.5)
    text = markdown_report(summarize([*RECORDS, *NEW], n_resamples=200))
    assert "| Agent | Run | Benchmark | N |" in text
    assert "| a | r1 | - | 4 |" in text and "| c | r3 | small | 2 |" in text
    assert "| 1.50 | 50.0 |" in text  # LLM fallbacks: mean, percent of episodes with any
    assert "## Where the steps go" in text
    assert "| c | r3 | 31.0 | 14.0 (45.2) | 11.0 (35.5) | 3.0 (9.7) | 2.0 (6.5) |" in text
    assert "| a | r1 | 55.0 | - | - | - | - |" in text
    row = json_rows(summarize(NEW, n_resamples=200))[0]
    assert row["steps_breakdown"]["travel"] == {"mean": 11.0, "share": pytest.approx(100 * 22 / 62)}
    assert row["llm_fallbacks"] == {"mean": 1.5, "episodes": 50.0} and row["benchmark"] == "small"


def test_a_row_with_the_fields_on_only_some_episodes_shows_none():
    (s,) = summarize([NEW[0], with_new_fields(5, 9, (1, 2, 3, 2), 0, agent="c", run="r3"),
                      record(6, agent="c", run="r3")], n_resamples=200)
    assert s.phase_steps is None and s.llm_fallbacks is None and s.benchmark == "small"


def test_several_runs_of_one_agent_warn_on_stderr(tmp_path, capsys):
    path = write(tmp_path / "r.jsonl", [*RECORDS, record(7, run="r9")])
    with pytest.warns(MixedRunsWarning, match=r"a: r1, r9"):
        summarize(load_results([path]), n_resamples=100)
    assert cli.main(["report", str(path), "--resamples", "100"]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1
    assert captured.err.startswith("voronav report: warning: rows come from different runs of the same agent "
                                   "(a: r1, r9)")
    assert "not comparable episode for episode" in captured.err
    assert "| a | r9 | 1 |" in captured.out


def test_ablation_rows_of_one_agent_are_named_by_their_files(tmp_path, capsys):
    """Runs of one agent from different files (an agent's ablations) are told apart by the files'
    names, less the prefix all files share; a lone run of an agent keeps its bare name."""
    paths = [write(tmp_path / "hard_plus.jsonl", RECORDS[:2]),
             write(tmp_path / "hard_plus-no-gain.jsonl", [record(i, run="r5") for i in range(2)]),
             write(tmp_path / "hard_b.jsonl", RECORDS[4:])]
    assert run_sources(paths) == {"r1": "plus", "r5": "plus-no-gain", "r2": "b"}
    with pytest.warns(MixedRunsWarning):
        summaries = summarize(load_results(paths), sources=run_sources(paths), n_resamples=50)
    assert row_labels(summaries) == ["a (plus)", "a (plus-no-gain)", "b"]
    with pytest.warns(MixedRunsWarning):  # without sources the run ids tell them apart
        assert row_labels(summarize(load_results(paths), n_resamples=50)) == ["a (r1)", "a (r5)", "b"]
    assert [r["source"] for r in json_rows(summaries)] == ["plus", "plus-no-gain", "b"]
    assert cli.main(["report", *map(str, paths), "--resamples", "50", "--csv", str(tmp_path / "t.csv")]) == 0
    out = capsys.readouterr().out
    assert "| a (plus-no-gain) | r5 | 2 |" in out and "| b | r2 | 1 |" in out
    with open(tmp_path / "t.csv") as f:
        assert [row["source"] for row in csv.DictReader(f)] == ["plus", "plus-no-gain", "b"]
    # Two runs in one file share its name: the Run column tells them apart, the label adds nothing.
    one = write(tmp_path / "one.jsonl", [*RECORDS[:2], record(7, run="r9")])
    with pytest.warns(MixedRunsWarning):
        both = summarize(load_results([one]), sources=run_sources([one]), n_resamples=50)
    assert row_labels(both, with_run=False) == ["a", "a"] and row_labels(both) == ["a (r1)", "a (r9)"]


def test_false_targets_per_episode_beside_the_failure_classes():
    counted = [record(i, false_targets=k) for i, k in enumerate((0, 2, 1, 0))]
    (row,) = summarize(counted, n_resamples=200)
    assert row.false_targets == pytest.approx(0.75)
    assert "False targets / ep" in markdown_report([row]) and "| 0.75 |" in markdown_report([row])
    (older,) = summarize(RECORDS[:4], n_resamples=200)  # files from before the counter: no value, no crash
    assert older.false_targets is None
