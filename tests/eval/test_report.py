"""Report tables against hand-computed means, and clear errors on bad results files."""

import csv
import json

import pytest

from voronav import cli
from voronav.eval.report import load_results, markdown_report, summarize, write_csv
from voronav.eval.results import ResultsFileError, ResultsWriter, TruncatedResultsWarning, read_results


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
    text = markdown_report(summarize(RECORDS))
    assert "| a | r1 | 4 | 50.0 | 35.0 | 47.5 | 10.0 | 0.68 | 55.0 |" in text
    assert "| b | r2 | 1 | 100.0 | 50.0 | 50.0 | 50.0 | 0.10 | 7.0 |" in text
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
    assert "## Results" in out and "| a | r1 | 4 | 50.0 |" in out and (tmp_path / "t.csv").exists()
    bad = tmp_path / "bad.jsonl"
    bad.write_text("{}\n")
    assert cli.main(["report", str(path), str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.jsonl: line 1: missing field" in err
    assert cli.main(["report", str(tmp_path / "none.jsonl")]) == 2
    assert "none.jsonl: no such results file" in capsys.readouterr().err
