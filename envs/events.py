"""Infraction and progress events, with CARLA Leaderboard 2.0's numeric definitions.

Sources (carla-simulator/scenario_runner and carla-simulator/leaderboard, branch
``leaderboard-2.0``; docs/benchmark.md says where the counting differs):

- route deviation (``InRouteTest``, ``offroad_max=30``): the ego is 30 m or more from the
  route, or it has driven more than 30 % of the route length while 15 m or more from it;
  the route ends, no penalty factor.
- agent blocked (``ActorBlockedTest``): speed below 0.1 m/s for more than 180 s; the route
  ends, no penalty factor (Bench2Drive uses 60 s).
- route timeout (``RouteTimeoutBehavior``): 300 s plus the time to drive the route at 10 %
  of its speed limit; the route ends, no penalty factor.
- collisions (``CollisionTest``, ``COLLISION_RADIUS = 5``, ``MAX_ID_TIME = 5``,
  ``EPSILON = 0.1``): a contact is a new collision unless its other actor is the one of the
  last counted collision and that was less than 5 s ago, or the ego is within 5 m of where
  it was at the last counted collision (whatever the actor). The location memory ends once
  the ego is more than 5 m from it, the id memory 5 s after the counted collision (not after
  the last contact). CARLA drops contacts while the ego stands (below 0.1 m/s); we log them
  with ``ego_standing=True`` (a memory of their own, so they never hide a counted one) and
  the score ignores them, so that the paper's data filtering stays visible.
- minimum speed (``MinimumSpeedRouteTest``, ``checkpoints=4`` in ``route_scenario.py``): the
  route is cut into 4 checkpoints of equal length; while the ego drives one, every tick with
  background traffic adds the ego's speed and the mean speed of all background vehicles
  (``traffic_speed``); a checkpoint closes once progress has passed its length, and scores
  ``100 x mean ego speed / mean traffic speed`` (100 when there was no traffic, not capped).
  The last checkpoint is scored at the end of the route if progress is above 95 %
  (``envs/scoring.py``). Each checkpoint below 100 % costs a factor ``1 - 0.3 (1 - pct/100)``.
- outside route lanes (``OutsideRouteLanesTest``): the route progress made while the ego is
  outside the route's lanes (in the opposite lane or off the road; inside a scenario's
  bypass zone the lanes beside the route count as route), as a percentage of all route
  progress made; factor 1 - pct/100.

Our own: ``post_crash`` distance, from a counted collision (ego moving) to the first moment
the ego is below 0.1 m/s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

STANDING_SPEED = 0.1  # m/s: CARLA's EPSILON in CollisionTest, ActorBlockedTest's min_speed


@dataclass(frozen=True)
class EventConfig:
    route_deviation_m: float = 30.0
    route_deviation_soft_m: float = 15.0
    route_deviation_soft_frac: float = 0.30
    blocked_s: float = 180.0
    route_timeout_min_s: float = 300.0
    route_timeout_speed_frac: float = 0.10
    collision_radius_m: float = 5.0  # CollisionTest.COLLISION_RADIUS
    collision_id_time_s: float = 5.0  # CollisionTest.MAX_ID_TIME
    min_speed_checkpoints: int = 4  # MinimumSpeedRouteTest(checkpoints=4) in route_scenario.py

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"EventConfig.{name} must be a non-negative number, got {value!r}")


class Contact(NamedTuple):
    """One tick's contact of the ego with another actor, as the world reports it."""

    other_id: int
    other_class: str
    other_kind: str
    impact_speed: float  # |v_ego - v_other| at contact, m/s
    ego_speed: float  # both speeds before the contact
    other_speed: float
    position: np.ndarray  # the ego's, after the contact is resolved


@dataclass(frozen=True)
class Collision:
    t: float
    other_id: int
    other_class: str  # "vehicle", "pedestrian", "static", "layout", ...
    other_kind: str
    impact_speed: float  # |v_ego - v_other| at contact, m/s
    ego_speed: float
    other_speed: float  # the other actor's, before the contact: 0 for one that had stopped
    ego_standing: bool
    x: float
    y: float


@dataclass(frozen=True)
class PostCrashStop:
    collision_t: float
    distance_m: float  # driven from the collision to the first moment below 0.1 m/s


