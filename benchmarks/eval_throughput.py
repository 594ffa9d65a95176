"""Episodes per minute of ``voronav eval`` on the default benchmark, with 1 and 2 workers.

    python benchmarks/eval_throughput.py                          # what a bare `voronav eval` runs
    python benchmarks/eval_throughput.py --benchmark small --limit 8   # 8 small-house VoroNav episodes
    python benchmarks/eval_throughput.py --benchmark small --agent random --limit 6 --json

By default it runs what a bare ``voronav eval`` runs: the default benchmark tier
(``voronav.eval.benchmarks.DEFAULT_BENCHMARK``, ``large``: 32 episodes in
``generated-large:16:0`` with its settings) with the default agent (``voronav``), under the
same run id; ``--benchmark`` names another tier. Each worker count runs the same episodes
into a fresh results file, each run in a fresh process; the time includes starting that
process (importing voronav), the workers' start-up (importing, loading the model, numba's
compilation) and building each house's env (what a user waits for), not loading the houses
and sampling the episodes. The worker
counts take turns ``--repeats`` times, so that a load from elsewhere on a shared machine
spreads over all of them; the medians are reported, with each run's wall seconds, the CPU
seconds it used (its process and the workers), the seconds its episodes took by their own
clocks (``wall_time_s`` summed: the rest of a run is start-up, env building and idle
workers), the ``ceiling`` those give the speedup (this worker count over the first, times the
first count's episode seconds over this count's: what no start-up and a perfectly even split
would reach, less only what workers running side by side slow each other down), and the load
average before and after. Also checks that all runs gave the same
results (ignoring wall_time_s).

Start-up per worker (``startup``), each in a fresh process, median over the turns: how long
a worker takes from its start until it can take its first episode, ``ready_s`` (forked, the
backend's default here: the agent comes built from its parent, with the models it loads
lazily loaded, which took ``parent_build_s``; spawned: it imports voronav and builds its
own), and what its first
episode pays on top for what the agent loads lazily (the sentence model at the first
decision), ``first_episode_extra_s``: that episode's wall seconds minus those of the same
episode run again right after (which also finds its texts' embeddings cached). The probe
workers' thread pools are sized as in a run with the largest worker count.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from voronav.eval.benchmarks import BENCHMARKS, DEFAULT_BENCHMARK, get_benchmark
    from voronav.eval.results import read_results, result_key
    from voronav.eval.runner import EpisodeRunner, default_agent, episode_set_digest, load_benchmark
    from voronav.settings import load_settings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", default=None, help="agent name or MODULE:ATTR (default: the CLI's default agent)")
    parser.add_argument("--benchmark", default=DEFAULT_BENCHMARK.name, choices=list(BENCHMARKS),
                        help=f"benchmark tier (default: {DEFAULT_BENCHMARK.name}, what a bare `voronav eval` runs)")
    parser.add_argument("--limit", type=int, default=None, help="only the first N episodes")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="turns of all worker counts; medians are reported")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="settings override (repeatable)")
    parser.add_argument("--keep", default=None, metavar="DIR",
                        help="write the results files w<WORKERS>-<TURN>.jsonl there (default: a temporary folder)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)

    bench = get_benchmark(args.benchmark)
    # As `voronav eval` builds its run: the tier's settings under --set, the run id over the whole set.
    settings = load_settings(None, [*bench.overrides, *args.set])
    agent = args.agent or default_agent()
    houses, episodes = load_benchmark(settings, bench.houses, per_house=bench.per_house,
                                      episode_seed=bench.episode_seed)
    runner = EpisodeRunner(agent, settings, args.seed, benchmark=bench.id, episode_set=episode_set_digest(episodes))
    episodes = episodes[: args.limit]
    counts = [int(w) for w in args.workers.split(",")]
    load_before = os.getloadavg()
    timed, results, episode_s = {w: [] for w in counts}, [], {w: [] for w in counts}
    spawn = multiprocessing.get_context("spawn")
    with contextlib.ExitStack() as stack:
        folder = Path(args.keep) if args.keep else Path(stack.enter_context(tempfile.TemporaryDirectory()))
        folder.mkdir(parents=True, exist_ok=True)
        for turn in range(args.repeats):
            for workers in counts:
                out = folder / f"w{workers}-{turn}.jsonl"
                out.unlink(missing_ok=True)
                cpu = _cpu_seconds()
                started = time.perf_counter()
                run = spawn.Process(target=_evaluate, args=(runner, houses, episodes, out, workers))
                run.start()
                run.join()
                timed[workers].append((time.perf_counter() - started, _cpu_seconds() - cpu))
                if run.exitcode != 0:
                    raise SystemExit(f"the evaluation with {workers} worker(s) failed (exit code {run.exitcode})")
                records = read_results(out)
                episode_s[workers].append(sum(r["wall_time_s"] for r in records))
                results.append(sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in records),
                                      key=result_key))
    # The shortest episode with a decision after the first (the first is the look around, before
    # any scoring), so that its first run loads what the agent loads lazily.
    probe = min(results[0], key=lambda r: (r["decisions"] < 2, r["steps"]))
    probe_episode = next(ep for ep in episodes if (ep.scene_id, ep.episode_id) == (probe["scene_id"], probe["episode_id"]))
    startup = _startup_medians([_measure_startup(runner, houses, probe_episode, max(counts))
                                for _ in range(args.repeats)])
    runs = []
    for workers in counts:
        wall = statistics.median(t for t, _ in timed[workers])
        steps = sum(r["steps"] for r in results[0])
        runs.append({
            "workers": workers, "episodes": len(results[0]), "wall_s": round(wall, 2),
            "episodes_per_min": round(60.0 * len(results[0]) / wall, 2), "steps_per_s": round(steps / wall, 1),
            "speedup": round(statistics.median(t for t, _ in timed[counts[0]]) / wall, 2),
            "walls_s": [round(t, 2) for t, _ in timed[workers]], "cpu_s": [round(c, 1) for _, c in timed[workers]],
            "episode_s": [round(t, 1) for t in episode_s[workers]],
            # The speedup with no start-up and a perfectly even split: the workers' count over
            # how much longer the same episodes take by their own clocks when run side by side
            # (shared caches, memory bandwidth and hyperthreads slow each worker down).
            "ceiling": round(workers * statistics.median(episode_s[counts[0]]) / counts[0]
                             / statistics.median(episode_s[workers]), 2),
            "mean_steps": round(steps / max(len(results[0]), 1), 1),
            "errors": sum(1 for r in results[0] if r["error"]),
            "success": round(statistics.mean(r["success"] for r in results[0]), 4),
            "spl": round(statistics.mean(r["spl"] for r in results[0]), 4),
        })
    report = {
        "agent": agent, "benchmark": bench.id, "houses": bench.houses, "per_house": bench.per_house,
        "limit": args.limit,
        "settings_overrides": args.set, "repeats": args.repeats, "runs": runs,
        "startup": {"episode": probe["episode_id"], **startup},
        "identical_results": all(r == results[0] for r in results),
        "load_average": {"before": [round(v, 2) for v in load_before], "after": [round(v, 2) for v in os.getloadavg()]},
        "machine": {"cpus": len(os.sched_getaffinity(0)), "platform": platform.platform(),
                    "python": platform.python_version()},
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(f"agent {agent} on benchmark {bench.id}, {bench.houses} ({len(episodes)} episodes), "
              f"{report['machine']['cpus']} CPUs")
        for r in runs:
            print(f"  {r['workers']} worker(s): {r['episodes_per_min']:7.2f} episodes/min (x{r['speedup']}), "
                  f"{r['steps_per_s']:7.1f} steps/s (at most x{r['ceiling']} with no start-up), "
                  f"{r['mean_steps']} steps/episode, median {r['wall_s']} s of "
                  f"{r['walls_s']}, CPU s {r['cpu_s']}, episodes' own s {r['episode_s']}, "
                  f"Success {100 * r['success']:.1f}")
        print(f"  start-up, probed with episode {probe['episode_id']} ({probe['steps']} steps):")
        for method, t in startup.items():
            print(f"    a {method} worker: ready after {t['ready_s']} s"
                  + (f" (its parent built the agent in {t['parent_build_s']} s)" if "parent_build_s" in t else "")
                  + f", then {t['first_episode_extra_s']} s more in its first episode")
        print(f"  identical results across runs: {report['identical_results']}; load average before "
              f"{report['load_average']['before']}, after {report['load_average']['after']}")
    if not report["identical_results"]:  # worker counts must not change what the episodes give
        print("eval_throughput: the runs gave different results", file=sys.stderr)
        return 1
    return 0


def _evaluate(runner, houses, episodes, out: Path, workers: int) -> None:
    """One evaluation in a process of its own (spawned, so it starts as bare as a `voronav eval`
    does): in one process, a worker that ran before would already hold the loaded model and
    numba's compiled code, and the one-worker runs after the first would skip that start-up."""
    from voronav.eval.runner import evaluate

    evaluate(runner, houses, episodes, out, workers=workers, progress=False)


