"""``plantrl report`` writes one closed-loop section per suite and split, each paired
against its own baseline."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantrl.eval.report import write_report


def _summary(ds: float, suite: str, routes: int, standing: int | None, line: float | None = None) -> dict:
    block: dict = {
        "routes": routes,
        "ds": ds,
        "rc": 100.0,
        "is": ds / 100,
        "nds": ds,
        "success_rate": 50.0,
        "collisions_per_km": {"vehicle": 0.0, "pedestrian": 0.0, "static": 0.0},
        "post_crash_m": 0.0,
    }
    if standing is not None:  # older evaluations have no such key
        block["into_standing_vehicles"] = standing
    if line is not None:
        block["line_offset_m"] = line
    return {**block, "suite": suite, "split": "test", "per_family": {"Accident": block}}


def _eval_dir(
    root: Path, name: str, suite: str, ds: list[float], standing: int | None = None, line: float | None = None
) -> Path:
    d = root / suite / name
    d.mkdir(parents=True)
    summary = _summary(sum(ds) / len(ds), suite, len(ds), standing, line)
    (d / "summary.json").write_text(json.dumps(summary))
    rows = [
        {"scenario": f"{suite}_accident", "seed": i, "family": "Accident", "ds": v} for i, v in enumerate(ds)
    ]
    (d / "routes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    return d


def test_folders_of_two_suites_give_two_sections_each_paired_within_its_suite(tmp_path: Path) -> None:
    dirs = [
        _eval_dir(tmp_path, "bc", "short", [50.0, 60.0, 70.0]),
        _eval_dir(tmp_path, "ppo", "short", [52.0, 62.0, 72.0]),
        _eval_dir(tmp_path, "bc", "wide", [40.0, 40.0, 40.0]),
        _eval_dir(tmp_path, "ppo", "wide", [30.0, 30.0, 30.0]),
    ]
    text = write_report(dirs, None, tmp_path / "report.md").read_text()
    short, wide = text.split("## Closed loop: short/test")[1].split("## Closed loop: wide/test")
    assert "+2.0 [+2.0, +2.0] (3 routes)" in short.split("### Per family")[0]
    assert "-10.0 [-10.0, -10.0] (3 routes)" in wide.split("### Per family")[0]


def test_the_table_counts_collisions_into_standing_vehicles_where_recorded(tmp_path: Path) -> None:
    dirs = [
        _eval_dir(tmp_path, "bc", "short", [50.0, 60.0]),  # written before the count existed
        _eval_dir(tmp_path, "ppo", "short", [52.0, 62.0], standing=7),
    ]
    table = write_report(dirs, None, tmp_path / "report.md").read_text().split("DS per family")[0]
    head = next(line for line in table.splitlines() if line.startswith("| driver"))
    column = [c.strip() for c in head.split("|")].index("into standing vehicles")
    rows = {
        r.split("|")[1].strip(): r.split("|")[column].strip()
        for r in table.splitlines()
        if r.startswith("| bc") or r.startswith("| ppo")
    }
    assert rows == {"bc": "-", "ppo": "7"}


def test_the_line_table_shows_each_drivers_line_where_recorded(tmp_path: Path) -> None:
    old = [_eval_dir(tmp_path / "old", name, "short", [50.0, 60.0]) for name in ("bc", "ppo")]
    assert "Line kept per family" not in write_report(old, None, tmp_path / "old.md").read_text()
    dirs = [
        _eval_dir(tmp_path, "bc", "short", [50.0, 60.0], line=0.05),
        _eval_dir(tmp_path, "ppo", "short", [52.0, 62.0], line=-0.12),
        _eval_dir(tmp_path, "lane-follower", "short", [40.0, 40.0]),  # written before the line existed
    ]
    text = write_report(dirs, None, tmp_path / "report.md").read_text()
    table = text.split("Line kept per family")[1].split("### Per family")[0]
    assert "| all routes | +0.05 | -0.12 | - |" in table
    assert "| Accident | +0.05 | -0.12 | - |" in table


def test_two_folders_of_one_name_and_suite_are_refused(tmp_path: Path) -> None:
    a = _eval_dir(tmp_path / "a", "bc", "short", [50.0, 60.0])
    b = _eval_dir(tmp_path / "b", "bc", "short", [50.0, 60.0])
    with pytest.raises(ValueError, match=r"two short/test evaluation folders are named 'bc'"):
        write_report([a, b], None, tmp_path / "report.md")
    assert not (tmp_path / "report.md").exists()


def _with_crashes(d: Path, per_km: float, post_crash_m: float) -> Path:
    summary = json.loads((d / "summary.json").read_text())
    summary["collisions_per_km"] = {"vehicle": per_km, "pedestrian": 0.0, "static": 0.0, "all": per_km}
    summary["post_crash_m"] = post_crash_m
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def test_models_of_several_il_seeds_are_each_paired_with_the_il_of_their_own_seed(tmp_path: Path) -> None:
    dirs = [
        _with_crashes(_eval_dir(tmp_path, "bc-s0", "short", [50.0, 60.0]), 1.0, 100.0),
        _with_crashes(_eval_dir(tmp_path, "ppo-s0", "short", [54.0, 64.0]), 0.5, 5.0),
        _with_crashes(_eval_dir(tmp_path, "ppo-nomap-s0", "short", [53.0, 63.0]), 0.5, 90.0),
        _with_crashes(_eval_dir(tmp_path, "bc-s1", "short", [80.0, 90.0]), 2.0, 40.0),
        _with_crashes(_eval_dir(tmp_path, "ppo-s1", "short", [78.0, 88.0]), 0.5, 0.0),
    ]
    text = write_report(dirs, None, tmp_path / "report.md").read_text()
    table = text.split("Each RL model against")[1].split("DS per family")[0]
    rows = {tuple(c.strip() for c in r.split("|")[1:3]): r for r in table.splitlines() if r.startswith("| ")}
    # paired with its own seed's IL, not with the suite's baseline (bc-s0)
    assert "| -2.0 [-2.0, -2.0] (2 routes) |" in rows[("1", "ppo-s1")]
    assert "| +4.0 [+4.0, +4.0] (2 routes) |" in rows[("0", "ppo-s0")]
    assert "| 50 % | 5.0 | 5 % |" in rows[("0", "ppo-s0")]
    assert "| 25 % | 0.0 | 0 % |" in rows[("1", "ppo-s1")]
    assert "| 50 % | 90.0 | 90 % |" in rows[("0", "ppo-nomap-s0")]
    # the means over seeds: (4 - 2) / 2 DS, (50 % + 25 %) / 2 collisions, (5 % + 0 %) / 2 post-crash
    assert rows[("mean of 2", "ppo")].endswith("| +1.0 | +0.0 | | 38 % | | 2 % |")
    assert rows[("mean of 1", "ppo-nomap")].endswith("| +3.0 | +0.0 | | 50 % | | 90 % |")


def test_folders_not_named_by_seed_get_no_seed_table(tmp_path: Path) -> None:
    dirs = [_eval_dir(tmp_path, name, "short", [50.0, 60.0]) for name in ("bc", "ppo", "ppo-s0")]
    assert "Each RL model against" not in write_report(dirs, None, tmp_path / "report.md").read_text()