@dataclass
class StepEvents:
    """What happened during one decision step (several 20 Hz ticks)."""

    t: float = 0.0
    progress_m: float = 0.0
    progress_pct: float = 0.0
    route_length_m: float = 0.0
    driven_m: float = 0.0
    collisions: list[Collision] = field(default_factory=list)
    post_crash_stops: list[PostCrashStop] = field(default_factory=list)
    post_crash_driving_m: float = 0.0  # driven this step while not yet stopped after a crash
    # at the end of the step: the ego's speed, and whether it has not stopped since a crash
    ego_speed: float = 0.0
    crashed_unstopped: bool = False
    off_route_m: float = 0.0  # driven this step outside the route's lanes
    outside_lanes_m: float = 0.0  # route progress so far made outside the route's lanes
    outside_lanes_pct: float = 0.0  # of all route progress so far
    # minimum speed: the percentages of the checkpoints closed this step, and of the open one
    # at the end of the step (the last checkpoint is scored from it when the route ends)
    min_speed_checkpoints: list[float] = field(default_factory=list)
    min_speed_open_pct: float = 100.0
    red_lights: list[dict] = field(default_factory=list)  # {"t", "line"}
    stop_signs: list[dict] = field(default_factory=list)  # {"t", "line"}
    failed_to_yield: list[dict] = field(default_factory=list)  # {"t", "emergency_id"}
    scenario_timeouts: list[dict] = field(default_factory=list)  # {"t", "zone"}
    route_deviation: bool = False
    blocked: bool = False
    timeout: bool = False
    completed: bool = False

    @property
    def route_ended(self) -> bool:
        return self.route_deviation or self.blocked or self.timeout or self.completed

    def to_dict(self) -> dict:
        out = asdict(self)
        out["route_ended"] = self.route_ended
        return out


class _CollisionMemory:
    """CARLA's ``CollisionTest`` memory: the other actor of the last counted collision (for
    ``id_time_s`` after it) and where the ego was then (until it is more than ``radius_m``
    away)."""

    def __init__(self, radius_m: float, id_time_s: float) -> None:
        self.radius_m = radius_m
        self.id_time_s = id_time_s
        self.other_id: int | None = None
        self.t = 0.0
        self.ego_xy: np.ndarray | None = None

    def ignores(self, other_id: int, ego_xy: np.ndarray) -> bool:
        if self.other_id == other_id:
            return True
        return self.ego_xy is not None and float(np.hypot(*(ego_xy - self.ego_xy))) <= self.radius_m

    def remember(self, other_id: int, t: float, ego_xy: np.ndarray) -> None:
        self.other_id, self.t, self.ego_xy = other_id, t, ego_xy.copy()

    def forget(self, t: float, ego_xy: np.ndarray) -> None:
        """After each tick's contacts, as ``CollisionTest.update`` does."""
        if self.ego_xy is not None and float(np.hypot(*(ego_xy - self.ego_xy))) > self.radius_m:
            self.ego_xy = None
        if self.other_id is not None and t - self.t > self.id_time_s:
            self.other_id = None


class _MinSpeed:
    """``MinimumSpeedRouteTest``: the route in checkpoints of equal length; per checkpoint the
    ego's mean speed over the mean speed of the background traffic, over the ticks that
    had traffic."""

    def __init__(self, route_length: float, checkpoints: int) -> None:
        self.checkpoint_m = route_length / max(checkpoints, 1)
        self.start_m = 0.0
        self.ego_sum = 0.0
        self.traffic_sum = 0.0
        self.points = 0

    def percentage(self) -> float:
        if self.points == 0 or self.traffic_sum == 0:
            return 100.0
        return round(self.ego_sum / self.traffic_sum * 100.0, 2)

    def tick(self, progress_m: float, ego_speed: float, traffic_speed: float | None) -> float | None:
        """Adds one tick; returns the percentage of a checkpoint this tick closed."""
        closed = None
        if progress_m - self.start_m > self.checkpoint_m:
            closed = self.percentage()
            self.start_m, self.ego_sum, self.traffic_sum, self.points = progress_m, 0.0, 0.0, 0
        if traffic_speed is not None:
            self.ego_sum += ego_speed
            self.traffic_sum += traffic_speed
            self.points += 1
        return closed


