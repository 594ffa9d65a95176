#!/usr/bin/env bash
# Reproduce docs/results.md: every agent on one episode per dev house (109 episodes), ground-truth
# semantics, offline MiniLM scorer, seed 0, hard and easy episodes; voronav-plus and its
# ablations and scorer backends; then the `large` benchmark tier and held-out large houses (seed 10); then the
# tables. Usage:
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
# voronav-plus with one addition switched off at a time, on the hard dev episodes and the large tier
ABLATIONS=(no-sector:agent.plus.sector_lookaround=false no-gain:agent.plus.unexplored_gain=false
           nearest-node-first:agent.plus.decide_from_start=false no-continuation:agent.plus.continue_exploration=false
           no-wide-first:agent.plus.wide_openings_first=false)
for ablation in "${ABLATIONS[@]}"; do
  name=${ablation%%:*} setting=${ablation#*:}
  voronav eval "${COMMON[@]}" --agent voronav-plus --set episodes.min_geodesic_m=4.0 --set "$setting" \
    --out "$OUT/hard_plus-$name.jsonl"
  voronav eval --benchmark large --workers 2 --seed 0 --quiet "${FRAMES[@]}" --agent voronav-plus --set "$setting" \
    --out "$OUT/large_plus-$name.jsonl"
done
for agent in random frontier voronoi voronav voronav-plus; do
  voronav eval --benchmark large --workers 2 --seed 0 --quiet "${FRAMES[@]}" --agent "$agent" \
    --out "$OUT/large_$agent.jsonl"
  # held out: large houses of a seed no setting was chosen on, episodes as the large tier's
  voronav eval --houses generated-large:16:10 --per-house 2 --set episodes.min_geodesic_m=4.0 --workers 2 --seed 0 \
    --quiet "${FRAMES[@]}" --agent "$agent" --out "$OUT/heldout_$agent.jsonl"
done
# The scorer table (issue 18): voronav-plus with each scorer backend, the semantic override off
# (the default) and on, on the hard dev episodes and the large tier. The oracle and the prior are
# not methods: the oracle is privileged, the prior was fitted on these dev houses.
SCORERS=(none:"--llm none" oracle-ties:"--llm oracle" oracle:"--llm oracle --set agent.plus.semantic_override=true"
         prior:"--llm prior --set agent.plus.semantic_override=true" minilm-override:"--set agent.plus.semantic_override=true"
         minilm-rooms:"--set reasoning.minilm_method=rooms")
for scorer in "${SCORERS[@]}"; do
  name=${scorer%%:*}; read -r -a flags <<< "${scorer#*:}"
  voronav eval "${COMMON[@]}" --agent voronav-plus --set episodes.min_geodesic_m=4.0 "${flags[@]}" \
    --out "$OUT/hard_plus-$name.jsonl"
  voronav eval --benchmark large --workers 2 --seed 0 --quiet "${FRAMES[@]}" --agent voronav-plus "${flags[@]}" \
    --out "$OUT/large_plus-$name.jsonl"
done
# How often each scorer agrees with the oracle, on the same recorded decisions of plus (none)
python benchmarks/scorer_agreement.py --houses "$DEV" --limit 70 --llm none,prior,minilm --json > "$OUT/agreement_dev.json"
python benchmarks/scorer_agreement.py --houses generated-large:16:0 --limit 16 --llm none,prior,minilm --json \
  > "$OUT/agreement_large.json"
for tier in hard easy large heldout; do
  voronav report "$OUT"/${tier}_*.jsonl --csv "$OUT/$tier.csv" > "$OUT/$tier.md"
done
