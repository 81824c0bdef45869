#!/usr/bin/env bash
# Set up, then run the main job: the end-to-end pipeline on its small default ("quick"):
# expert data on 220 short/train routes -> PlanT behaviour cloning (4 min budget) ->
# closed-loop evaluation of the expert, the lane follower and the BC model on 110
# short/test routes. Results: out/pipeline/report.md and out/pipeline/eval/*/summary.json.
# About 6 minutes on 2 cores after setup; rerunning resumes where it stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
plantrl pipeline --preset quick --out out/pipeline
