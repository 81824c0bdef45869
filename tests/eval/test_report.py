"""``plantrl report`` writes one closed-loop section per suite and split, each paired
against its own baseline."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantrl.eval.report import write_report


def _summary(ds: float, suite: str, routes: int, standing: int | None) -> dict:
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
    return {**block, "suite": suite, "split": "test", "per_family": {"Accident": block}}


def _eval_dir(root: Path, name: str, suite: str, ds: list[float], standing: int | None = None) -> Path:
    d = root / suite / name
    d.mkdir(parents=True)
    (d / "summary.json").write_text(json.dumps(_summary(sum(ds) / len(ds), suite, len(ds), standing)))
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


def test_two_folders_of_one_name_and_suite_are_refused(tmp_path: Path) -> None:
    a = _eval_dir(tmp_path / "a", "bc", "short", [50.0, 60.0])
    b = _eval_dir(tmp_path / "b", "bc", "short", [50.0, 60.0])
    with pytest.raises(ValueError, match=r"two short/test evaluation folders are named 'bc'"):
        write_report([a, b], None, tmp_path / "report.md")
    assert not (tmp_path / "report.md").exists()
