"""The pipeline end to end on its smoke preset, and its resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantrl.pipeline import run_pipeline

pytestmark = pytest.mark.slow  # trains every stage


def test_smoke_pipeline_runs_end_to_end_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "p"
    result = run_pipeline("smoke", out)
    bc_model = json.loads((out / "bc" / "round_1" / "config.json").read_text())["model"]
    assert bc_model["path_base"] == "route_shape"  # the preset's override reached BC
    for driver in ("expert", "lane-follower", "bc", "ppo", "ppo-nomap"):
        summary = json.loads((out / "eval" / driver / "summary.json").read_text())
        assert summary["routes"] == 11 and 0.0 <= summary["ds"] <= 100.0
    assert result["eval"]["expert"]["ds"] > result["eval"]["lane-follower"]["ds"]
    report = (out / "report.md").read_text()
    assert "| bc |" in report and "| ppo |" in report and "| ppo-nomap |" in report
    assert "With its crash map at identity" in report  # the verdicts read the nomap driver
    assert report.count("**Verdict.**") == 8  # every probe ran and was judged
    assert (out / "probes" / "post_crash" / "plot.png").exists()
    again = run_pipeline("smoke", out)  # every stage is complete: nothing is redone
    assert again["eval"] == result["eval"]
