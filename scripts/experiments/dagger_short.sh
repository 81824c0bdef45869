#!/usr/bin/env bash
# The DAgger study of docs/plant.md on short/test, step by step (each step resumes).
# Usage: bash scripts/experiments/dagger_short.sh RUNS_DIR [SEED] [PATH_BASE]
# PATH_BASE (none, route or route_shape) names the run dagger_<PATH_BASE>_s<SEED>; without
# it the run is dagger_s<SEED> with the preset's path head.
# About 45 min on 2 cores per seed: 30 min of training, 2 x 4 to 9 min of learner
# rollouts, evaluations. Nothing else may run meanwhile: the training budget is timed.
set -euo pipefail
R=${1:-runs}
SEED=${2:-0}
BASE=${3:-}
NAME=dagger${BASE:+_$BASE}_s$SEED
mkdir -p "$R"
plantrl collect --split train --out "$R/data_train"
plantrl dagger --data "$R/data_train" --out "$R/$NAME" --preset cpu --seed "$SEED" ${BASE:+--path-base "$BASE"}
for k in 0 1; do
  plantrl evaluate --driver "bc:$R/$NAME/round_$k" --split test --out "$R/eval/${NAME}_r$k"
done
plantrl evaluate --driver "bc:$R/$NAME" --split test --out "$R/eval/$NAME"
plantrl evaluate --compare "$R/eval/$NAME" "$R/eval/${NAME}_r0"
