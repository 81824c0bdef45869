#!/usr/bin/env bash
# The paper's map-token ablation, the other way round: our `cpu` preset has no map token,
# so this adds one. It records the expert data again with map rasters (the same routes and
# samples as `data_train`, each with its 128 x 128 raster), trains BC of the `cpu` preset
# with the map token for 4 epochs (the 1760 steps of round 0 of `dagger_short.sh`), scores
# it on short/test and pairs it against that round-0 model, which has no map token.
# --map-width 16: a quarter of ResNet-18's channels. It trained at 161 samples/s on the idle
# 2 cores, against 334 without the token (docs/plant.md); width 32 was 1.6 times slower
# again in a timing of 10 steps with a PPO run beside it. Here the collection took 26 min
# (one worker, beside a PPO run), training 23 min and the evaluation 6 min. Nothing else
# should run during training.
# Usage: bash scripts/experiments/map_ablation.sh RUNS_DIR [SEED]
set -euo pipefail
R=${1:-runs}
SEED=${2:-0}
NAME=bc_map16_s$SEED
plantrl collect --split train --out "$R/data_train_map" --map-raster
plantrl train-bc --data "$R/data_train_map" --out "$R/$NAME" --preset cpu --epochs 4 --seed "$SEED" \
  --map-token --map-width 16
plantrl evaluate --driver "bc:$R/$NAME" --split test --out "$R/eval/$NAME"
plantrl evaluate --compare "$R/eval/$NAME" "$R/eval/dagger_s${SEED}_r0"
