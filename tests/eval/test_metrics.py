"""Route and suite metrics on hand-built event logs, checked against values computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.scoring import RouteResult, route_result
from plantrl.eval.metrics import paired_bootstrap, summarise


def _step(t, pct, length=200.0, driven=5.0, **kw):
    base = {
        "t": t,
        "progress_pct": pct,
        "route_length_m": length,
        "driven_m": driven,
        "collisions": [],
        "post_crash_stops": [],
        "red_lights": [],
        "stop_signs": [],
        "failed_to_yield": [],
        "scenario_timeouts": [],
        "outside_lanes_pct": 0.0,
        "outside_lanes_m": 0.0,
        "min_speed_checkpoints": [],
        "min_speed_open_pct": 100.0,
        "completed": False,
        "route_deviation": False,
        "blocked": False,
        "timeout": False,
    }
    base.update(kw)
    return base


def _hit(cls, standing=False, other_speed=5.0):
    return {"other_class": cls, "ego_standing": standing, "other_speed": other_speed}


def test_clean_completed_route_scores_100_and_succeeds() -> None:
    r = route_result("s", "F", 1, [_step(1, 50), _step(2, 100, completed=True)])
    assert (r.rc, r.is_, r.ds, r.nds, r.success, r.ended_by) == (100.0, 1.0, 100.0, 100.0, True, "completed")


def test_penalties_multiply_and_standing_collisions_do_not_count() -> None:
    steps = [
        _step(1, 40, collisions=[_hit("vehicle"), _hit("static", standing=True)]),
        _step(2, 80, red_lights=[{"t": 2}], collisions=[_hit("pedestrian")]),
        _step(3, 80, outside_lanes_pct=10.0),
    ]
    r = route_result("s", "F", 1, steps, unstopped_crash_m=[12.0])
    is_expected = 0.6 * 0.5 * 0.7 * 0.9  # vehicle, pedestrian, red light, 10 % outside lanes
    assert np.isclose(r.is_, is_expected)
    assert np.isclose(r.ds, 80 * is_expected)
    assert r.collisions == {"vehicle": 1, "pedestrian": 1} and r.standing_collisions == 1
    # NDS: d = 0.8 * 0.2 km = 0.16; factors (0.2 p)^(n / d) for each infraction
    d = 0.16
    nds = 80 * (0.2 * 0.6) ** (1 / d) * (0.2 * 0.5) ** (1 / d) * (0.2 * 0.7) ** (1 / d) * 0.9
    assert np.isclose(r.nds, nds)
    assert not r.success and r.post_crash_m == [12.0] and r.ended_by == "duration"


def test_emergency_and_layout_collisions_use_vehicle_and_static_factors() -> None:
    r = route_result(
        "s", "F", 1, [_step(1, 100, completed=True, collisions=[_hit("emergency"), _hit("layout")])]
    )
    assert np.isclose(r.is_, 0.6 * 0.65)
    assert r.collisions == {"vehicle": 1, "static": 1}


def test_suite_summary_rates_and_families() -> None:
    a = route_result(
        "a",
        "A",
        1,
        [
            _step(
                1,
                100,
                driven=500.0,
                completed=True,
                collisions=[_hit("vehicle")],
                post_crash_stops=[{"distance_m": 4.0, "collision_t": 1}],
            )
        ],
    )
    b = route_result("b", "B", 1, [_step(1, 50, driven=500.0, stop_signs=[{"t": 1}])])
    s = summarise([a, b])
    assert np.isclose(s["ds"], (60.0 + 40.0) / 2)
    assert np.isclose(s["rc"], 75.0) and s["success_rate"] == 0.0
    assert np.isclose(s["collisions_per_km"]["vehicle"], 1.0)  # one collision over 1 km driven
    assert s["post_crash_m"] == 4.0 and s["stop_signs"] == 1
    assert set(s["per_family"]) == {"A", "B"} and np.isclose(s["per_family"]["B"]["ds"], 40.0)
    assert set(s["per_family"]["A"]) == set(s) - {"per_family"}


def test_collisions_into_standing_vehicles_are_counted_apart() -> None:
    steps = [
        _step(1, 40, collisions=[_hit("vehicle", other_speed=0.0), _hit("vehicle", other_speed=6.0)]),
        # an emergency vehicle counts as a vehicle; a static object and a contact while the
        # ego stood do not count
        _step(2, 60, collisions=[_hit("emergency", other_speed=0.05), _hit("static", other_speed=0.0)]),
        _step(3, 60, collisions=[_hit("vehicle", standing=True, other_speed=0.0)]),
    ]
    r = route_result("s", "F", 1, steps)
    assert r.into_standing_vehicles == 2 and r.collisions == {"vehicle": 3, "static": 1}
    assert summarise([r])["into_standing_vehicles"] == 2
    # a route scored before the count existed reads back, and the suite's count is unknown
    old = r.to_dict()
    del old["into_standing_vehicles"]
    assert summarise([RouteResult.from_dict(old), r])["into_standing_vehicles"] is None
    broken = r.to_dict()
    del broken["rc"]
    with pytest.raises(ValueError, match="scored by another plantrl"):
        RouteResult.from_dict(broken)


def test_the_line_is_the_median_offset_and_unknown_for_a_suite_with_a_route_without_it() -> None:
    steps = [_step(1, 50), _step(2, 100, completed=True)]
    # a swing out past an obstacle moves the mean, not the median: the line kept
    r = route_result("s", "F", 1, steps, lateral_offsets=[0.2, 0.1, 3.5, 0.3, 0.2])
    assert r.line_offset_m == pytest.approx(0.2)
    other = route_result("s", "F", 2, steps, lateral_offsets=[-0.4, -0.4])
    assert summarise([r, other])["line_offset_m"] == pytest.approx(-0.1)
    assert summarise([r, route_result("s", "F", 3, steps)])["line_offset_m"] is None
    assert RouteResult.from_dict(r.to_dict()).line_offset_m == pytest.approx(0.2)


def test_paired_bootstrap_interval() -> None:
    a = {("s", i): 90.0 + (i % 3) for i in range(60)}
    b = {("s", i): 80.0 + (i % 3) for i in range(60)}
    r = paired_bootstrap(a, b)
    assert r["pairs"] == 60 and np.isclose(r["mean_diff"], 10.0)
    assert np.isclose(r["ci_low"], 10.0) and np.isclose(r["ci_high"], 10.0)  # every pair differs by 10
    noisy = {k: v + (5.0 if k[1] % 2 else -5.0) for k, v in b.items()}
    r = paired_bootstrap(a, noisy)
    assert r["ci_low"] < 10.0 < r["ci_high"] and r["ci_low"] > 0
    with pytest.raises(ValueError, match="at least 2 shared routes"):
        paired_bootstrap({("s", 1): 1.0}, {("t", 1): 1.0})


def test_min_speed_checkpoints_multiply_into_is_ds_and_nds() -> None:
    # checkpoints of 60 % and 120 % close on the way; the open one (80 %) is scored because the
    # route ended past 95 %: factors 1 - 0.3 x 0.4 = 0.88 and 1 - 0.3 x 0.2 = 0.94
    steps = [
        _step(1, 30, min_speed_checkpoints=[60.0]),
        _step(2, 70, min_speed_checkpoints=[120.0]),
        _step(3, 100, completed=True, min_speed_open_pct=80.0),
    ]
    r = route_result("s", "F", 1, steps)
    assert r.min_speed_pct == [60.0, 120.0, 80.0]
    assert np.isclose(r.min_speed_factor, 0.88 * 0.94)
    assert np.isclose(r.is_, 0.88 * 0.94) and np.isclose(r.ds, 100 * 0.88 * 0.94)
    assert np.isclose(r.nds, 100 * 0.88 * 0.94)
    assert r.success  # Bench2Drive's success has no minimum-speed test
    # ended at 90 %: the open checkpoint is not scored (MinimumSpeedRouteTest.terminate)
    short = route_result(
        "s", "F", 1, [_step(1, 30, min_speed_checkpoints=[60.0]), _step(2, 90, min_speed_open_pct=10.0)]
    )
    assert short.min_speed_pct == [60.0] and np.isclose(short.min_speed_factor, 0.88)
    summary = summarise([r, short])
    assert summary["min_speed_infractions"] == 3 and np.isclose(
        summary["min_speed_pct"], (60 + 120 + 80 + 60) / 4
    )
    # DS without the min-speed factor (Bench2Drive's): 100 for the first route, 90 x 1 for the second
    assert np.isclose(summary["ds_without_min_speed"], (100.0 + short.rc) / 2)
    assert np.isclose(summary["ds"], (100 * 0.88 * 0.94 + short.rc * 0.88) / 2)
