"""Suites as data, and the difficulty of the construction site."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from plantrl.cli import main
from plantrl.envs.difficulty import construction_needs_wait
from plantrl.envs.scenario import SCENARIO_DIR, build, load
from plantrl.envs.suites import SPLITS, SuiteError, get_suite, load_suite, packaged_suites, scenario_suite

SHORT = (  # the short suite as it was defined in code before it became a file
    "construction_obstacle",
    "accident",
    "parked_obstacle",
    "parking_cut_in",
    "pedestrian_crossing",
    "signalized_junction",
    "stop_sign",
    "emergency_vehicle_behind",
    "opposite_vehicle_taking_priority",
    "invading_turn",
    "dense_traffic",
)
BASE = {"train": 100_000, "val": 200_000, "test": 300_000, "probe": 400_000}


def test_the_packaged_suite_files_give_the_same_pairs_as_before() -> None:
    counts = {
        "short": (SHORT, {"train": 60, "val": 6, "test": 19, "probe": 5}),
        "long": (("long_route",), {"train": 20, "val": 3, "test": 10, "probe": 3}),
    }
    for name, (scenarios, per_split) in counts.items():
        suite = get_suite(name)
        for split, n in per_split.items():
            expected = [(sc, BASE[split] + i) for i in range(n) for sc in scenarios]
            assert suite.pairs(split) == expected, (name, split)


def test_splits_are_disjoint_and_short_has_every_family_and_200_test_pairs() -> None:
    for suite in packaged_suites().values():
        seen: dict[tuple[str, int], str] = {}
        for split in SPLITS:
            for pair in suite.pairs(split):
                assert pair not in seen, f"{pair} in both {seen.get(pair)} and {split}"
                seen[pair] = split
    test = get_suite("short").pairs("test")
    assert len(test) >= 200
    assert len({name for name, _ in test}) == 11
    with pytest.raises(ValueError, match="unknown split"):
        get_suite("short").pairs("holdout")
    with pytest.raises(ValueError, match="unknown suite"):
        get_suite("medium")


def test_wide_has_the_short_families_and_each_draws_the_limit_and_the_start_pose() -> None:
    wide = get_suite("wide")
    by_name = {name: load(name) for name in wide.scenarios}
    specs = list(by_name.values())
    assert {spec.family for spec in specs} == {load(name).family for name in SHORT}
    limits = set()
    for spec in specs:
        assert spec.speed_limit_kmh.kind != "const", spec.source
        for key in ("lateral", "yaw_deg"):
            assert spec.ego[key].kind != "const", (spec.source, key)
        for seed in range(12):
            lanes = build(spec, np.random.default_rng(seed)).lanes
            limits.add(round(float(lanes.speed_limit[0]) * 3.6))
    assert limits == {50, 80, 100, 120}
    for split in SPLITS:  # every pair builds: no overlapping spawns in any drawn layout
        for scenario, seed in wide.pairs(split):
            build(by_name[scenario], np.random.default_rng(seed))


def test_construction_site_needs_waiting_for_a_gap_in_at_least_30_percent_of_test_seeds() -> None:
    seeds = [seed for name, seed in get_suite("short").pairs("test") if name == "construction_obstacle"]
    share = sum(construction_needs_wait(seed) for seed in seeds) / len(seeds)
    assert share >= 0.30


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_a_suite_file_of_ones_own_reads_scenario_files_beside_it(tmp_path: Path) -> None:
    shutil.copy(SCENARIO_DIR / "stop_sign.yaml", tmp_path / "my_stop.yaml")
    suite = load_suite(
        _write(
            tmp_path / "mine.yaml", "scenarios: [my_stop.yaml, accident]\nseeds: {val: 2}\nbase: {val: 7}\n"
        )
    )
    assert suite.name == "mine" and not suite.packaged
    assert suite.pairs("val") == [
        (str(tmp_path / "my_stop.yaml"), 7),
        ("accident", 7),
        (str(tmp_path / "my_stop.yaml"), 8),
        ("accident", 8),
    ]
    with pytest.raises(ValueError, match="no test seeds"):
        suite.pairs("test")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("scenarios: [accident]\nseeds: {test: 2}\nsplits: 3\n", r"bad.yaml: splits: unknown key"),
        ("scenarios: []\nseeds: {test: 2}\n", r"bad.yaml: scenarios: expected a non-empty list"),
        ("scenarios: [accident]\nseeds: {test: -1}\n", r"bad.yaml: seeds.test: expected an integer >= 0"),
        ("scenarios: [accident]\nseeds: {holdout: 2}\n", r"bad.yaml: seeds.holdout: unknown split"),
        ("scenarios: [no_such_family]\nseeds: {test: 2}\n", r"bad.yaml: scenarios\[0\]: .*cannot read"),
        ("scenarios: [accident\n", r"bad.yaml: \(file\): not valid YAML"),
    ],
)
def test_a_malformed_suite_file_is_one_clear_error(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(SuiteError, match=message):
        get_suite(str(_write(tmp_path / "bad.yaml", text)))


def test_evaluate_scores_scenario_files_outside_the_package(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "scenes"
    folder.mkdir()
    shutil.copy(SCENARIO_DIR / "stop_sign.yaml", folder / "a.yaml")
    suite = scenario_suite([str(folder)], seeds=2)
    assert suite.pairs("test") == [(str(folder / "a.yaml"), 900_000), (str(folder / "a.yaml"), 900_001)]
    out = tmp_path / "eval"
    args = [
        "evaluate",
        "--driver",
        "expert",
        "--scenarios",
        str(folder / "a.yaml"),
        "--seeds",
        "1",
        "--out",
        str(out),
    ]
    assert main([*args, "--workers", "1"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["routes"] == 1 and summary["scenarios"] == [str(folder / "a.yaml")]
    assert set(summary["per_family"]) == {"StopSign"}
    assert summary["per_family"]["StopSign"]["routes"] == 1
    assert main(["evaluate", "--scenarios", str(tmp_path / "missing.yaml"), "--out", str(out)]) == 2
    assert "no such scenario file or folder" in capsys.readouterr().err


def test_a_scene_that_fails_to_build_in_a_worker_stops_the_evaluation(tmp_path: Path) -> None:
    """A ScenarioError raised in a worker process reaches the parent as one clear error; an
    exception the pool cannot unpickle would leave the parent waiting forever."""
    scene = yaml.safe_load((SCENARIO_DIR / "parked_obstacle.yaml").read_text())
    scene["actors"].append({"kind": "parked_car", "s": "site + 1", "lateral": -0.9, "tag": "twin"})
    bad = _write(tmp_path / "twin.yaml", yaml.safe_dump(scene, sort_keys=False))
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "plantrl.cli",
            "evaluate",
            "--driver",
            "expert",
            "--scenarios",
            str(bad),
            "--seeds",
            "2",
            "--workers",
            "2",
            "--out",
            str(tmp_path / "eval"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode != 0
    assert "overlapping spawn: 'parked_obstacle' (parked_car) and 'twin' (parked_car)" in done.stderr
