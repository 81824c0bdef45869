"""PDM-Lite's controllers (reused by PlanT 2.0) and the ego vehicle model they drive.

A ``Plan`` (path + waypoints, ego frame) becomes steer/throttle/brake at 20 Hz:

- target speed from waypoints: ``|wp[2] - wp[3]| * 4`` (3rd and 4th waypoint at 4 Hz);
- lateral: the path resampled every 0.1 m, a speed-dependent lookahead point, heading
  error to it in degrees / 90, and a PID (KP 3.1184, KI 0.6406 on the mean of the last 6
  errors, KD 1.3783), clipped to [-1, 1];
- longitudinal: PDM-Lite's linear-regression throttle with its brake rules.

The ego vehicle model (``EgoModel``) is ours, since CARLA's physics is not available:
a kinematic bicycle at the centre of gravity with these stated maps:

- wheel angle = ``steer * max_wheel_angle`` (positive steer turns left: y is left here,
  CARLA's steer is the mirror image);
- acceleration = ``throttle_gain * (throttle - hold(v))`` when not braking, where ``hold``
  is the throttle PDM-Lite's regression outputs at zero speed error, so the regression's
  steady state is a true steady state of our car; ``-brake * brake_decel`` when braking.
  Speed never goes negative (no reverse gear).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

N_PATH = 20
N_WAYPOINTS = 8
WAYPOINT_DT = 0.25  # s between waypoints (4 Hz)
PATH_RESOLUTION = 0.1  # m, PDM-Lite resamples the route this finely

# PDM-Lite lateral PID.
LAT_KP, LAT_KI, LAT_KD = 3.1184, 0.6406, 1.3783
LAT_WINDOW = 6
# PDM-Lite longitudinal linear regression.
LON_PARAMS = (1.19903, -0.80576, 1.71082, 0.92189, 1.55650, -0.70135)
LON_MAX_ERROR_KMH = 1.89  # full throttle above this speed error
LON_BRAKE_RATIO = 1.03127  # brake when speed / target exceeds this
BRAKE_SPEED = 0.05  # m/s: a target below this means brake


def target_speed_from_waypoints(waypoints: np.ndarray) -> float:
    """PDM-Lite's target speed: distance between the 3rd and 4th waypoint times 4 Hz."""
    return float(np.linalg.norm(waypoints[3] - waypoints[2]) / WAYPOINT_DT)


def lookahead_points(speed: float) -> int:
    """PDM-Lite's lookahead in 0.1 m path points: 24..105 (2.4 m .. 10.5 m)."""
    return int(np.clip(0.9755 * speed * 3.6 + 1.9153, 24, 105))


