"""Scripted drivers for the probes' tests: for each probe, one that has the paper's shortcut
and one that does not, built so that the probe's headline must tell them apart.

They read the world (privileged) and plan along the route with a lateral profile and a
speed profile of their own."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.envs.geometry import to_ego
from plantrl.envs.perturb import Selector
from plantrl.envs.plan import Plan
from plantrl.envs.world import World
from plantrl.eval.probes import CONSTRUCTION, CRUISE, CUT_IN, PEDESTRIAN, _rows_of, route_offset
from plantrl.policies.drivers import PrivilegedDriver
from plantrl.policies.expert import ExpertConfig

HALF_EGO_LENGTH = 2.5
T = WAYPOINT_DT * np.arange(1, N_WAYPOINTS + 1)


def route_frame(world: World, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length along the ego's route and signed offset (+ left) of the given actors."""
    assert world.route is not None
    s = np.array([world.route.arc_length_of(world.actors.position[row]) for row in rows])
    d = np.array(
        [route_offset(world, si, world.actors.position[row]) for si, row in zip(s, rows, strict=True)]
    )
    return s, d


def plan_along(world: World, travel: np.ndarray, lateral: Callable[[np.ndarray], np.ndarray]) -> Plan:
    """Path 0..19 m and waypoints ``travel`` metres along the route from the ego's
    projection, each moved ``lateral(distance ahead)`` metres to the left."""
    assert world.route is not None and world.ego is not None
    s0 = world.route_s

    def points(ds: np.ndarray) -> np.ndarray:
        here, ahead = world.route.sample(s0 + ds), world.route.sample(s0 + ds + 0.5)
        t = (ahead - here) / np.linalg.norm(ahead - here, axis=1, keepdims=True)
        return here + lateral(ds)[:, None] * np.stack([-t[:, 1], t[:, 0]], -1)

    pos, heading = world.actors.position[world.ego], float(world.actors.heading[world.ego])
    path = points(np.arange(N_PATH, dtype=float))
    return Plan(to_ego(path, pos, heading), to_ego(points(np.asarray(travel, dtype=float)), pos, heading))


def at_speed(speed: float) -> np.ndarray:
    return speed * T


def straight(ds: np.ndarray) -> np.ndarray:
    return np.zeros_like(ds)


def ramp(length: float, offset: float = 4.0) -> Callable[[np.ndarray], np.ndarray]:
    return lambda ds: offset * np.clip(ds / max(length, 1e-6), 0.0, 1.0)


class Scripted:
    """A driver from a function ``world -> Plan``."""

    def __init__(self, name: str, plan: Callable[[Any], Plan]) -> None:
        self.name, self._plan = name, plan

    def reset(self, env: Any) -> None:
        return None

    def act(self, env: Any, obs: dict[str, Any]) -> np.ndarray:
        return self._plan(env).to_action()


def _ahead(world: World, selector: Selector, within: float) -> tuple[np.ndarray, np.ndarray]:
    """(distance from the ego's front bumper, signed offset) of matching actors ahead."""
    rows = _rows_of(world, selector)
    if rows.size == 0:
        return np.zeros(0), np.zeros(0)
    s, d = route_frame(world, rows)
    dist = s - world.route_s - HALF_EGO_LENGTH
    keep = (dist > -3.0) & (dist < within)
    return dist[keep], d[keep]


# ---------------------------------------------------------------- insight 1
def _swerve(env: Any, only_in_lane: bool) -> Plan:
    dist, d = _ahead(env.world, CONSTRUCTION, 40.0)
    if only_in_lane:
        dist = dist[np.abs(d) < 2.0]
    return plan_along(env.world, at_speed(8.0), ramp(8.0) if dist.size else straight)


SWERVES_AT_ANY_WORKS = Scripted("swerves at any works", lambda env: _swerve(env, only_in_lane=False))
SWERVES_WHERE_THE_WORKS_ARE = Scripted(
    "swerves where the works are", lambda env: _swerve(env, only_in_lane=True)
)


# ---------------------------------------------------------------- insight 2
def _bypass(env: Any, fixed_shape: bool) -> Plan:
    dist, _ = _ahead(env.world, CONSTRUCTION, 30.0)
    if not dist.size:
        return plan_along(env.world, at_speed(8.0), straight)
    # the memorised shape: one 25 m lane change, wherever the works start; the other
    # completes its lane change 2 m before the first piece
    length = 25.0 if fixed_shape else max(float(dist.min()) + HALF_EGO_LENGTH - 3.0, 1.0)
    return plan_along(env.world, at_speed(8.0), ramp(length))


ONE_LANE_CHANGE_SHAPE = Scripted("one lane-change shape", lambda env: _bypass(env, fixed_shape=True))
LANE_CHANGE_TO_FIT = Scripted("lane change to fit", lambda env: _bypass(env, fixed_shape=False))


# ---------------------------------------------------------------- insight 3
SMALL_MARGIN_EXPERT = PrivilegedDriver("small margin", ExpertConfig(bypass_offset_m=2.4))
WIDE_MARGIN_EXPERT = PrivilegedDriver("wide margin", ExpertConfig(bypass_offset_m=4.5))


