"""PDM-Lite controllers on our ego model, against the issue's bars."""

from __future__ import annotations

import numpy as np

from plantrl.envs.controllers import (
    Control,
    EgoModelConfig,
    PDMLiteController,
    ego_step,
    lookahead_points,
    target_speed_from_waypoints,
)

DT = 0.05


def _drive(path_fn, speed0: float, target: float, seconds: float, pos0, heading0: float = 0.0):
    cfg, ctl = EgoModelConfig(), PDMLiteController()
    pos, heading, speed = np.array(pos0, float), heading0, speed0
    trace = []
    for k in range(int(seconds / DT)):
        if k % 5 == 0:
            path = path_fn(pos)
        steer = ctl.lateral(path, pos, heading, speed)
        throttle, brake = ctl.longitudinal(target, speed)
        pos, heading, speed = ego_step(cfg, pos, heading, speed, Control(steer, throttle, brake), DT)
        trace.append((pos.copy(), speed))
    return trace


def _straight(pos):
    xs = np.arange(pos[0] - 1, pos[0] + 30, 0.1)
    return np.stack([xs, np.zeros_like(xs)], -1)


def test_straight_road_cross_track_below_10cm_after_3s() -> None:
    trace = _drive(_straight, 10.0, 10.0, 6.0, (0.0, 1.0))
    cte = np.array([abs(p[1]) for p, _ in trace])
    assert cte[0] > 0.5  # it did start off the line
    assert cte[int(3 / DT) :].max() < 0.1


def test_30m_curve_at_8ms_cross_track_below_half_metre() -> None:
    radius = 30.0

    def circle(pos):
        phi0 = np.arctan2(pos[1] - radius, pos[0])
        phis = phi0 + np.arange(-0.1, 30 / radius, 0.1 / radius)
        return np.stack([radius * np.cos(phis), radius + radius * np.sin(phis)], -1)

    trace = _drive(circle, 8.0, 8.0, 15.0, (0.0, 0.0))  # a full half-circle and more
    cte = np.array([abs(np.hypot(p[0], p[1] - radius) - radius) for p, _ in trace])
    assert cte.max() < 0.5


def test_speed_within_half_a_metre_per_second_after_5s() -> None:
    trace = _drive(_straight, 0.0, 10.0, 10.0, (0.0, 0.0))
    speeds = np.array([v for _, v in trace])
    assert np.abs(speeds[int(5 / DT) :] - 10.0).max() < 0.5


def test_pdm_lite_rules() -> None:
    wps = np.array([[0.0, 0], [1, 0], [2, 0], [4.5, 0], [7, 0], [9, 0], [11, 0], [13, 0]])
    assert np.isclose(target_speed_from_waypoints(wps), 10.0)  # 2.5 m * 4 Hz
    assert lookahead_points(0.0) == 24 and lookahead_points(40.0) == 105
    assert PDMLiteController.longitudinal(0.0, 3.0) == (0.0, 1.0)  # stop: brake
    assert PDMLiteController.longitudinal(10.0, 10.5) == (0.0, 1.0)  # 5 % over: brake
    assert PDMLiteController.longitudinal(10.0, 5.0) == (1.0, 0.0)  # far below: full throttle
