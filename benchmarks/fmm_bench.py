"""Benchmark: median time of one FMM local-policy step (``LocalPolicy.act``).

    python benchmarks/fmm_bench.py [--json] [--repeats N]

A furnished 10 x 10 m flat (200 x 200 cells: four 5 x 5 m rooms joined by 0.9 m doors)
sits in the middle of the default 48 m map (960 x 960 cells, 5 cm). The map is known and
fixed; the agent tours eight subgoals in the four rooms (1.5-7 m apart, through doors),
each ``act`` is timed and its action applied with a plain kinematic model (0.25 m forward,
30 deg turns; the planner keeps clear of the obstacles, so no collision model is needed).
``window`` is the flat's bounding box, as the agent passes ``SemanticMap.explored_bbox()``.
Also reported: the first call towards the far corner, an unreachable goal, and the tour with
the crop disabled (FMM on the whole window), which shows what the ellipse crop saves.
Target (issue): the whole agent step <= 15 ms, so a few ms here.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import statistics
import time

import numpy as np

from voronav.sim.actions import Action
from voronav.planning.local_policy import LocalPolicy, LocalPolicyConfig, PlanStatus

MAP_CELLS = 960
FLAT = (380, 580, 380, 580)  # rows r0:r1, cols c0:c1 of the flat
START = (420.5, 400.5, 0.0)  # (row, col, yaw)
# subgoal cells: around the four rooms, through the doors
TOUR = ((450, 450), (540, 410), (550, 550), (430, 550), (470, 520), (410, 420), (560, 460), (400, 560))
FAR_GOAL = (560, 560)
CLOSET = (384, 452)  # corner (row, col) of a sealed closet; its centre is the unreachable goal
WALL = 2  # wall thickness, cells


def flat_map() -> np.ndarray:
    """(960, 960) bool obstacles: the flat's walls (doors left open) and furniture."""
    obs = np.zeros((MAP_CELLS, MAP_CELLS), bool)
    r0, r1, c0, c1 = FLAT
    mid_r, mid_c = (r0 + r1) // 2, (c0 + c1) // 2
    obs[r0:r0 + WALL, c0:c1] = obs[r1 - WALL:r1, c0:c1] = True
    obs[r0:r1, c0:c0 + WALL] = obs[r0:r1, c1 - WALL:c1] = True
    obs[r0:r1, mid_c:mid_c + WALL] = True
    obs[mid_r:mid_r + WALL, c0:c1] = True
    for rows, cols in (((420, 438), (mid_c, mid_c + WALL)), ((520, 538), (mid_c, mid_c + WALL)),
                       ((mid_r, mid_r + WALL), (420, 438)), ((mid_r, mid_r + WALL), (520, 538))):
        obs[rows[0]:rows[1], cols[0]:cols[1]] = False  # 0.9 m doors
    for a, b, c, d in ((382, 422, 520, 552), (440, 452, 385, 420), (500, 530, 440, 470),
                       (560, 578, 500, 540), (520, 540, 545, 560), (455, 470, 540, 570)):
        obs[a:b, c:d] = True  # bed, sofa, tables, cupboards
    r, c = CLOSET
    obs[r:r + 24, c:c + 24] = True
    obs[r + WALL:r + 24 - WALL, c + WALL:c + 24 - WALL] = False  # a sealed 1.2 m closet
    return obs


def _apply(pose: tuple[float, float, float], action: Action, cfg: LocalPolicyConfig, forward_m: float = 0.25):
    r, c, yaw = pose
    if action == Action.MOVE_FORWARD:
        n = forward_m / cfg.cell_m
        return r + n * math.cos(yaw), c + n * math.sin(yaw), yaw
    turn = math.radians(cfg.turn_deg)
    return r, c, yaw + (turn if action == Action.TURN_RIGHT else -turn if action == Action.TURN_LEFT else 0.0)


def tour_times(config: LocalPolicyConfig | None = None, max_steps: int = 150) -> tuple[list[float], int]:
    """Seconds of every ``act`` call over :data:`TOUR`, and how many subgoals were reached."""
    cfg = config or LocalPolicyConfig()
    obs = flat_map()
    window = (slice(FLAT[0], FLAT[1]), slice(FLAT[2], FLAT[3]))
    policy = LocalPolicy(shape=obs.shape, config=cfg)
    visited = np.zeros_like(obs)
    pose, times, reached = START, [], 0
    for goal in TOUR:
        goal = np.array([goal])
        for _ in range(max_steps):
            visited[math.floor(pose[0]), math.floor(pose[1])] = True
            t = time.perf_counter()
            step = policy.act(obs, visited, goal, pose[:2], pose[2], window=window)
            times.append(time.perf_counter() - t)
            if step.status != PlanStatus.MOVING:
                reached += step.status == PlanStatus.REACHED
                break
            pose = _apply(pose, step.action, cfg)
    return times, reached


def median_fmm_ms(repeats: int = 1, config: LocalPolicyConfig | None = None) -> float:
    """Median milliseconds of one ``LocalPolicy.act`` over the :data:`TOUR` (repeated ``repeats``
    times after one warm-up tour). Key ``fmm_ms`` of ``voronav bench``."""
    tour_times(config)
    times = [t for _ in range(repeats) for t in tour_times(config)[0]]
    return 1000.0 * statistics.median(times)


def single_call_ms(goal, repeats: int = 5, config: LocalPolicyConfig | None = None) -> tuple[float, str]:
    """Median milliseconds of a first ``act`` (no history) from :data:`START` towards ``goal`` cells."""
    obs = flat_map()
    window = (slice(FLAT[0], FLAT[1]), slice(FLAT[2], FLAT[3]))
    times = []
    for _ in range(repeats + 1):
        policy = LocalPolicy(shape=obs.shape, config=config)
        t = time.perf_counter()
        step = policy.act(obs, np.zeros_like(obs), np.asarray(goal), START[:2], START[2], window=window)
        times.append(time.perf_counter() - t)
    return 1000.0 * statistics.median(times[1:]), step.status.value


def run(repeats: int) -> dict:
    cfg = LocalPolicyConfig()
    results = {}
    for name, c in (("proximity", cfg), ("no_proximity", dataclasses.replace(cfg, proximity_cost=False)),
                    ("proximity_full_window", dataclasses.replace(cfg, crop_extra_m=1e3))):
        tour_times(c)  # warm-up
        times, reached = [], 0
        for _ in range(repeats):
            t, reached = tour_times(c)
            times += t
        ms = sorted(1000.0 * t for t in times)
        results[name] = {"median_ms": round(statistics.median(ms), 3), "p90_ms": round(ms[int(0.9 * len(ms))], 3),
                         "max_ms": round(ms[-1], 3), "calls": len(ms) // repeats, "reached": f"{reached}/{len(TOUR)}"}
    sealed = [(CLOSET[0] + 12, CLOSET[1] + 12)]
    for name, goal in (("first_call_far_goal", [FAR_GOAL]), ("unreachable_goal", sealed)):
        ms, status = single_call_ms(goal)
        results[name] = {"median_ms": round(ms, 3), "status": status}
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeats", type=int, default=3, help="tours per setting")
    args = parser.parse_args()
    results = run(args.repeats)
    if args.json:
        print(json.dumps({"fmm_ms": results, "machine": platform.processor() or platform.machine(),
                          "python": platform.python_version(), "map_cells": MAP_CELLS, "flat_cells": 200}))
    else:
        for name, r in results.items():
            print(f"{name:>22}: " + ", ".join(f"{k} {v}" for k, v in r.items()))


if __name__ == "__main__":
    main()
