#!/usr/bin/env bash
# The paper's map-token ablation, the other way round: our `cpu` preset has no map token,
# so this adds one. It records the expert data again with map rasters (the same routes and
# samples as `data_train`, each with its 128 x 128 raster), trains BC of the `cpu` preset
# with the map token for 4 epochs (the 1760 steps of round 0 of `dagger_short.sh`), scores
# it on short/test and pairs it against that round-0 model, which has no map token.
# --map-width 16: a quarter of ResNet-18's channels, so that a step costs about 2.3 times a
# map-less one on 2 cores instead of about 4 times (docs/plant.md). Nothing else may run
# meanwhile.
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
