#!/usr/bin/env bash
# Create .venv (if missing) and install plantrl with its dev tools into it (or the extras
# named in PLANTRL_EXTRAS, e.g. PLANTRL_EXTRAS=dev,ray; PLANTRL_EXTRAS= for none).
# torch is installed first and pinned: 2.13.0 is a CPU build that pip takes from this
# machine's disk; a bare "torch" requirement would pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-$(command -v python3.11 || command -v python3)}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
. .venv/bin/activate
python -m pip install --quiet --upgrade pip
python -m pip install --quiet "torch==2.13.0"
EXTRAS="${PLANTRL_EXTRAS-dev}"
python -m pip install --quiet -e ".${EXTRAS:+[$EXTRAS]}" --config-settings editable_mode=strict
