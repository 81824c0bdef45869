"""Expert data collection: labels, filtering, atomic shards, resume after a real kill."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from plantrl.envs import scoring
from plantrl.il_pretrain.collect import collect, collect_route, dataset_info, load_shards


def test_labels_are_consistent_with_the_driven_trajectory() -> None:
    out = collect_route("pedestrian_crossing", 100000)
    a, s = out["arrays"], out["summary"]
    assert s["success"] and s["samples"] == len(a["step"])
    # the launch from rest is dropped: samples start once the ego is near its target speed,
    # and every later decision but the last 8 (no full future) is kept
    first = int(a["step"][0])
    assert first > 0 and np.array_equal(a["step"], np.arange(first, s["decisions"] - 8))
    first_speed = np.linalg.norm(a["waypoints"][0, 0]) / 0.25
    assert first_speed > 0.8 * a["target_speed"][0] > 0
    assert (
        a["objects"].shape[1:] == (40, 6)
        and a["waypoints"].shape[1:] == (8, 2)
        and a["path"].shape[1:] == (20, 2)
    )
    # waypoints are the ego's future positions: 0.25 s apart, so consecutive distances ~ speed / 4
    step = np.linalg.norm(np.diff(a["waypoints"], axis=1), axis=2)
    assert np.all(step < 20.0 * 0.25 + 0.2)
    # a moving sample's first waypoint lies ahead of the ego
    moving = a["target_speed"] > 2.0
    assert np.all(a["waypoints"][moving, 0, 0] > 0)
    # forecasts are masked where present, and near the current token (0.25 s of motion)
    present = a["forecast_mask"] > 0
    assert present.any()
    jump = np.linalg.norm(a["forecast"][..., :2] - a["objects"][..., :2], axis=-1)[present]
    assert np.percentile(jump, 95) < 6.0


def test_unsolved_routes_keep_no_samples(monkeypatch: pytest.MonkeyPatch) -> None:
    import plantrl.il_pretrain.collect as c

    real = scoring.route_result

    def failing(*args, **kwargs):
        r = real(*args, **kwargs)
        r.success = False
        return r

    monkeypatch.setattr(c, "route_result", failing)
    out = c.collect_route("construction_obstacle", 100000)
    assert out["arrays"] == {} and out["summary"]["samples"] == 0


def _index_routes(d: Path) -> int:
    p = d / "index.json"
    return len(json.loads(p.read_text())["routes"]) if p.exists() else 0


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["local", "ray"])
def test_a_killed_collection_resumes_without_loss_or_duplicates(
    tmp_path: Path, backend: str, request: pytest.FixtureRequest, wait_for: Callable[..., bool]
) -> None:
    fresh = collect("short", "train", tmp_path / "fresh", workers=1, limit=6)
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "plantrl.cli", "collect", "--split", "train", "--out", str(killed)]
    cmd += ["--limit", "6", "--backend", backend]
    env = dict(os.environ)
    if backend == "ray":  # join the session's Ray instance; 6 "workers" make one-route tasks
        env["RAY_ADDRESS"] = request.getfixturevalue("ray_address")
        cmd += ["--workers", "6"]
    else:
        cmd += ["--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    wait_for(lambda: _index_routes(killed) >= 2, proc)
    proc.kill()  # SIGKILL; nothing if it already ended
    proc.wait()
    done_before = _index_routes(killed)
    assert 2 <= done_before < 6, "the kill must land mid-collection"
    resumed = collect("short", "train", killed, workers=1, limit=6)
    assert resumed["routes"] == 6 and resumed["samples"] == fresh["samples"]
    a, b = load_shards(tmp_path / "fresh"), load_shards(killed)
    assert a["objects"].shape == b["objects"].shape
    assert np.array_equal(np.sort(a["seed"]), np.sort(b["seed"]))
    assert not list((killed / "shards").glob(".*.tmp"))
    assert f"{fresh['samples']} samples from {fresh['kept_routes']} of 6 routes" in dataset_info(killed)


def test_probe_seeds_and_missing_datasets_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="probe seeds"):
        collect("short", "probe", tmp_path / "p")
    with pytest.raises(FileNotFoundError, match="not a plantrl dataset"):
        load_shards(tmp_path / "nothing")


def test_dagger_round_labels_the_learners_states_with_the_expert(
    tiny_plant_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from plantrl.envs.env import PlanTDrivingEnv
    from plantrl.policies.drivers import PlanTDriver
    from plantrl.policies.expert import LANE_FOLLOWER, Expert, ExpertConfig

    # An untrained PlanT never launches (so every frame is dropped as launch); the lane
    # follower stands in as a learner that drives, but not like the expert.
    def lane_follower_act(self: PlanTDriver, env: PlanTDrivingEnv, obs: dict) -> np.ndarray:
        if not hasattr(self, "stand_in"):
            self.stand_in = Expert(LANE_FOLLOWER)
        return self.stand_in.plan(env.world).to_action()

    monkeypatch.setattr(PlanTDriver, "act", lane_follower_act)
    learner = tiny_plant_run / "model.pt"
    out = collect_route("parked_obstacle", 100000, learner=str(learner))
    a, s = out["arrays"], out["summary"]
    assert s["learner"] == str(learner) and s["samples"] == len(a["step"]) > 0
    # the learner's failed route is kept (it never bypasses the parked car)
    expert_run = collect_route("parked_obstacle", 100000)["summary"]
    assert expert_run["success"] and not s["success"]
    assert int(a["step"][-1]) == s["decisions"] - 2  # no future needed: the end is kept
    # replay: the learner drives, a rechecking expert labels every state it reaches
    env = PlanTDrivingEnv({"scenario": "parked_obstacle"})
    obs, _ = env.reset(seed=100000)
    driver, expert = PlanTDriver("stand-in", learner), Expert(ExpertConfig(recheck_bypass=True))
    labels = []
    for _ in range(int(a["step"][-1]) + 1):
        assert env.world is not None
        plan = expert.plan(env.world)
        labels.append((obs["objects"], plan.path, plan.waypoints))
        obs, *_ = env.step(driver.act(env, obs))
    for k in range(0, len(a["step"]), max(1, len(a["step"]) // 10)):
        objects, path, waypoints = labels[int(a["step"][k])]
        np.testing.assert_allclose(a["objects"][k], objects, atol=1e-5)
        np.testing.assert_allclose(a["path"][k], path, atol=1e-4)
        np.testing.assert_allclose(a["waypoints"][k], waypoints, atol=1e-4)
    # stuck behind the parked car, the learner is told to go round it: the label leaves the lane
    assert np.abs(a["path"][-20:, 10, 1]).max() > 2.0
    # one learner per dataset folder
    collect("short", "train", tmp_path / "d", workers=1, limit=1, learner=learner)
    with pytest.raises(ValueError, match="driven by"):
        collect("short", "train", tmp_path / "d", workers=1, limit=2)
    # several datasets load as one, scenario ids numbered over all of them
    one, two = load_shards(tmp_path / "d"), load_shards([tmp_path / "d", tmp_path / "d"])
    assert two["step"].size == 2 * one["step"].size and set(two["scenario_id"]) == set(one["scenario_id"])
