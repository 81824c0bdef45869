#!/usr/bin/env bash
# The paper's input-range ablation: BC of the `cpu` preset, 4 epochs on the expert data
# (the 1760 steps of round 0 of `dagger_short.sh`, seed 0), with the original PlanT's 30 m
# circle instead of PlanT 2.0's ellipse, scored on short/test and paired against that
# round-0 model. About 13 min on 2 cores; nothing else may run meanwhile.
# Usage: bash scripts/experiments/range_ablation.sh RUNS_DIR [SEED]
set -euo pipefail
R=${1:-runs}
SEED=${2:-0}
NAME=bc_circle30_s$SEED
plantrl train-bc --data "$R/data_train" --out "$R/$NAME" --preset cpu --epochs 4 --seed "$SEED" \
  --object-range circle30
plantrl evaluate --driver "bc:$R/$NAME" --split test --out "$R/eval/$NAME"
plantrl evaluate --compare "$R/eval/$NAME" "$R/eval/dagger_s${SEED}_r0"
