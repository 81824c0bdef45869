#!/usr/bin/env bash
# The measurement behind the report on the default models: expert data on short/train, the
# default DAgger model of IL seeds 0, 1 and 2, the default fine-tuning of each, closed-loop
# evaluations on all short/test and wide/test routes (expert, lane follower, and per seed IL,
# RL and RL with its crash map at identity), the eight probes on all probe seeds, and the
# report with each RL model paired against the IL of its own seed.
#
#   bash scripts/setup.sh                     # once
#   bash scripts/default_models.sh [OUT]      # OUT defaults to out/default_models
#
# Each step is skipped when its result exists, so a killed run resumes where it stopped
# (collection, DAgger and fine-tuning also resume inside). Several hours on 2 cores: one
# DAgger about 55 min, one fine-tuning about 75 min, one evaluation about 2 min.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v plantrl > /dev/null; then . .venv/bin/activate; fi
OUT="${1:-out/default_models}"
SEEDS=(0 1 2)
# DAgger's optimizer steps per stage (BC, round 1, round 2), pinned to what its 30-minute
# budget gave each seed, so that a model does not depend on the machine's load
declare -A STAGE_STEPS=([0]=1320,1080,1427 [1]=1329,1016,1514 [2]=886,1091,1614)

step() { echo "[default_models] $(date +%T) $*"; }

if [ ! -f "$OUT/data/index.json" ]; then
  step "expert data: short/train"
  plantrl collect --suite short --split train --out "$OUT/data"
fi
for s in "${SEEDS[@]}"; do
  if [ ! -f "$OUT/il-s$s/model.pt" ]; then
    step "DAgger, IL seed $s"
    plantrl dagger --data "$OUT/data" --out "$OUT/il-s$s" --model-preset cpu --seed "$s" \
      --stage-steps "${STAGE_STEPS[$s]}"
  fi
  if [ ! -f "$OUT/rl-s$s/model.pt" ]; then
    step "fine-tuning, IL seed $s"
    plantrl finetune --init "$OUT/il-s$s" --out "$OUT/rl-s$s"
  fi
done

drivers=(expert:expert lane-follower:lane-follower)
for s in "${SEEDS[@]}"; do
  drivers+=("bc-s$s:bc:$OUT/il-s$s" "ppo-s$s:ppo:$OUT/rl-s$s" "ppo-nomap-s$s:ppo-nomap:$OUT/rl-s$s")
done
for suite in short wide; do
  for entry in "${drivers[@]}"; do
    name="${entry%%:*}"
    if [ ! -f "$OUT/eval/$suite/$name/summary.json" ]; then
      step "evaluate $name on $suite/test"
      plantrl evaluate --driver "${entry#*:}" --suite "$suite" --split test --out "$OUT/eval/$suite/$name"
    fi
  done
done

probe_args=()
for entry in "${drivers[@]}"; do probe_args+=(--driver "${entry#*:}"); done
if [ ! -f "$OUT/probes/done" ]; then
  step "the eight probes, all probe seeds"
  plantrl probe all "${probe_args[@]}" --out "$OUT/probes"
  touch "$OUT/probes/done"
fi

step "report"
plantrl report "$OUT"/eval/short/* "$OUT"/eval/wide/* --probes "$OUT/probes" --baseline bc-s0 \
  --out "$OUT/report.md" --preamble "The expert, the lane follower, and for IL seeds 0, 1 and 2 the \
default DAgger model (bc-sK), its default fine-tuning (ppo-sK) and that model with its crash map at \
identity (ppo-nomap-sK); made by scripts/default_models.sh."
