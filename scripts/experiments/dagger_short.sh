#!/usr/bin/env bash
# The DAgger study of docs/plant.md on short/test, step by step (each step resumes).
# Usage: bash scripts/experiments/dagger_short.sh RUNS_DIR [SEED]
# About 50 min on 2 cores per seed: 30 min of training, 2 x 7 min of learner rollouts,
# evaluations. Nothing else may run meanwhile: the training budget is timed.
set -euo pipefail
R=${1:-runs}
SEED=${2:-0}
mkdir -p "$R"
plantrl collect --split train --out "$R/data_train"
plantrl dagger --data "$R/data_train" --out "$R/dagger_s$SEED" --preset cpu --seed "$SEED"
for k in 0 1; do
  plantrl evaluate --driver "bc:$R/dagger_s$SEED/round_$k" --split test --out "$R/eval/dagger_s${SEED}_r$k"
done
plantrl evaluate --driver "bc:$R/dagger_s$SEED" --split test --out "$R/eval/dagger_s$SEED"
plantrl evaluate --compare "$R/eval/dagger_s$SEED" "$R/eval/dagger_s${SEED}_r0"
