"""Worker processes: episodes dispatched one at a time, each recorded exactly once, resumable."""

import json

from voronav.eval.parallel import _episode_chunks, run_processes
from voronav.eval.results import read_results, result_key
from voronav.eval.runner import evaluate

from tests.eval.test_runner import bench, settings, strip_time, wander_runner  # noqa: F401 (fixtures)


def test_houses_are_split_into_single_episodes_in_order():
    chunks = [("a", ["a:0", "a:1", "a:2"]), ("b", []), ("c", ["c:0"])]
    assert _episode_chunks(chunks) == [("a", ["a:0"]), ("a", ["a:1"]), ("a", ["a:2"]), ("c", ["c:0"])]


def test_every_episode_comes_back_once_from_the_workers(settings, bench):
    houses, episodes = bench
    runner = wander_runner(settings)
    chunks = [(h, [ep for ep in episodes if ep.scene_id == h.id]) for h in houses]
    records = list(run_processes(runner, chunks, 2))
    assert sorted((r["scene_id"], r["episode_id"]) for r in records) == sorted(
        (ep.scene_id, ep.episode_id) for ep in episodes)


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
