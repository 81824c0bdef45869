"""Training's crash injection: a crash the policy did not cause, with what follows it kept."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.envs.plan import Plan
from plantrl.rl_finetune.suite_env import CrashInjection, SuiteEnv, make_env

# straight ahead at 8 m/s: the lane follower's plan on a straight road, blind to everything
STRAIGHT_8 = Plan(
    np.stack([np.arange(N_PATH, dtype=float), np.zeros(N_PATH)], -1),
    np.stack([8.0 * WAYPOINT_DT * np.arange(1, N_WAYPOINTS + 1), np.zeros(N_WAYPOINTS)], -1),
).to_action()


def _drive(env, decisions: int) -> list[dict]:
    env.reset(seed=3)
    infos = []
    for _ in range(decisions):
        _, _, terminated, truncated, info = env.step(STRAIGHT_8)
        infos.append(info)
        if terminated or truncated:
            break
    return infos


def test_an_injected_crash_comes_in_the_window_without_a_collision_penalty() -> None:
    # the route of reset seed 3 is a pedestrian crossing: the window ends before the pedestrian
    window = (4.0, 5.0)
    env = CrashInjection(SuiteEnv("short", "train", shuffle_seed=0), probability=1.0, seed=5, window_s=window)
    infos = _drive(env, 36)
    fired = [i for i, info in enumerate(infos) if info["injected_crash"]]
    assert len(fired) == 1  # once per episode
    assert window[0] <= infos[fired[0]]["t"] - 0.25 <= window[1] + 0.25
    world = env.unwrapped.current.world
    # the world counted the crash, the only one of this drive, and the ego (which does not
    # react) drives on after it...
    assert world.tracker.collision_count == 1
    after = infos[fired[0] :]
    assert sum(info["events"]["post_crash_driving_m"] for info in after) > 10.0
    # ...and the env the learner sees lists no collision with it
    assert not any(c["other_id"] == env.injected_id for info in infos for c in info["events"]["collisions"])


def test_without_injection_the_same_drive_has_no_injected_car() -> None:
    env = CrashInjection(SuiteEnv("short", "train", shuffle_seed=0), probability=0.0, seed=5)
    infos = _drive(env, 60)
    assert not any(info["injected_crash"] for info in infos)
    assert env.injected_id is None
    assert not any(tag == "injected" for tag in env.unwrapped.current.world.actors.tag)


def test_make_env_wraps_only_with_a_share_above_zero_and_checks_it() -> None:
    assert not isinstance(make_env("short", "train", 0).env, CrashInjection)
    assert isinstance(make_env("short", "train", 0, crash_injection=0.5).env, CrashInjection)
    with pytest.raises(ValueError, match="probability must be in"):
        make_env("short", "train", 0, crash_injection=1.5)