class EventTracker:
    """Turns per-tick ego state and contacts into events. One per episode."""

    def __init__(self, cfg: EventConfig, route_length: float, route_timeout_s: float) -> None:
        self.cfg = cfg
        self.route_length = route_length
        self.route_timeout_s = route_timeout_s
        self.progress = 0.0
        self.odometer = 0.0
        self.outside_progress = 0.0  # route progress made outside the route's lanes
        self.far_total = 0.0
        self.standing_time = 0.0
        self.counted = _CollisionMemory(cfg.collision_radius_m, cfg.collision_id_time_s)
        self.standing = _CollisionMemory(cfg.collision_radius_m, cfg.collision_id_time_s)
        self.min_speed = _MinSpeed(route_length, cfg.min_speed_checkpoints)
        self.pending_crash: list[tuple[float, float]] = []  # (collision t, odometer at it)
        self.collision_count = 0

    @property
    def crashed_unstopped(self) -> bool:
        """A collision with the ego moving has not been followed by a stop yet."""
        return bool(self.pending_crash)

    def unstopped_crashes(self) -> list[float]:
        """For collisions after which the ego has not stopped yet: metres driven since."""
        return [self.odometer - odo for _, odo in self.pending_crash]

    def tick(
        self,
        out: StepEvents,
        t: float,
        dt: float,
        ego_speed: float,
        moved_m: float,
        progress_s: float,
        distance_to_route: float,
        on_route: bool,
        contacts: list[Contact],
        *,
        ego_xy: np.ndarray,
        traffic_speed: float | None,
    ) -> None:
        """Update with one tick. ``contacts``: the ego's contacts of this tick; ``ego_xy``: the
        ego's position; ``traffic_speed``: the mean speed of the background traffic, None when
        there is none."""
        cfg = self.cfg
        self.odometer += moved_m
        out.driven_m += moved_m
        before = self.progress
        self.progress = max(self.progress, min(progress_s, self.route_length))
        if not on_route:
            out.off_route_m += moved_m
            self.outside_progress += self.progress - before
        if distance_to_route >= cfg.route_deviation_soft_m:
            self.far_total += moved_m
        driving_after_crash = bool(self.pending_crash)  # since an earlier tick's collision
        for c in contacts:
            standing = c.ego_speed < STANDING_SPEED
            memory = self.standing if standing else self.counted
            if memory.ignores(c.other_id, ego_xy):
                continue
            memory.remember(c.other_id, t, ego_xy)
            out.collisions.append(
                Collision(
                    t,
                    c.other_id,
                    c.other_class,
                    c.other_kind,
                    float(c.impact_speed),
                    float(c.ego_speed),
                    float(c.other_speed),
                    standing,
                    float(c.position[0]),
                    float(c.position[1]),
                )
            )
            self.collision_count += 1
            if not standing:
                self.pending_crash.append((t, self.odometer))
        self.counted.forget(t, ego_xy)
        self.standing.forget(t, ego_xy)
        closed = self.min_speed.tick(self.progress, ego_speed, traffic_speed)
        if closed is not None:
            out.min_speed_checkpoints.append(closed)
        out.min_speed_open_pct = self.min_speed.percentage()
        if self.pending_crash:
            if ego_speed < STANDING_SPEED:
                for crash_t, odo in self.pending_crash:
                    out.post_crash_stops.append(PostCrashStop(crash_t, self.odometer - odo))
                self.pending_crash.clear()
            elif driving_after_crash:
                out.post_crash_driving_m += moved_m
        self.standing_time = self.standing_time + dt if ego_speed < STANDING_SPEED else 0.0
        out.ego_speed = float(ego_speed)
        out.crashed_unstopped = self.crashed_unstopped
        out.t = t
        out.progress_m = self.progress
        out.route_length_m = self.route_length
        out.progress_pct = 100.0 * self.progress / max(self.route_length, 1e-9)
        out.outside_lanes_m = self.outside_progress
        out.outside_lanes_pct = 100.0 * self.outside_progress / max(self.progress, 1e-9)
        out.completed = out.completed or self.progress >= self.route_length - 1.0
        if out.completed:  # within a metre of the end is the end: RC 100
            self.progress = self.route_length
            out.progress_m, out.progress_pct = self.route_length, 100.0
        out.route_deviation = out.route_deviation or (
            distance_to_route >= cfg.route_deviation_m
            or self.far_total > cfg.route_deviation_soft_frac * self.route_length
        )
        out.blocked = out.blocked or self.standing_time > cfg.blocked_s
        out.timeout = out.timeout or t > self.route_timeout_s


ENDINGS = ("completed", "route_deviation", "blocked", "timeout")


def how_it_ended(events: dict) -> str:
    """What ended a route, from its last step's events dict; "duration" if none of those."""
    return next((k for k in ENDINGS if events[k]), "duration")


def route_timeout_s(cfg: EventConfig, route_s: np.ndarray, speed_limit: np.ndarray) -> float:
    """CARLA 2.0's RouteTimeoutBehavior: min timeout + the route at 10 % of its limit."""
    ds = np.diff(route_s)
    v = np.maximum(speed_limit[:-1] * cfg.route_timeout_speed_frac, 0.1)
    return float(cfg.route_timeout_min_s + np.sum(ds / v))
