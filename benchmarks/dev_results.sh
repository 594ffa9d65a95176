#!/usr/bin/env bash
# Reproduce docs/results.md: every agent on one episode per dev house (109 episodes), ground-truth
# semantics, offline MiniLM scorer, seed 0, hard and easy episodes; voronav-plus and its
# ablations; then every agent on the `large` benchmark tier; then the tables. Usage:
#   bash benchmarks/dev_results.sh [DEV_SPLIT] [OUT_DIR]
# Frames are rendered at 160x120 and mapped at full resolution (map downscale 1): the map keeps
# one pixel per 4x4 block of a 640x480 frame by default, so this is the same mapping input at a
# sixteenth of the rendering cost. "hard" episodes start at least 4 m (geodesic) from the goal.
set -euo pipefail
DEV=${1:-../shared/datasets/procthor/dev.jsonl.gz}
OUT=${2:-results/dev}
mkdir -p "$OUT"
FRAMES=(--set env.camera.width=160 --set env.camera.height=120 --set agent.map.downscale=1)
COMMON=(--houses "$DEV" --per-house 1 --workers 2 --seed 0 --quiet "${FRAMES[@]}")
AGENTS=(random frontier l3mvn voronoi voro-path voro-farsight voronav voronav-plus)
for agent in "${AGENTS[@]}"; do
  voronav eval "${COMMON[@]}" --agent "$agent" --set episodes.min_geodesic_m=4.0 --out "$OUT/hard_$agent.jsonl"
  voronav eval "${COMMON[@]}" --agent "$agent" --out "$OUT/easy_$agent.jsonl"
done
# voronav-plus with one addition switched off at a time
voronav eval "${COMMON[@]}" --agent voronav-plus --set episodes.min_geodesic_m=4.0 \
  --set agent.plus.sector_lookaround=false --out "$OUT/hard_plus-no-sector.jsonl"
voronav eval "${COMMON[@]}" --agent voronav-plus --set episodes.min_geodesic_m=4.0 \
  --set agent.plus.unexplored_gain=false --out "$OUT/hard_plus-no-gain.jsonl"
for agent in random frontier voronoi voronav voronav-plus; do
  voronav eval --benchmark large --workers 2 --seed 0 --quiet "${FRAMES[@]}" --agent "$agent" \
    --out "$OUT/large_$agent.jsonl"
done
for tier in hard easy large; do
  voronav report "$OUT"/${tier}_*.jsonl --csv "$OUT/$tier.csv" > "$OUT/$tier.md"
done
