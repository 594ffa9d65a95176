"""Benchmark: median time of one semantic-map update (depth + labels + pose) in a furnished box room.

    python benchmarks/map_bench.py [--json] [--repeats N]

Frames are rendered in closed form beforehand (voronav.mapping.synthetic), so only the
update is timed; the map is the default 48 m map. numpy's element-wise work here runs on
one core. Targets (issue): 160x120 frame <= 3 ms, 640x480 frame <= 15 ms.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import statistics
import time

from voronav.geometry.camera import CameraConfig
from voronav.geometry.pose import Pose
from voronav.mapping.config import MapConfig
from voronav.mapping.semantic_map import SemanticMap
from voronav.mapping.synthetic import Box, BoxRoom, render_box_room

# 7 x 6 m room with a bed, a sofa and a table (labels = their map category indices).
_CATS = MapConfig().categories
ROOM = BoxRoom(
    -3.52, -2.51, 3.47, 3.53,
    boxes=(
        Box(0.5, 1.0, 2.0, 3.0, 0.55, _CATS.index("bed")),
        Box(-3.0, -1.5, -2.1, 0.5, 0.8, _CATS.index("sofa")),
        Box(-1.0, -2.4, 0.2, -1.6, 0.75, _CATS.index("dining table")),
    ),
)

# (name, width, height, downscale): the two frame sizes, plus the reference pipeline.
SETTINGS = (("160x120", 160, 120, 1), ("640x480", 640, 480, 1), ("640x480/4", 640, 480, 4))


def median_map_update_ms(width: int = 640, height: int = 480, downscale: int = 4, repeats: int = 5,
                         config: MapConfig | None = None) -> float:
    """Median milliseconds of one ``SemanticMap.update`` over a 12 x 30 deg look-around
    (tilts 0 and -30 deg) in :data:`ROOM`, repeated ``repeats`` times after one warm-up."""
    cfg = dataclasses.replace(config or MapConfig(), downscale=downscale)
    cam = CameraConfig(width=width, height=height)
    poses = [Pose(0.3, -0.2, math.radians(30 * i), tilt) for tilt in (0.0, -math.radians(30)) for i in range(12)]
    frames = [render_box_room(ROOM, cam, p) for p in poses]
    m = SemanticMap.create(cfg, cam, 0.0, 0.0)
    times = []
    for rep in range(repeats + 1):
        for pose, (depth, labels) in zip(poses, frames):
            t = time.perf_counter()
            m.update(depth, pose, labels)
            if rep:
                times.append(time.perf_counter() - t)
    return 1000.0 * statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = {name: round(median_map_update_ms(w, h, k, args.repeats), 3) for name, w, h, k in SETTINGS}
    if args.json:
        print(json.dumps({"map_update_ms": results, "machine": platform.processor() or platform.machine(),
                          "python": platform.python_version()}))
    else:
        for (name, w, h, k), ms in zip(SETTINGS, results.values()):
            print(f"{name:>10} (downscale {k}): {ms:7.3f} ms median per update")


if __name__ == "__main__":
    main()
