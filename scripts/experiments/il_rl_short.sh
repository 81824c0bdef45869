#!/usr/bin/env bash
# The IL-vs-RL study of docs/ppo.md on short/test, step by step (each step resumes).
# Usage: bash scripts/experiments/il_rl_short.sh RUNS_DIR   (about 2 hours on 2 cores)
set -euo pipefail
R=${1:-runs}
mkdir -p "$R"
plantrl collect --split train --out "$R/data_train"
plantrl train-bc --data "$R/data_train" --out "$R/bc_cpu_s0" --preset cpu --epochs 9 --seed 0
plantrl evaluate --driver "bc:$R/bc_cpu_s0" --split test --out "$R/eval/bc"
plantrl evaluate --driver expert --split test --out "$R/eval/expert"
plantrl evaluate --driver lane-follower --split test --out "$R/eval/lane-follower"
plantrl finetune --init "$R/bc_cpu_s0" --out "$R/ppo_cpu" --seeds 0  # one run, as in docs/ppo.md
plantrl evaluate --driver "ppo:$R/ppo_cpu" --split test --out "$R/eval/ppo"
plantrl probe all --driver expert --driver "bc:$R/bc_cpu_s0" --driver "ppo:$R/ppo_cpu" --out "$R/probes"
plantrl report "$R/eval/expert" "$R/eval/lane-follower" "$R/eval/bc" "$R/eval/ppo" --probes "$R/probes" --out "$R/report.md"
