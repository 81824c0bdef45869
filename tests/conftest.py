"""Shared fixtures: small hand-built worlds."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")
