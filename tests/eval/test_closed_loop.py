"""The benchmark runner: results files, resume after a torn write, paired comparison."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantrl.eval.closed_loop import compare, evaluate


def test_evaluate_writes_results_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "lf"
    s = evaluate("lane-follower", "short", "val", out, workers=2, limit=4)
    assert s["routes"] == 4
    for key in ("ds", "rc", "is", "nds", "success_rate", "collisions_per_km", "post_crash_m", "per_family"):
        assert key in s
    assert json.loads((out / "summary.json").read_text())["ds"] == s["ds"]
    assert "| **all** | 4 |" in (out / "results.md").read_text()
    lines = (out / "routes.jsonl").read_text().splitlines()
    assert len(lines) == 4
    # a kill mid-write leaves a torn last line: it is dropped and that route runs again
    (out / "routes.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])
    again = evaluate("lane-follower", "short", "val", out, workers=1, limit=4)
    assert again["ds"] == pytest.approx(s["ds"])
    assert len((out / "routes.jsonl").read_text().splitlines()) == 4


def test_compare_and_bad_input(tmp_path: Path) -> None:
    expert = evaluate("expert", "short", "val", tmp_path / "e", workers=1, limit=3)
    # the expert keeps to its lane's centre between its swings past the obstacles
    assert expert["line_offset_m"] is not None and abs(expert["line_offset_m"]) < 0.3
    evaluate("lane-follower", "short", "val", tmp_path / "l", workers=1, limit=3)
    r = compare(tmp_path / "e", tmp_path / "l")
    assert r["pairs"] == 3 and r["ci_low"] <= r["mean_diff"] <= r["ci_high"]
    with pytest.raises(FileNotFoundError, match="no results there"):
        compare(tmp_path / "e", tmp_path / "missing")
    with pytest.raises(ValueError, match="unknown driver"):
        evaluate("teleport", "short", "val", tmp_path / "x", limit=1)
