"""Episodes per minute of ``voronav eval`` on the default benchmark, with 1 and 2 workers.

    python benchmarks/eval_throughput.py                          # default agent, generated:10:0, 2 per house
    python benchmarks/eval_throughput.py --agent random --limit 6 --set env.max_steps=100 --json

Each worker count runs the same episodes into a fresh results file; the time includes
starting the workers and building each house's env (what a user waits for), not loading
the houses and sampling the episodes. The worker counts take turns ``--repeats`` times, so
that a load from elsewhere on a shared machine spreads over all of them; the medians are
reported, with the CPU seconds each run used (this process and its workers) and the load
average before and after. Also checks that all runs gave the same results (ignoring
wall_time_s).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from voronav.eval.results import read_results, result_key
    from voronav.eval.runner import DEFAULT_HOUSES, DEFAULT_PER_HOUSE, EpisodeRunner, default_agent, evaluate, load_benchmark
    from voronav.settings import load_settings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agent", default=None, help="agent name or MODULE:ATTR (default: the CLI's default agent)")
    parser.add_argument("--houses", default=DEFAULT_HOUSES)
    parser.add_argument("--per-house", type=int, default=DEFAULT_PER_HOUSE)
    parser.add_argument("--limit", type=int, default=None, help="only the first N episodes")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="turns of all worker counts; medians are reported")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="settings override (repeatable)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)

    settings = load_settings(None, args.set)
    agent = args.agent or default_agent()
    houses, episodes = load_benchmark(settings, args.houses, per_house=args.per_house, limit=args.limit)
    counts = [int(w) for w in args.workers.split(",")]
    load_before = os.getloadavg()
    timed, results = {w: [] for w in counts}, []
    with tempfile.TemporaryDirectory() as tmp:
        for turn in range(args.repeats):
            for workers in counts:
                out = Path(tmp) / f"w{workers}-{turn}.jsonl"
                cpu = _cpu_seconds()
                started = time.perf_counter()
                summary = evaluate(EpisodeRunner(agent, settings, args.seed), houses, episodes, out, workers=workers,
                                   progress=False)
                timed[workers].append((time.perf_counter() - started, _cpu_seconds() - cpu))
                records = read_results(out)
                results.append(sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in records),
                                      key=result_key))
    runs = []
    for workers in counts:
        wall = statistics.median(t for t, _ in timed[workers])
        steps = sum(r["steps"] for r in results[0])
        runs.append({
            "workers": workers, "episodes": len(results[0]), "wall_s": round(wall, 2),
            "episodes_per_min": round(60.0 * len(results[0]) / wall, 2), "steps_per_s": round(steps / wall, 1),
            "speedup": round(statistics.median(t for t, _ in timed[counts[0]]) / wall, 2),
            "walls_s": [round(t, 2) for t, _ in timed[workers]], "cpu_s": [round(c, 1) for _, c in timed[workers]],
            "mean_steps": round(steps / max(len(results[0]), 1), 1), "errors": summary.errors,
            "success": round(summary.success, 4), "spl": round(summary.spl, 4),
        })
    report = {
        "agent": agent, "houses": args.houses, "per_house": args.per_house, "limit": args.limit,
        "settings_overrides": args.set, "repeats": args.repeats, "runs": runs,
        "identical_results": all(r == results[0] for r in results),
        "load_average": {"before": [round(v, 2) for v in load_before], "after": [round(v, 2) for v in os.getloadavg()]},
        "machine": {"cpus": len(os.sched_getaffinity(0)), "platform": platform.platform(),
                    "python": platform.python_version()},
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(f"agent {agent} on {args.houses} ({len(episodes)} episodes), {report['machine']['cpus']} CPUs")
        for r in runs:
            print(f"  {r['workers']} worker(s): {r['episodes_per_min']:7.2f} episodes/min (x{r['speedup']}), "
                  f"{r['steps_per_s']:7.1f} steps/s, {r['mean_steps']} steps/episode, median {r['wall_s']} s of "
                  f"{r['walls_s']}, CPU s {r['cpu_s']}, Success {100 * r['success']:.1f}")
        print(f"  identical results across runs: {report['identical_results']}; load average before "
              f"{report['load_average']['before']}, after {report['load_average']['after']}")
    return 0


def _cpu_seconds() -> float:
    """User + system CPU seconds of this process and of its finished child processes (the workers)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


if __name__ == "__main__":
    sys.exit(main())
