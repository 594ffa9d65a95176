#!/usr/bin/env bash
# Reproduce docs/results.md: every agent on one episode per dev house (109 episodes), ground-truth
# semantics, offline MiniLM scorer, seed 0; then the tables. Usage:
#   bash benchmarks/dev_results.sh [DEV_SPLIT] [OUT_DIR]
# Frames are rendered at 160x120 and mapped at full resolution (map downscale 1): the map keeps
# one pixel per 4x4 block of a 640x480 frame by default, so this is the same mapping input at a
# sixteenth of the rendering cost. "hard" episodes start at least 4 m (geodesic) from the goal.
set -euo pipefail
DEV=${1:-../shared/datasets/procthor/dev.jsonl.gz}
OUT=${2:-results/dev}
mkdir -p "$OUT"
COMMON=(--houses "$DEV" --per-house 1 --workers 2 --seed 0 --quiet
        --set env.camera.width=160 --set env.camera.height=120 --set agent.map.downscale=1)
for agent in random frontier voronoi voronav l3mvn voro-path voro-farsight; do
  voronav eval "${COMMON[@]}" --agent "$agent" --set episodes.min_geodesic_m=4.0 --out "$OUT/hard_$agent.jsonl"
done
for agent in random frontier voronoi voronav; do
  voronav eval "${COMMON[@]}" --agent "$agent" --out "$OUT/easy_$agent.jsonl"
done
voronav report "$OUT"/hard_*.jsonl --csv "$OUT/hard.csv"
voronav report "$OUT"/easy_*.jsonl --csv "$OUT/easy.csv"
