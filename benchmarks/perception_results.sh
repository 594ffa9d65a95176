#!/usr/bin/env bash
# Reproduce docs/results.md (section "Perception results, second round"): the large-perception tier (calibrated detector) and
# the first 32 hard dev episodes with the calibrated detector, for the five main agents and
# the target-handling ablation (voronav-plus with the first drop rule and with the first
# detection, voronav verifying); the held-out large homes for the five agents; then the
# tables. Usage:
#   bash benchmarks/perception_results.sh [DEV_SPLIT] [OUT_DIR]
# 160x120 frames mapped at full resolution, one worker.
set -euo pipefail
DEV=${1:-../shared/datasets/procthor/dev.jsonl.gz}
OUT=${2:-docs/results/perception2}
mkdir -p "$OUT"
FRAMES=(--set env.camera.width=160 --set env.camera.height=120 --set agent.map.downscale=1)
TIER=(--benchmark large-perception --workers 1 --seed 0 --quiet "${FRAMES[@]}")
DEVRUN=(--houses "$DEV" --per-house 1 --limit 32 --set episodes.min_geodesic_m=4.0 --set agent.detector=calibrated
        --workers 1 --seed 0 --quiet "${FRAMES[@]}")
# the first version of the verified mode's drop rule: close detections and misses alike, dropped after 2 misses
FIRST_DROP_RULE=(--set agent.target.hit_weight=1 --set agent.target.close_misses=2)
for set in dev tier; do
  if [ "$set" = dev ]; then RUN=("${DEVRUN[@]}"); else RUN=("${TIER[@]}"); fi
  for agent in random frontier voronoi voronav voronav-plus; do
    voronav eval "${RUN[@]}" --agent "$agent" --out "$OUT/${set}_$agent.jsonl"
  done
  voronav eval "${RUN[@]}" --agent voronav-plus "${FIRST_DROP_RULE[@]}" --out "$OUT/${set}_voronav-plus-first-drop-rule.jsonl"
  voronav eval "${RUN[@]}" --agent voronav-plus --set agent.target.mode=first --out "$OUT/${set}_voronav-plus-first.jsonl"
  voronav eval "${RUN[@]}" --agent voronav --set agent.target.mode=verified --out "$OUT/${set}_voronav-verified.jsonl"
done
# held out: large houses of a seed no setting was chosen on (20), episodes as the tier's
HELDOUT=(--houses generated-large:16:20 --per-house 2 --set episodes.min_geodesic_m=4.0 --set agent.detector=calibrated
         --workers 1 --seed 0 --quiet "${FRAMES[@]}")
for agent in voronav voronav-plus frontier random voronoi; do
  voronav eval "${HELDOUT[@]}" --agent "$agent" --out "$OUT/heldout_$agent.jsonl"
done
AGENTS=(random frontier voronoi voronav voronav-plus)
for set in tier dev heldout; do
  files=()
  for agent in "${AGENTS[@]}"; do files+=("$OUT/${set}_$agent.jsonl"); done
  voronav report "${files[@]}" --csv "$OUT/$set.csv" > "$OUT/$set.md"
done
for set in tier dev; do
  voronav report "$OUT/${set}"_voronav{,-verified}.jsonl "$OUT/${set}"_voronav-plus{-first,-first-drop-rule,}.jsonl \
    --csv "$OUT/ablation_$set.csv" > "$OUT/ablation_$set.md"
done
