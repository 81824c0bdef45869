#!/usr/bin/env bash
# docs/ppo.md: the sampler comparison and the forgetting curve, at one budget for all runs.
# Usage: bash scripts/experiments/ppo_ablations.sh BC_RUN OUT_DIR   (about 15 minutes on 2 cores)
set -euo pipefail
BC=$1
OUT=${2:-runs/ablations}
N=4096  # decisions per run: 8 iterations
COMMON=(--decisions "$N" --seeds 0 --set eval_every=2 --set eval_routes=22)  # one run each, as measured
plantrl finetune --init "$BC" --out "$OUT/speed_lateral" "${COMMON[@]}"
plantrl finetune --init "$BC" --out "$OUT/plan" "${COMMON[@]}" --set sampler=plan
plantrl finetune --init "$BC" --out "$OUT/no_warmup_no_reg" "${COMMON[@]}" --set critic_warmup_iters=0 --set bc_coef=0
python scripts/experiments/plot_ppo.py "$OUT" docs/img/ppo_forgetting.png
