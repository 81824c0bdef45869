"""Training's pose injection: starts close before the obstacle, turned, on train seeds only."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.actors import Behaviour
from plantrl.envs.scenes import sequence_length
from plantrl.rl_finetune import suite_env
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.suite_env import (
    OBSTACLES,
    POSE_DISTANCE_M,
    POSE_YAW_DEG,
    CrashInjection,
    PoseInjection,
    SuiteEnv,
    make_env,
    near_obstacle,
)

OBSTACLE_FAMILIES = {"wide/construction_obstacle", "wide/accident", "wide/parked_obstacle"}


def _starts(probability: float, resets: int = 24) -> list[tuple[tuple[str, int], bool, float, float]]:
    """(route, injected, route length left, heading off the lane's) per reset."""
    env = PoseInjection(SuiteEnv("wide", "train", shuffle_seed=0), probability, seed=1)
    out = []
    for _ in range(resets):
        _, info = env.reset()
        driving = env.unwrapped.current
        world, scene = driving.world, driving.scene
        lane_heading = float(
            world.lanes.heading_at(
                np.array([world.lanes.position_of[scene.route_lanes[0]]]), np.array([scene.route_start_s])
            )[0]
        )
        off = np.degrees(np.angle(np.exp(1j * (world.actors.heading[world.ego] - lane_heading))))
        left = sequence_length(world.lanes, scene.route_lanes) - scene.route_start_s
        out.append((env.unwrapped.route, info["pose_injected"], left, float(off)))
    return out


def test_injected_starts_lie_before_the_obstacle_turned_within_the_range() -> None:
    plain = {route: left for route, _, left, _ in _starts(0.0)}
    injected = _starts(1.0)
    moved = [s for s in injected if s[1]]
    assert {route[0] for route, *_ in moved} == OBSTACLE_FAMILIES & {r[0] for r in plain}
    for route, was_injected, left, off in injected:
        # exactly the routes with an obstacle move, and they move forward, towards it
        assert was_injected == (route[0] in OBSTACLE_FAMILIES)
        if was_injected:
            assert left < plain[route] - 30.0
            assert POSE_YAW_DEG[0] - 1e-6 <= off <= POSE_YAW_DEG[1] + 1e-6
        else:
            assert left == pytest.approx(plain[route])
    # the turn is drawn, not fixed
    assert np.ptp([off for *_, off in moved]) > 10.0


def _first_route(env: SuiteEnv, families: set[str]) -> None:
    for _ in range(48):
        env.reset()
        if env.route[0] in families:
            return
    raise AssertionError(f"no route of {families} in 48 resets")


def test_near_obstacle_sets_the_bumper_the_distance_before_it_and_leaves_other_scenes() -> None:
    env = SuiteEnv("wide", "train", shuffle_seed=0)
    _first_route(env, OBSTACLE_FAMILIES)
    scene = env.current.scene
    selector = next(s for s in OBSTACLES if s.rows(scene).size)
    ego = int(np.flatnonzero(scene.actors.behaviour == Behaviour.EGO)[0])
    half = float(scene.actors.length[ego]) / 2
    for distance in POSE_DISTANCE_M:
        moved = near_obstacle(distance, 20.0)(scene)
        gap = np.linalg.norm(moved.actors.position[selector.rows(moved)[0]] - moved.actors.position[ego])
        # centre to centre: the distance and half the ego along the road, the obstacle's
        # offset (under 5 m) across it
        assert distance + half - 0.5 <= gap <= np.hypot(distance + half, 5.0)
    _first_route(env, {"wide/pedestrian_crossing"})
    plain = env.current.scene
    same = near_obstacle(20.0, 20.0)(plain)
    assert np.array_equal(same.actors.position, plain.actors.position)
    assert np.array_equal(same.actors.heading, plain.actors.heading)


def test_make_env_stacks_the_injections_and_checks_the_share() -> None:
    env = make_env("wide", "train", 0, crash_injection=0.5, pose_injection=0.5)
    assert isinstance(env.env, CrashInjection) and isinstance(env.env.env, PoseInjection)
    assert not isinstance(make_env("wide", "train", 0, crash_injection=0.5).env.env, PoseInjection)
    with pytest.raises(ValueError, match="probability must be in"):
        make_env("wide", "train", 0, pose_injection=1.5)
    with pytest.raises(ValueError, match="pose_injection must be in"):
        FinetuneConfig(pose_injection=-0.1)


def test_a_pose_off_the_route_leaves_the_start_as_built(monkeypatch: pytest.MonkeyPatch) -> None:
    # 500 m before any obstacle is before every route's start: no start can be moved
    monkeypatch.setattr(suite_env, "POSE_DISTANCE_M", (500.0, 500.0))
    assert not any(injected for _, injected, _, _ in _starts(1.0, resets=12))
    plain, far = _starts(0.0, resets=12), _starts(1.0, resets=12)
    assert [left for *_, left, _ in plain] == pytest.approx([left for *_, left, _ in far])