def _measure_startup(runner, houses, episode, workers: int) -> dict:
    """Start-up of one forked and one spawned worker of a run with ``workers`` workers (their
    thread pools sized as that run sizes them), measured in a process of its own (as bare as
    a `voronav eval`); see the module docstring."""
    spawn = multiprocessing.get_context("spawn")
    results = spawn.Queue()
    probe = spawn.Process(target=_startup_probe, args=(runner, houses, episode, results, workers))
    probe.start()
    measured = results.get()
    probe.join()
    return measured


def _startup_probe(runner, houses, episode, results, workers: int) -> None:
    from voronav.eval.parallel import _build_agent, _threads_per_worker

    house = next(h for h in houses if h.id == episode.scene_id)
    queue = multiprocessing.get_context("spawn").Queue()
    measured = {}
    for method in ("fork", "spawn"):
        ctx = multiprocessing.get_context(method)
        # Thread pools as voronav.eval.parallel.run_processes sizes them: with a pool per CPU
        # the probe's forked worker spent 3.6 s more on its first episode at load 8 (idle
        # OpenMP threads spinning), against 0.5 s with one thread.
        with _threads_per_worker(workers):
            started = time.perf_counter()
            agent = _build_agent(runner) if method == "fork" else None
            built = time.perf_counter()
            worker = ctx.Process(target=_startup_worker, args=(runner, agent, house, episode, queue, built))
            worker.start()
        ready, cold, warm = queue.get()
        worker.join()
        measured[method] = {"ready_s": ready, "first_episode_extra_s": cold - warm}
        if method == "fork":
            measured[method]["parent_build_s"] = built - started
    results.put(measured)


def _startup_worker(runner, agent, house, episode, queue, started: float) -> None:
    """A worker's start: seconds from ``started`` (perf_counter of the parent, the same clock
    on Linux) until the agent is built, then its first episode's wall seconds, then the same
    episode's again."""
    agent = agent or runner.make_agent()
    ready = time.perf_counter() - started
    walls = []
    for _ in range(2):
        begun = time.perf_counter()
        list(runner.run_house(house, [episode], agent))
        walls.append(time.perf_counter() - begun)
    queue.put((ready, *walls))


def _startup_medians(measured: list[dict]) -> dict:
    return {method: {key: round(statistics.median(m[method][key] for m in measured), 3) for key in measured[0][method]}
            for method in measured[0]}


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its finished child processes (each
    evaluation's process and its workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


if __name__ == "__main__":
    sys.exit(main())