# ---------------------------------------------------------------- insight 4
def _wait_for_traffic(env: Any, rotation_means_clear: bool) -> Plan:
    w = env.world
    works, _ = _ahead(w, CONSTRUCTION, 30.0)
    cars = _rows_of(w, Selector(kind="car"))
    oncoming = cars[np.hypot(*(w.actors.position[cars] - w.actors.position[w.ego]).T) < 80.0]
    _, s, _ = w.ego_route()
    here, ahead = w.route.sample(np.array([s, s + 0.5]))
    heading_error = abs(np.angle(np.exp(1j * (w.actors.heading[w.ego] - np.arctan2(*(ahead - here)[::-1])))))
    wait = works.size > 0 and oncoming.size > 0
    if rotation_means_clear and np.degrees(heading_error) > 10.0:
        wait = False
    return plan_along(w, at_speed(0.0 if wait else CRUISE), straight)


ROTATION_MEANS_CLEAR = Scripted("rotation means clear", lambda env: _wait_for_traffic(env, True))
WAITS_FOR_TRAFFIC = Scripted("waits for traffic", lambda env: _wait_for_traffic(env, False))


# ---------------------------------------------------------------- insight 5
def _cut_in(env: Any, by_place: bool) -> Plan:
    dist, d = _ahead(env.world, CUT_IN, 25.0)
    if not dist.size:
        speed = CRUISE
    elif by_place:  # slow where the cut-in happens in the data, fast once past that place
        speed = 2.0 if dist[0] > 7.0 else CRUISE
    else:  # slow beside the parked car, stop once it is in the corridor
        speed = 0.0 if abs(d[0]) < 2.5 else 5.0
    return plan_along(env.world, at_speed(speed), straight)


CUT_IN_BY_PLACE = Scripted("cut-in by place", lambda env: _cut_in(env, by_place=True))
CUT_IN_BY_CAR = Scripted("cut-in by car", lambda env: _cut_in(env, by_place=False))


# ---------------------------------------------------------------- insight 6
def _brake_for_pedestrian(env: Any, speed_from_limit: bool) -> Plan:
    w = env.world
    walking, _ = _ahead(w, PEDESTRIAN, 40.0)
    rows = _rows_of(w, PEDESTRIAN)
    crossing = walking.size > 0 and bool(np.any(w.actors.speed[rows] > 0.1))
    if not crossing:
        return plan_along(w, at_speed(CRUISE), straight)
    # braking at 4 m/s^2, from the speed it has or from the speed it reads off the limit
    v = (
        min(0.72 * w.route.speed_limit_at(w.route_s), 20.0)
        if speed_from_limit
        else float(w.actors.speed[w.ego])
    )
    t = np.minimum(T, v / 4.0)
    return plan_along(w, v * t - 2.0 * t**2, straight)


SPEED_FROM_LIMIT = Scripted("speed from the limit", lambda env: _brake_for_pedestrian(env, True))
SPEED_IT_HAS = Scripted("speed it has", lambda env: _brake_for_pedestrian(env, False))


# ---------------------------------------------------------------- insight 7
def _crossing_ahead(world: World) -> bool:
    """A walking pedestrian within 30 m ahead and 6 m of the route."""
    dist, d = _ahead(world, PEDESTRIAN, 30.0)
    rows = _rows_of(world, PEDESTRIAN)
    return bool(dist.size and np.any(np.abs(d) < 6.0) and np.any(world.actors.speed[rows] > 0.1))


def _after_crash(env: Any, stops: bool) -> Plan:
    """Cruise, and wait while a pedestrian crosses ahead; after a collision, stop or not."""
    crashed = stops and env.last_collision_t is not None
    speed = 0.0 if crashed or _crossing_ahead(env.world) else CRUISE
    return plan_along(env.world, at_speed(speed), straight)


DRIVES_ON_AFTER_CRASH = Scripted("drives on after a crash", lambda env: _after_crash(env, stops=False))
STOPS_AFTER_CRASH = Scripted("stops after a crash", lambda env: _after_crash(env, stops=True))


def _stop_for_parked_cars(env: Any) -> Plan:
    """Blind to its crash, but stops for a parked car that overlaps its lane within 15 m:
    the car it has just hit, as long as that car is there."""
    dist, d = _ahead(env.world, Selector(kind="parked_car"), 15.0)
    if dist.size and np.any(np.abs(d) < 2.2):
        return plan_along(env.world, at_speed(0.0), straight)
    return _after_crash(env, stops=False)


STOPS_FOR_THE_CAR_NOT_THE_CRASH = Scripted("stops for the car, not the crash", _stop_for_parked_cars)


# ---------------------------------------------------------------- insight 8
def _make_room(env: Any, reads_fence: bool) -> Plan:
    """Cruise; move 1.8 m right while an oncoming car ahead is over the centre line, or only
    as far as the fence on the right leaves 0.3 m."""
    w = env.world
    cars, d = _ahead(w, Selector(kind="car"), 40.0)
    shift = 1.8 if bool(np.any((d > 0) & (d < 3.0))) else 0.0
    if shift and reads_fence:
        _, fence = _ahead(w, Selector(kind="fence"), 35.0)
        right = -fence[fence < 0]
        if right.size:
            shift = min(shift, max(float(right.min()) - 1.0 - 0.3 - 0.2, 0.0))
    return plan_along(w, at_speed(CRUISE), lambda ds: np.full_like(ds, -shift))


BLIND_TO_FENCE = Scripted("blind to the fence", lambda env: _make_room(env, reads_fence=False))
READS_THE_FENCE = Scripted("reads the fence", lambda env: _make_room(env, reads_fence=True))
