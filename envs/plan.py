"""The plan every driver outputs, and its execution by PDM-Lite's controllers.

A ``Plan`` is in the ego frame at decision time (x forward, y left, metres): 20 path points
1 m apart (0..19 m) for steering and 8 waypoints at 4 Hz (0.25..2.0 s) for speed. The env's
action is the plan flattened: path rows first, then waypoint rows (56 numbers).

At a decision the plan is fixed in the world frame; at every 20 Hz tick the controllers
steer along that world-frame path from the ego's current pose, so they never follow a
stale ego-frame path. PID state persists across decisions (PDM-Lite's gains assume 20 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from plantrl.envs.controllers import (
    N_PATH,
    N_WAYPOINTS,
    PATH_RESOLUTION,
    Control,
    PDMLiteController,
    resample_polyline,
    target_speed_from_waypoints,
)
from plantrl.envs.geometry import to_world

ACTION_SIZE = 2 * (N_PATH + N_WAYPOINTS)
ACTION_BOUND = 100.0  # m: contains every plan the expert makes (SB3 clips to the bounds)


@dataclass(frozen=True)
class Plan:
    path: np.ndarray  # (20, 2) ego frame, m
    waypoints: np.ndarray  # (8, 2) ego frame, m

    def __post_init__(self) -> None:
        for name, rows in (("path", N_PATH), ("waypoints", N_WAYPOINTS)):
            value = getattr(self, name)
            if value.shape != (rows, 2):
                raise ValueError(f"Plan.{name} must have shape ({rows}, 2), got {value.shape}")
            if not np.all(np.isfinite(value)):
                bad = np.argwhere(~np.isfinite(value))[0]
                raise ValueError(f"Plan.{name}[{bad[0]}, {bad[1]}] is not finite ({value[tuple(bad)]})")

    @classmethod
    def from_action(cls, action: np.ndarray) -> Plan:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (ACTION_SIZE,):
            raise ValueError(
                f"action must have shape ({ACTION_SIZE},) = 20 path points + 8 waypoints, flattened; "
                f"got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a))[0])
            part = "path" if i < 2 * N_PATH else "waypoints"
            row = (i if i < 2 * N_PATH else i - 2 * N_PATH) // 2
            raise ValueError(f"action[{i}] ({part} point {row}) is {a[i]}: actions must be finite")
        return cls(a[: 2 * N_PATH].reshape(N_PATH, 2), a[2 * N_PATH :].reshape(N_WAYPOINTS, 2))

    def to_action(self) -> np.ndarray:
        return np.concatenate([self.path.ravel(), self.waypoints.ravel()]).astype(np.float32)

    @property
    def target_speed(self) -> float:
        return target_speed_from_waypoints(self.waypoints)


@dataclass
class PlanExecutor:
    """Holds the current plan in the world frame and turns it into controls each tick."""

    controller: PDMLiteController = field(default_factory=PDMLiteController)
    path_world: np.ndarray | None = None  # dense, 0.1 m
    waypoints_world: np.ndarray | None = None
    target_speed: float = 0.0

    def reset(self) -> None:
        self.controller.reset()
        self.path_world = None
        self.waypoints_world = None
        self.target_speed = 0.0

    def set_plan(self, plan: Plan, ego_position: np.ndarray, ego_heading: float) -> None:
        path = to_world(plan.path, ego_position, ego_heading)
        # the path starts at the ego: prepend it so the resampled path is anchored there
        path = np.concatenate([ego_position[None, :], path], axis=0)
        self.path_world = resample_polyline(path, PATH_RESOLUTION)
        self.waypoints_world = to_world(plan.waypoints, ego_position, ego_heading)
        self.target_speed = plan.target_speed

    def control(self, position: np.ndarray, heading: float, speed: float) -> Control:
        assert self.path_world is not None, "set_plan before control"
        if self.path_world.shape[0] < 2:  # a degenerate path: hold the wheel straight
            steer = 0.0
        else:
            steer = self.controller.lateral(self.path_world, position, heading, speed)
        throttle, brake = self.controller.longitudinal(self.target_speed, speed)
        return Control(steer, throttle, brake)
