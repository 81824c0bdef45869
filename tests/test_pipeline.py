"""The pipeline end to end on its smoke preset, and its resume; its stage clock."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantrl import pipeline
from plantrl.pipeline import StageClock, run_pipeline


def test_stage_clock_sums_over_resumes_and_names_a_killed_stage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ticks = iter(range(0, 1000, 2))  # every reading of the clock is 2 s after the last
    monkeypatch.setattr(pipeline.time, "perf_counter", lambda: float(next(ticks)))
    clock = StageClock(tmp_path)
    with clock.stage("collect"):
        pass
    with pytest.raises(KeyboardInterrupt), clock.stage("dagger"):
        raise KeyboardInterrupt  # the process dies here; the file still names the stage
    assert json.loads((tmp_path / "timings.json").read_text())["running"] == "dagger"
    resumed = StageClock(tmp_path)
    with resumed.stage("dagger"):
        pass
    with resumed.stage("collect"):  # a resumed stage adds to what it spent before
        pass
    record = json.loads((tmp_path / "timings.json").read_text())
    assert record["runs"] == 2 and record["interrupted"] == ["dagger"] and "running" not in record
    # the killed attempt's seconds are lost: dagger counts its resumed attempt only
    assert record["seconds"] == {"collect": 4.0, "dagger": 2.0} and record["total_s"] == 6.0


def test_stage_clock_refuses_a_foreign_timings_file(tmp_path: Path) -> None:
    (tmp_path / "timings.json").write_text('{"seconds": {}}')
    with pytest.raises(ValueError, match="timings.json: not a pipeline timings file"):
        StageClock(tmp_path)
    (tmp_path / "timings.json").write_text("{")
    with pytest.raises(ValueError, match="timings.json: not JSON"):
        StageClock(tmp_path)


@pytest.mark.slow  # trains every stage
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
    stages = {"collect", "dagger", "finetune", "probes", "report"}
    assert stages | {f"evaluate {d}" for d in ("expert", "bc", "ppo")} <= set(result["seconds"])
    assert result["total_s"] > 0 and result["interrupted"] == []
    again = run_pipeline("smoke", out)  # every stage is complete: nothing is redone
    assert again["eval"] == result["eval"]
    assert json.loads((out / "timings.json").read_text())["runs"] == 2