def resample_polyline(points: np.ndarray, step: float) -> np.ndarray:
    """Points every ``step`` metres along a polyline (first point kept, last reached)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-6])
    points = points[keep]
    if points.shape[0] < 2:
        return points.copy()
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    s = np.arange(0.0, cum[-1] + 1e-9, step)
    return np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], -1)


def hold_throttle(speed: float) -> float:
    """PDM-Lite regression output at zero speed error: the throttle that holds ``speed``."""
    v = speed * 3.6 / 100
    a0, a1 = LON_PARAMS[0], LON_PARAMS[1]
    return min(max(a0 * v + a1 * v * v, 0.0), 1.0)


@dataclass
class Control:
    steer: float  # [-1, 1], positive left
    throttle: float  # [0, 1]
    brake: float  # [0, 1]


@dataclass
class PDMLiteController:
    """Lateral PID + longitudinal regression. PID state persists across decisions."""

    errors: deque[float] = field(default_factory=lambda: deque(maxlen=LAT_WINDOW))

    def reset(self) -> None:
        self.errors.clear()

    def lateral(self, path_world: np.ndarray, position: np.ndarray, heading: float, speed: float) -> float:
        """Steer toward the lookahead point of a dense world-frame path (0.1 m spacing).

        The plan is held for 0.25 s while the ego moves along it, so the lookahead is counted
        from the path point closest to the ego, not from the path's first point.
        """
        closest = int(np.argmin(np.sum((path_world - position) ** 2, axis=1)))
        idx = closest + lookahead_points(speed)
        if idx < path_world.shape[0]:
            target = path_world[idx]
        else:  # extend the last segment straight on
            last, prev = path_world[-1], path_world[max(-2, -path_world.shape[0])]
            direction = last - prev
            norm = np.linalg.norm(direction)
            direction = direction / norm if norm > 1e-9 else np.array([np.cos(heading), np.sin(heading)])
            target = last + direction * (idx - path_world.shape[0] + 1) * PATH_RESOLUTION
        delta = target - position
        desired = np.arctan2(delta[1], delta[0])
        error = (desired - heading) % (2 * np.pi)
        error = error if error < np.pi else error - 2 * np.pi
        error = float(np.degrees(error) / 90.0)
        self.errors.append(error)
        derivative = self.errors[-1] - self.errors[-2] if len(self.errors) >= 2 else 0.0
        integral = float(np.mean(self.errors))
        return float(np.clip(LAT_KP * error + LAT_KD * derivative + LAT_KI * integral, -1.0, 1.0))

    @staticmethod
    def longitudinal(target_speed: float, speed: float) -> tuple[float, float]:
        """(throttle, brake) from PDM-Lite's linear regression."""
        if target_speed < 1e-5 or target_speed < BRAKE_SPEED:
            return 0.0, 1.0
        if speed / target_speed > LON_BRAKE_RATIO:
            return 0.0, 1.0
        speed_kmh, target_kmh = speed * 3.6, target_speed * 3.6
        err_kmh = max(target_kmh - speed_kmh, 0.0)
        if err_kmh > LON_MAX_ERROR_KMH:
            return 1.0, 0.0
        v, e = speed_kmh / 100, err_kmh / 100
        p = LON_PARAMS
        throttle = p[0] * v + p[1] * v**2 + p[2] * (100 * e) + p[3] * e**2 + p[4] * v * e + p[5] * v**2 * e
        return float(np.clip(throttle, 0.0, 1.0)), 0.0


@dataclass(frozen=True)
class EgoModelConfig:
    """The ego's vehicle model; see the module docstring for the maps."""

    wheelbase: float = 2.9
    max_wheel_angle: float = 0.6  # rad at |steer| = 1
    throttle_gain: float = 4.0  # m/s^2 per unit throttle above the hold throttle
    brake_decel: float = 8.0  # m/s^2 at brake = 1
    max_speed: float = 40.0

    def __post_init__(self) -> None:
        for name in ("wheelbase", "max_wheel_angle", "throttle_gain", "brake_decel", "max_speed"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"EgoModelConfig.{name} must be a positive number, got {value!r}")


def ego_step(
    cfg: EgoModelConfig,
    position: np.ndarray,
    heading: float,
    speed: float,
    control: Control,
    dt: float,
) -> tuple[np.ndarray, float, float]:
    """Advance the ego one tick: kinematic bicycle, slip angle at the centre of gravity."""
    wheel = min(max(control.steer, -1.0), 1.0) * cfg.max_wheel_angle
    if control.brake > 0:
        acc = -min(control.brake, 1.0) * cfg.brake_decel
    else:
        acc = cfg.throttle_gain * (min(max(control.throttle, 0.0), 1.0) - hold_throttle(speed))
    beta = math.atan(0.5 * math.tan(wheel))
    step = speed * dt
    new_position = np.array(
        [position[0] + step * math.cos(heading + beta), position[1] + step * math.sin(heading + beta)]
    )
    new_heading = heading + speed * math.sin(beta) / (cfg.wheelbase / 2) * dt
    new_speed = min(max(speed + acc * dt, 0.0), cfg.max_speed)
    return new_position, new_heading, new_speed
