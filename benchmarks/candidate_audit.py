"""What the verified target mode made of its candidates: at the end of each episode, every
candidate the tracker kept, whether it lies on a true goal object, and whether it was
confirmed or dropped. Counts true objects dropped and false ones confirmed.

    PYTHONPATH=$PWD python benchmarks/candidate_audit.py [--limit 32] [--agent voronav-plus] [--set NAME=VALUE ...]

The hard dev episodes with the calibrated detector, as docs/results.md (section "Perception results, second round") runs them
(160x120 frames, map at full resolution, seed 0); ``--set`` as for ``voronav eval``.
"""

from __future__ import annotations

import argparse

from voronav.eval.runner import EpisodeRunner, load_benchmark
from voronav.eval.sighting import goal_distance_m, goal_objects
from voronav.settings import load_settings

DEV = "../shared/datasets/procthor/dev.jsonl.gz"
SETTINGS = ("episodes.min_geodesic_m=4.0", "agent.detector=calibrated", "env.camera.width=160",
            "env.camera.height=120", "agent.map.downscale=1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", default=DEV)
    parser.add_argument("--limit", type=int, default=32)
    parser.add_argument("--agent", default="voronav-plus")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    settings = load_settings(None, [*SETTINGS, *args.set])
    houses, episodes = load_benchmark(settings, args.houses, per_house=1, limit=args.limit)
    runner = EpisodeRunner(args.agent, settings, 0)
    agent = runner.make_agent()
    if agent.tracker is None:
        raise SystemExit(f"{args.agent}: its target mode is {agent.target.mode!r}; the audit needs agent.target.mode=verified")
    radius = settings.eval.detection_radius_m
    totals = {"true dropped": 0, "true confirmed": 0, "false dropped": 0, "false confirmed": 0}
    print("| episode | goal | Success | steps | candidate (x, z) | to a goal (m) | views | confidence | close hits / misses | outcome |")
    print("|---|---|---:|---:|---|---:|---:|---:|---:|---|")
    by_id = {h.id: h for h in houses}
    for episode in episodes:
        house = by_id[episode.scene_id]
        for record in runner.run_house(house, [episode], agent):
            objects = goal_objects(house, record["object_category"])
            for c in agent.tracker.candidates:
                distance = float(goal_distance_m([tuple(c.xz)], objects)[0])
                true = distance <= radius
                outcome = "dropped" if c.dropped else "confirmed" if c.confirmed(agent.target) else "open"
                if outcome != "open":
                    totals[f"{'true' if true else 'false'} {outcome}"] += 1
                print(f"| {record['episode_id']} | {record['object_category']} | {record['success']} | {record['steps']} "
                      f"| ({c.xz[0]:.2f}, {c.xz[1]:.2f}) | {distance:.2f} | {len(c.confidences)} "
                      f"| {c.fused_confidence:.2f} | {c.close_hits} / {c.close_misses} | {outcome} |")
    print()
    print(", ".join(f"{k}: {v}" for k, v in totals.items()) + f" (a candidate is true within {radius:g} m of a goal's footprint)")


if __name__ == "__main__":
    main()
