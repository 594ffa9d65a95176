"""`voronav compare`: paired differences on the shared episodes, and `voronav report --plot`."""

import json

import numpy as np
import pytest

from voronav import cli
from voronav.eval.report import MixedRunsWarning, load_results, summarize
from voronav.viz.report_plot import binned_means, distance_bins, report_figure

from .test_report import DOCS_RESULTS, record, write


def side(agent, run, spls, first=0, **kw):
    """Records of one run: episode i (from ``first``) with SPL spls[i]; success where SPL > 0."""
    return [record(first + i, agent=agent, run=run, spl=spl, success=int(spl > 0), sca=spl, sea=spl / 3,
                   failure="" if spl > 0 else "exploration", geodesic_distance=2.0 + i, **kw)
            for i, spl in enumerate(spls)]


def test_compare_json_is_the_mean_per_episode_difference(tmp_path, capsys):
    rng = np.random.default_rng(0)
    spl_a = np.round(rng.uniform(0, 1, 30) * (rng.random(30) < 0.7), 3)
    spl_b = np.round(np.clip(spl_a + rng.normal(0.05, 0.1, 30), 0, 1), 3)
    spl_b[:5] = spl_a[:5]  # five ties
    a = write(tmp_path / "a.jsonl", side("a", "ra", [*spl_a, 0.5]))  # one more episode (30) than B
    b = write(tmp_path / "b.jsonl", [*side("b", "rb", spl_b), *side("b", "rb", [0.2, 0.3], first=40)])
    assert cli.main(["compare", str(a), str(b), "--json", "--resamples", "1000"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 30 and out["left_out"] == {"a": 1, "b": 2, "differing": 0}
    assert out["a"] == {"path": str(a), "agent": "a", "run": "ra", "n": 31}
    for metric, va, vb in (("spl", spl_a, spl_b), ("success", spl_a > 0, spl_b > 0), ("sea", spl_a / 3, spl_b / 3)):
        diff = 100 * np.mean(vb.astype(float) - va.astype(float))
        assert out[metric]["diff"] == pytest.approx(diff)
        lo, hi = out[metric]["ci95"]
        assert lo <= diff <= hi
    assert out["dtg"] == {"diff": 0.0, "ci95": [0.0, 0.0], "n": 30}  # equal everywhere: no doubt
    assert out["wins"] == {"a": int(np.sum(spl_b < spl_a)), "b": int(np.sum(spl_b > spl_a)),
                           "ties": int(np.sum(spl_b == spl_a))}
    assert out["wins"]["ties"] >= 5 and sum(out["wins"].values()) == 30

    assert cli.main(["compare", str(a), str(b), "--resamples", "1000"]) == 0
    text = capsys.readouterr().out
    assert "30 episodes in both; left out: 1 only in A, 2 only in B" in text
    assert f"| SPL | {100 * np.mean(spl_b - spl_a):+.1f} | [" in text
    assert f"B better in {out['wins']['b']}, A better in {out['wins']['a']}, tied in {out['wins']['ties']}" in text


def test_compare_on_real_runs_matches_the_episodes(capsys):
    a, b = DOCS_RESULTS / "hard_frontier.jsonl", DOCS_RESULTS / "hard_voronav.jsonl"
    assert cli.main(["compare", str(a), str(b), "--json", "--resamples", "500"]) == 0
    out = json.loads(capsys.readouterr().out)
    ra, rb = load_results([a]), load_results([b])
    assert out["n"] == 109 and out["left_out"] == {"a": 0, "b": 0, "differing": 0}
    spl = {(r["scene_id"], r["episode_id"]): r["spl"] for r in ra}
    diff = 100 * np.mean([r["spl"] - spl[(r["scene_id"], r["episode_id"])] for r in rb])
    assert out["spl"]["diff"] == pytest.approx(diff) and out["spl"]["ci95"][0] <= diff <= out["spl"]["ci95"][1]
    # Easy and hard episodes share their ids but not their starts: nothing pairs.
    assert cli.main(["compare", str(DOCS_RESULTS / "easy_voronav.jsonl"), str(b)]) == 2
    assert "hold no episode in common: the 109 ids they share are different episodes" in capsys.readouterr().err


def test_same_ids_with_other_episodes_are_left_out(tmp_path, capsys):
    a = write(tmp_path / "a.jsonl", side("a", "ra", [0.5, 0.6, 0.7]))
    other = record(2, agent="b", run="rb", episode_digest="other")  # episode 2 of another episode file
    b = write(tmp_path / "b.jsonl", [*side("b", "rb", [0.4, 0.6]), other])
    assert cli.main(["compare", str(a), str(b), "--json", "--resamples", "200"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 2 and out["left_out"] == {"a": 0, "b": 0, "differing": 1}
    assert out["spl"]["diff"] == pytest.approx(-5.0)


def test_a_file_with_several_runs_needs_a_pick(tmp_path, capsys):
    a = write(tmp_path / "a.jsonl", [*side("a", "ra", [0.5, 0.6]), *side("a", "ra2", [0.1, 0.2])])
    b = write(tmp_path / "b.jsonl", side("b", "rb", [0.4, 0.4]))
    assert cli.main(["compare", str(a), str(b)]) == 2
    err = capsys.readouterr().err
    assert f"{a} holds 2 runs: ra (a, 2 episodes), ra2 (a, 2 episodes); pick one with --run-a RUN" in err
    assert cli.main(["compare", str(a), str(b), "--run-a", "ra2", "--json", "--resamples", "200"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["a"]["run"] == "ra2" and out["spl"]["diff"] == pytest.approx(25.0)
    assert cli.main(["compare", str(a), str(b), "--run-a", "ra", "--run-b", "nope"]) == 2
    assert "holds no run 'nope'; its runs: rb (b, 2 episodes)" in capsys.readouterr().err
    # Two runs of one file against each other.
    assert cli.main(["compare", str(a), str(a), "--run-a", "ra", "--run-b", "ra2", "--json", "--resamples", "200"]) == 0
    assert json.loads(capsys.readouterr().out)["wins"] == {"a": 2, "b": 0, "ties": 0}


def test_distance_bins_and_binned_means():
    d = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    edges = distance_bins(d, 3)
    assert edges.tolist() == pytest.approx([1.0, 2 + 2 / 3, 4 + 1 / 3, 6.0])
    assert binned_means(d, d, edges).tolist() == pytest.approx([1.5, 3.5, 5.5])  # the last bin holds 6
    assert binned_means(d[:2], d[:2], edges)[2] != binned_means(d[:2], d[:2], edges)[2]  # empty bin: NaN
    same = np.full(4, 3.0)
    assert distance_bins(same).tolist() == [3.0]
    assert binned_means(same, np.arange(4.0), np.array([3.0])).tolist() == [1.5]


def test_report_plot_writes_both_panels(tmp_path, capsys):
    records = [*side("a", "ra", [0.5, 0.0, 0.7, 0.2]), *side("b", "rb", [0.4, 0.6, 0.0, 0.9]), *side("b", "rb2", [1.0])]
    path = write(tmp_path / "r.jsonl", records)
    with pytest.warns(MixedRunsWarning):
        fig = report_figure(summarize(records, n_resamples=200), records)
    bars, lines = fig.axes
    assert len(bars.patches) == 2 * 3  # Success and SPL per row
    assert len(lines.lines) == 2 * 3  # Success and SPL per row, against distance
    assert [t.get_text() for t in bars.get_xticklabels()] == ["a", "b (rb)", "b (rb2)"]
    png = tmp_path / "plots" / "report.png"
    assert cli.main(["report", str(path), "--plot", str(png), "--resamples", "200"]) == 0
    assert f"wrote {png}" in capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.parametrize("command", ["report", "compare"])
def test_help_prints(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main([command, "--help"])
    assert exit_info.value.code == 0 and "--resamples" in capsys.readouterr().out
    assert "95 % intervals" in cli.build_parser().format_help()
