#!/usr/bin/env bash
# Set up (with the Ray extra), then run the checks: ruff (lint and format), mypy, and the
# test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
PLANTRL_EXTRAS=dev,ray bash scripts/setup.sh  # the Ray backend's tests run too
. .venv/bin/activate
ruff check .
ruff format --check .
mypy -p plantrl
python -m pytest
