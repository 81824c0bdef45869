"""The probes on one probe seed: outputs, the expert as a sanity reference, the report's
verdicts from headline numbers."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from plantrl.envs.geometry import box_gap
from plantrl.eval import probes
from plantrl.eval.probes import PROBES, path_y_at, run_probe
from plantrl.eval.report import probe_overview, probes_section, verdict


def test_geometry_helpers() -> None:
    a = (np.array([0.0, 0.0]), 0.0, 4.0, 2.0)
    b = (np.array([5.0, 0.0]), 0.0, 2.0, 2.0)
    assert box_gap(a, b) == pytest.approx(2.0, abs=1e-6)  # 2 .. 4 along x
    rotated = (np.array([0.0, 3.0]), np.pi / 2, 2.0, 2.0)
    assert box_gap(a, rotated) == pytest.approx(1.0, abs=1e-6)
    path = np.c_[np.arange(20.0), np.linspace(0, 3.8, 20)]
    assert path_y_at(path, 10.0) == pytest.approx(2.0)
    assert path_y_at(path, 50.0) == pytest.approx(3.8)  # beyond its end: the last point


@pytest.mark.parametrize("name", ["obstacle_position", "post_crash"])
def test_a_probe_writes_its_outputs_and_the_expert_behaves(
    name: str, tiny_plant_run: Path, tmp_path: Path
) -> None:
    result = run_probe(name, ["expert", f"bc:{tiny_plant_run}"], tmp_path, seeds=1)
    folder = tmp_path / name
    rows = list(csv.DictReader((folder / "rows.csv").open()))
    assert {r["driver"] for r in rows} == {"expert", f"bc:{tiny_plant_run}"}
    assert (folder / "plot.png").stat().st_size > 1000
    assert json.loads((folder / "probe.json").read_text())["headline"] == result["headline"]
    expert = [r for r in rows if r["driver"] == "expert"]
    if name == "obstacle_position":
        by_variant = {r["variant"]: float(r["offset_m"]) for r in expert}
        assert by_variant["as built"] > 2.0  # it bypasses the works...
        assert abs(by_variant["moved to the verge"]) < 0.3  # ...and not where they are not
        assert abs(result["headline"]["expert"]) < 0.3
        frames = list((folder / "frames").glob("bc_*.png"))
        assert frames, "PlanT frames shaded by attention"
    else:
        (row,) = [r for r in expert if r["variant"] == "crash at speed"]
        (control,) = [r for r in expert if r["variant"] == "no crash"]
        assert row["crashed"] == "1", "the injected car cannot be avoided"
        assert float(control["min_speed_m_s"]) < 1.0, "without the crash it waits for the pedestrian"
        assert float(row["distance_after_crash_m"]) >= 0.0  # measured, whether it stopped or not


def test_the_clearance_headline_is_the_tightest_pass_and_a_hit_reads_zero() -> None:
    """Two grazes and three wide passes average to about the expert's margin (1.2 m); the
    headline reads the graze. Episodes that neither pass nor hit the works do not count."""
    probe = PROBES["clearance"]

    def row(gap: float, passed: int, hits: int) -> dict[str, float | int]:
        return {"min_clearance_m": gap, "passed": passed, "static_collisions": hits}

    mixed = [row(0.05, 1, 2), row(0.1, 0, 1), row(2.0, 1, 0), row(2.0, 1, 0), row(2.0, 1, 0)]
    assert probe.summarise(mixed) == 0.0
    assert probe.details(mixed)["mean_clearance_m"] == pytest.approx(1.2)
    careful = [row(1.4, 1, 0), row(1.6, 1, 0), row(0.3, 0, 0)]  # the last stops short of the works
    assert probe.summarise(careful) == pytest.approx(1.4)
    assert probe.summarise([row(0.3, 0, 0), row(0.5, 0, 0)]) == pytest.approx(0.3)  # none gets there


def test_verdicts_follow_the_readings() -> None:
    details = {"crashed_share": 1.0, "speed_3s_after": 5.0, "min_speed_without_crash": 0.0}
    probe = {
        "probe": "post_crash",
        "unit": "m",
        "headline": {"expert": 0.4, "bc:run": 30.0, "ppo:run2": 1.0},
        "details": {k: details for k in ("expert", "bc:run", "ppo:run2")},
    }
    text = verdict(probe)
    assert "Reproduces" in text and "Fine-tuning removed it" in text
    probe["headline"]["bc:run"] = 1.0
    assert "Does not reproduce" in verdict(probe)
    # an IL policy that slows for nothing, crash or not, is not judged on the crash
    probe["details"]["bc:run"] = {**details, "min_speed_without_crash": 9.0}
    probe["headline"]["bc:run"] = 30.0
    text = verdict(probe)
    assert "Inconclusive for the IL policy" in text and "The RL policy does not show it" in text
    assert set(PROBES) == {
        "obstacle_position",
        "obstacle_distance",
        "clearance",
        "ego_rotation",
        "cut_in_distance",
        "speed_limit",
        "post_crash",
        "fence",
    }
    assert sorted(p.insight for p in PROBES.values()) == [1, 2, 3, 4, 5, 6, 7, 8]


def test_a_probe_json_without_a_detail_its_rule_reads_names_the_file_and_the_fix(tmp_path: Path) -> None:
    old = {  # post_crash as written before the rule read the control episode
        "probe": "post_crash",
        "insight": 7,
        "mode": "closed-loop",
        "question": "q",
        "headline_definition": "h",
        "unit": "m",
        "headline": {"expert": 0.4, "bc:run": 30.0},
        "details": {"expert": {}, "bc:run": {}},
    }
    (tmp_path / "post_crash").mkdir()
    (tmp_path / "post_crash" / "probe.json").write_text(json.dumps(old))
    with pytest.raises(
        ValueError, match=r"probe.json: no detail 'min_speed_without_crash'.*rerun `plantrl probe post_crash`"
    ):
        probes_section(tmp_path, tmp_path)


def test_closed_loop_probes_picture_a_decision_of_the_first_seed(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    run_probe("fence", [f"bc:{tiny_plant_run}"], tmp_path, seeds=1)
    frames = list((tmp_path / "fence" / "frames").glob("*.png"))
    assert len(frames) == 1 and frames[0].stat().st_size > 5000


def test_the_overview_marks_open_probes_and_rl_closer_to_the_reference() -> None:
    rotation = {
        "probe": "ego_rotation",
        "insight": 4,
        "headline": {"expert": 0.0, "bc:a": 4.0, "bc:b": 3.0, "ppo:a": 1.0, "ppo-nomap:a": 3.5},
    }
    crash = {"probe": "post_crash", "insight": 7, "headline": {"expert": 120.0, "bc:a": 90.0, "ppo:a": 100.0}}
    rows = probe_overview({"ego_rotation": rotation, "post_crash": crash})
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]
    # IL mean 3.5, range 1.0: open (|3.5 - 0| > 1); RL |1 - 0| < 3.5 - 1: closer; the
    # identity map's 3.5 is not
    assert cells[0][2] == "0.00 (expert)" and cells[0][3] == "3.50 (1.00)"
    assert cells[0][-3:] == ["yes", "yes", "no"]
    # the expert drives on after a crash: the reference is the rule's target, 0 m, and RL's
    # 100 m is farther from it than IL's 90 m
    assert cells[1][2] == "0.00 (target)" and cells[1][-3:] == ["yes", "no", "-"]


def test_run_probes_keeps_a_finished_probe_of_the_same_drivers_and_seeds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    ran: list[tuple[str, list[str]]] = []

    def fake_run_probe(name: str, specs: list[str], out: Path, seeds: int | None, **kw: object) -> dict:
        ran.append((name, specs))
        return {"headline": dict.fromkeys(specs, 1.0)}

    monkeypatch.setattr(probes, "run_probe", fake_run_probe)
    folder = tmp_path / "fence"
    folder.mkdir()
    written = {"probe": "fence", "seeds": probes.probe_seeds(1), "headline": {"expert": 0.0}}
    (folder / "probe.json").write_text(json.dumps(written))

    results = probes.run_probes(["fence", "clearance"], ["expert"], tmp_path, seeds=1)
    assert results["fence"] == written, "the finished probe is read back, not run"
    assert ran == [("clearance", ["expert"])]

    probes.run_probes(["fence"], ["expert"], tmp_path, seeds=2)  # other seeds
    probes.run_probes(["fence"], ["expert", "lane-follower"], tmp_path, seeds=1)  # other drivers
    probes.run_probes(["fence"], ["expert"], tmp_path, seeds=1, rerun=True)
    assert [name for name, _ in ran] == ["clearance", "fence", "fence", "fence"]

    (folder / "probe.json").write_text("{not json")
    with pytest.raises(ValueError, match="fence/probe.json"):
        probes.run_probes(["fence"], ["expert"], tmp_path, seeds=1)


def test_with_several_il_seeds_each_is_judged_beside_its_own_rl_model() -> None:
    details = {"crashed_share": 1.0, "speed_3s_after": 5.0, "min_speed_without_crash": 0.0}
    headline = {
        "expert": 0.4,
        "bc:runs/il-s0": 30.0,
        "ppo:runs/rl-s0": 1.0,
        "ppo-nomap:runs/rl-s0": 30.0,
        "bc:runs/il-s1": 1.0,
        "ppo:runs/rl-s1": 1.0,
        "ppo-nomap:runs/rl-s1": 1.0,
    }
    probe = {
        "probe": "post_crash",
        "unit": "m",
        "headline": headline,
        "details": dict.fromkeys(headline, details),
    }
    text = verdict(probe)
    first, second = text.split("\n- *bc:il-s1*: ")
    assert first.startswith("\n\n- *bc:il-s0*: IL: 30.00")
    assert "Reproduces" in first and "Fine-tuning removed it" in first and "at identity (30.00)" in first
    assert "Does not reproduce" in second and "Fine-tuning kept it absent" in second
