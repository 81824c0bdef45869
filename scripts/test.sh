#!/usr/bin/env bash
# Set up, then run the checks: ruff (lint and format), mypy, and the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
ruff check .
ruff format --check .
mypy -p plantrl
python -m pytest
