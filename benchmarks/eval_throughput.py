"""Episodes per minute of ``voronav eval`` on the default benchmark, with 1 and 2 workers.

    python benchmarks/eval_throughput.py                          # default agent, generated:10:0, 2 per house
    python benchmarks/eval_throughput.py --agent random --limit 6 --set env.max_steps=100 --json

Each worker count runs the same episodes into a fresh results file; the time includes
starting the workers and building each house's env (what a user waits for), not loading
the houses and sampling the episodes. Also checks that all worker counts gave the same
results (ignoring wall_time_s).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="settings override (repeatable)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)

    settings = load_settings(None, args.set)
    agent = args.agent or default_agent()
    houses, episodes = load_benchmark(settings, args.houses, per_house=args.per_house, limit=args.limit)
    runs, results = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (int(w) for w in args.workers.split(",")):
            out = Path(tmp) / f"w{workers}.jsonl"
            started = time.perf_counter()
            summary = evaluate(EpisodeRunner(agent, settings, args.seed), houses, episodes, out, workers=workers,
                               progress=False)
            wall = time.perf_counter() - started
            records = read_results(out)
            steps = sum(r["steps"] for r in records)
            results[workers] = sorted(({k: v for k, v in r.items() if k != "wall_time_s"} for r in records),
                                      key=result_key)
            runs.append({
                "workers": workers, "episodes": len(records), "wall_s": round(wall, 2),
                "episodes_per_min": round(60.0 * len(records) / wall, 2), "steps_per_s": round(steps / wall, 1),
                "mean_steps": round(steps / max(len(records), 1), 1), "errors": summary.errors,
                "success": round(summary.success, 4), "spl": round(summary.spl, 4),
            })
    first = next(iter(results.values()))
    report = {
        "agent": agent, "houses": args.houses, "per_house": args.per_house, "limit": args.limit,
        "settings_overrides": args.set, "runs": runs,
        "identical_results": all(r == first for r in results.values()),
        "machine": {"cpus": len(os.sched_getaffinity(0)), "platform": platform.platform(),
                    "python": platform.python_version()},
    }
    if args.json:
        print(json.dumps(report))
    else:
        print(f"agent {agent} on {args.houses} ({len(episodes)} episodes), {report['machine']['cpus']} CPUs")
        for r in runs:
            print(f"  {r['workers']} worker(s): {r['episodes_per_min']:7.2f} episodes/min, {r['steps_per_s']:7.1f} "
                  f"steps/s, {r['mean_steps']} steps/episode, {r['wall_s']} s, Success {100 * r['success']:.1f}")
        print(f"  identical results across worker counts: {report['identical_results']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
