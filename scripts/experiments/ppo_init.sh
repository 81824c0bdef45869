#!/usr/bin/env bash
# Rebuild the PPO fine-tunings' starting model of docs/ppo.md, the `route_shape` DAgger model
# of one seed, with the step counts its first build recorded
# (docs/results/dagger_route_shape_s<SEED>/dagger.json), then score it on short/test.
# Usage: bash scripts/experiments/ppo_init.sh RUNS_DIR SEED   (about 45 min on 2 cores)
# The run is RUNS_DIR/dagger_route_shape_s<SEED>; each step resumes.
set -euo pipefail
R=${1:-runs}
SEED=${2:-0}
HERE=$(cd "$(dirname "$0")" && pwd)
RECORD="$HERE/../../docs/results/dagger_route_shape_s$SEED/dagger.json"
STEPS=$(python -c "import json, sys; print(','.join(str(s['train']['steps']) for s in json.load(open(sys.argv[1]))['stages']))" "$RECORD")
NAME=dagger_route_shape_s$SEED
mkdir -p "$R"
plantrl collect --split train --out "$R/data_train"
plantrl dagger --data "$R/data_train" --out "$R/$NAME" --preset cpu --seed "$SEED" --path-base route_shape \
  --stage-steps "$STEPS"
plantrl evaluate --driver "bc:$R/$NAME" --split test --out "$R/eval/$NAME"
