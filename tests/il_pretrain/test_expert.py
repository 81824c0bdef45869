"""The privileged expert against the lane follower on scenes where they must differ."""

from __future__ import annotations

import pytest

from plantrl.eval.benchmark import run_route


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
    assert expert["success"] and expert["ds"] == pytest.approx(100.0)
    assert naive["ds"] < 80.0
    if scenario == "construction_obstacle":
        assert naive["ended_by"] == "duration" and naive["rc"] < 60  # it waits behind the cones for ever
    if scenario == "signalized_junction":
        assert naive["red_lights"] == 1
    if scenario == "emergency_vehicle_behind":
        assert naive["failed_to_yield"] == 1
