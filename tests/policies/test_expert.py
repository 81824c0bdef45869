"""The privileged expert against the lane follower on scenes where they must differ."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.eval.closed_loop import run_route
from plantrl.policies.expert import Expert


@pytest.mark.parametrize(
    "scenario, seed",
    [
        ("construction_obstacle", 300001),
        ("signalized_junction", 300001),
        ("opposite_vehicle_taking_priority", 300000),
        ("pedestrian_crossing", 300002),
        ("emergency_vehicle_behind", 300003),
    ],
)
def test_expert_drives_cleanly_where_the_lane_follower_fails(scenario: str, seed: int) -> None:
    expert = run_route("expert", scenario, seed)
    naive = run_route("lane-follower", scenario, seed)
    # no infraction but the minimum-speed checkpoints (the expert waits where traffic moves)
    assert expert["success"] and expert["rc"] == 100.0
    assert expert["is"] == pytest.approx(expert["min_speed_factor"])
    assert naive["ds"] < 80.0
    if scenario == "construction_obstacle":
        assert naive["ended_by"] == "duration" and naive["rc"] < 60  # it waits behind the cones for ever
    if scenario == "signalized_junction":
        assert naive["red_lights"] == 1
    if scenario == "emergency_vehicle_behind":
        assert naive["failed_to_yield"] == 1


def test_a_driver_past_the_stop_point_of_a_stop_sign_is_told_to_stop_not_to_go() -> None:
    from plantrl.policies.expert import LANE_FOLLOWER

    # the lane follower ignores the sign; a shadow expert labels the states it reaches
    env = PlanTDrivingEnv({"scenario": "stop_sign"})
    env.reset(seed=100000)
    follower, shadow = Expert(LANE_FOLLOWER), Expert()
    labels = []  # (ego centre to the line in m, the shadow's target speed)
    for _ in range(200):
        w = env.world
        assert w is not None and w.rules is not None and w.ego is not None
        k = int(np.flatnonzero(w.rules.line_on_route & ~w.rules.line_is_light)[0])
        to_line = float(w.rules.line_s[k] - w._s[w.ego, w.rules.line_lane[k]])
        labels.append((to_line, shadow.plan(w).target_speed))
        *_, terminated, truncated, _ = env.step(follower.plan(w).to_action())
        if labels[-1][0] < -5 or terminated or truncated:
            break
    overshoot = [speed for to_line, speed in labels if 0.0 < to_line < 2.0]
    assert overshoot, "the follower must pass the line without stopping"
    assert max(overshoot) < 0.5  # until its centre crosses the line, the label is: stop


@pytest.mark.parametrize(
    "d, half_w, expected",
    [
        (None, 0.0, 1.2),  # nothing standing on the right: the cap
        (-2.6, 0.15, 1.2),  # the packaged fence: 2.6 - 0.15 - 1.0 - 0.2 - 0.05
        (-1.6, 0.15, 0.2),  # the same fence 1 m closer
        (-3.2, 1.0, 0.95),  # a parked car on the verge
        (3.0, 0.15, 1.2),  # a fence on the left leaves the right free
    ],
)
def test_the_room_to_make_way_is_read_from_what_stands_on_the_right(d, half_w, expected) -> None:
    objs = {
        "d": np.array([] if d is None else [d]),
        "half_w": np.array([] if d is None else [half_w]),
        "s": np.array([] if d is None else [20.0]),
        "still": np.array([] if d is None else [True], dtype=bool),
    }
    window = objs["s"] > 0
    assert Expert()._room_right(objs, window, half_w_ego=1.0) == pytest.approx(expected)
