"""Infraction and progress events, with CARLA Leaderboard 2.0's numeric definitions.

Sources (carla-simulator/scenario_runner and carla-simulator/leaderboard, branch
``leaderboard-2.0``; see docs/world.md for the quotes):

- route deviation (``InRouteTest``, ``offroad_max=30``): the ego is 30 m or more from the
  route, or it has driven more than 30 % of the route length while 15 m or more from it;
  the route ends, no penalty factor.
- agent blocked (``ActorBlockedTest``): speed below 0.1 m/s for more than 180 s; the route
  ends, no penalty factor (Bench2Drive uses 60 s).
- route timeout (``RouteTimeoutBehavior``): 300 s plus the time to drive the route at 10 %
  of its speed limit; the route ends, no penalty factor.
- outside route lanes (``OutsideRouteLanesTest``): distance driven outside the route's lanes
  (opposite lane, off the road) as a percentage of the distance driven; factor 1 - pct/100.
  Inside a scenario's bypass zone the lanes beside the route count as route.
- collisions (``CollisionTest``): a continuing contact is one collision; the same actor
  counts again only once 5 s (``MAX_ID_TIME = 5``) have passed since the two last touched,
  or the ego has driven 3 m since then. CARLA drops collisions while the ego stands
  (speed < 0.1 m/s); we log them with ``ego_standing=True`` so that the paper's filtering
  stays visible.

Our own: ``post_crash`` distance, from a counted collision (ego moving) to the first moment
the ego is below 0.1 m/s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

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
    collision_repeat_s: float = 5.0
    collision_repeat_m: float = 3.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"EventConfig.{name} must be a non-negative number, got {value!r}")


@dataclass(frozen=True)
class Collision:
    t: float
    other_id: int
    other_class: str  # "vehicle", "pedestrian", "static", "layout", ...
    other_kind: str
    impact_speed: float  # |v_ego - v_other| at contact, m/s
    ego_speed: float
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
    off_route_m: float = 0.0
    outside_lanes_pct: float = 0.0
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


@dataclass
class _ContactMemory:
    last_t: float  # last tick in contact
    odometer: float  # ego odometer at the last tick in contact


class EventTracker:
    """Turns per-tick ego state and contacts into events. One per episode."""

    def __init__(self, cfg: EventConfig, route_length: float, route_timeout_s: float) -> None:
        self.cfg = cfg
        self.route_length = route_length
        self.route_timeout_s = route_timeout_s
        self.progress = 0.0
        self.odometer = 0.0
        self.off_route_total = 0.0
        self.far_total = 0.0
        self.standing_time = 0.0
        self.memory: dict[int, _ContactMemory] = {}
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
        contacts: list[tuple[int, str, str, float, float, np.ndarray]],
    ) -> None:
        """Update with one tick. ``contacts``: (other id, class, kind, impact speed, ego speed
        at the contact, position)."""
        cfg = self.cfg
        self.odometer += moved_m
        out.driven_m += moved_m
        self.progress = max(self.progress, min(progress_s, self.route_length))
        if not on_route:
            self.off_route_total += moved_m
            out.off_route_m += moved_m
        if distance_to_route >= cfg.route_deviation_soft_m:
            self.far_total += moved_m
        driving_after_crash = bool(self.pending_crash)  # since an earlier tick's collision
        for other_id, other_class, other_kind, impact, speed_at_contact, pos in contacts:
            mem = self.memory.get(other_id)
            # a continuing contact (a scrape) is one collision; after the two separated, it
            # counts again once 5 s have passed or the ego has driven 3 m since they touched
            counts = (
                mem is None
                or t - mem.last_t >= cfg.collision_repeat_s
                or self.odometer - mem.odometer >= cfg.collision_repeat_m
            )
            if counts:
                standing = speed_at_contact < STANDING_SPEED
                out.collisions.append(
                    Collision(
                        t,
                        other_id,
                        other_class,
                        other_kind,
                        float(impact),
                        float(speed_at_contact),
                        standing,
                        float(pos[0]),
                        float(pos[1]),
                    )
                )
                self.collision_count += 1
                self.memory[other_id] = _ContactMemory(t, self.odometer)
                if not standing:
                    self.pending_crash.append((t, self.odometer))
            else:
                assert mem is not None
                mem.last_t, mem.odometer = t, self.odometer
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
        out.outside_lanes_pct = 100.0 * self.off_route_total / max(self.odometer, 1e-9)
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
