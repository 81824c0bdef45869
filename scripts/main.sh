#!/usr/bin/env bash
# Set up, then run the main job: for now, drive a scene with a scripted plan and write a
# picture, an animated GIF and an events summary to out/drive/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
plantrl drive --scene two_way --seed 0 --out out/drive
