#!/usr/bin/env bash
# Set up, then run the main job: the end-to-end pipeline on its small default ("quick"):
# expert data on 220 short/train routes -> PlanT BC and one DAgger round on 66 routes
# (444 + 560 steps) -> PPO (6144 decisions: PlanT, the crash map and the critic) -> closed-loop
# evaluation of the expert, the lane follower, BC, PPO and PPO with its crash map at identity on
# 66 short/test routes -> the eight probes (2 seeds) -> the report.
# Results: out/pipeline/report.md and out/pipeline/eval/*/summary.json. Rerunning resumes
# stage by stage. Time on 2 cores: see the README.
set -euo pipefail
cd "$(dirname "$0")/.."
PLANTRL_EXTRAS="${PLANTRL_EXTRAS-}" bash scripts/setup.sh  # the main job needs no dev tools
. .venv/bin/activate
plantrl pipeline --preset quick --out out/pipeline
