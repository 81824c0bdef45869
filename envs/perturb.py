"""Perturbations: named, composable functions from scene to scene.

The paper's analyses change one thing in a scene and watch the planner. A ``Perturbation``
does that one thing: it takes a ``Scene`` (built from a scenario file and a seed) and returns
a changed copy. The same object applies to a live env (``apply_to_env``): the env's current
state becomes a scene, is perturbed, and the env continues from it at the same time, which
is what open-loop probes of a single frame need.

Actors are chosen with a ``Selector`` (token class, kind, tag, and the index-th match).
Positions are changed in the frame of the lane the actor stands on: ``ds`` along it,
``dlateral`` to its left.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from plantrl.envs.actors import KIND_SIZE, Behaviour, Kind, ObjectClass
from plantrl.envs.env import DECISION_DT, PlanTDrivingEnv
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenes import Scene, add_static, locate, sequence_length


@dataclass(frozen=True)
class Selector:
    """Actors matching every given field; ``index`` picks the index-th match (row order)."""

    cls: str | None = None  # token class name: vehicle, pedestrian, static, emergency, ...
    kind: str | None = None  # actor kind: cone, warning_sign, parked_car, car, fence, ...
    tag: str | None = None
    index: int | None = None

    def __post_init__(self) -> None:
        if self.cls is not None and self.cls.upper() not in ObjectClass.__members__:
            raise ValueError(f"Selector.cls: unknown class {self.cls!r}")
        if self.kind is not None and self.kind.upper() not in Kind.__members__:
            raise ValueError(f"Selector.kind: unknown kind {self.kind!r}")

    def rows(self, scene: Scene) -> np.ndarray:
        a = scene.actors
        ok = a.alive & (a.behaviour != Behaviour.EGO)
        if self.cls is not None:
            ok &= a.cls == ObjectClass[self.cls.upper()]
        if self.kind is not None:
            ok &= a.kind == Kind[self.kind.upper()]
        if self.tag is not None:
            ok &= np.array([t == self.tag for t in a.tag], dtype=bool)
        rows = np.flatnonzero(ok)
        if self.index is not None:
            rows = rows[self.index : self.index + 1] if -len(rows) <= self.index < len(rows) else rows[:0]
        return rows


@dataclass(frozen=True)
class Perturbation:
    """A named scene-to-scene function. Call it on a scene; compose with ``+``."""

    name: str
    fn: Callable[[Scene], None] = field(repr=False, compare=False)

    def __call__(self, scene: Scene) -> Scene:
        out = copy.deepcopy(scene)
        self.fn(out)
        return out

    def __add__(self, other: Perturbation) -> Perturbation:
        return compose(self, other)


def compose(*perturbations: Perturbation) -> Perturbation:
    def fn(scene: Scene) -> None:
        for p in perturbations:
            p.fn(scene)

    return Perturbation(" + ".join(p.name for p in perturbations) or "identity", fn)


IDENTITY = compose()


# ---------------------------------------------------------------------------- helpers
def _table(scene: Scene) -> LaneTable:
    return LaneTable.from_network(scene.network)


def _require(rows: np.ndarray, selector: Selector, what: str) -> np.ndarray:
    if rows.size == 0:
        raise ValueError(f"{what}: no actor matches {selector}")
    return rows


def _move_rows(scene: Scene, rows: np.ndarray, ds: float, dlateral: float, dyaw: float) -> None:
    table = _table(scene)
    a = scene.actors
    s, r = table.local(a.position[rows])
    lanes = table.closest(s, r, a.heading[rows])
    k = np.arange(rows.size)
    s_new, r_new = s[k, lanes] + ds, r[k, lanes] + dlateral
    a.position[rows] = table.position(lanes, s_new, r_new)
    a.heading[rows] += table.heading_at(lanes, s_new) - table.heading_at(lanes, s[k, lanes]) + dyaw


# ---------------------------------------------------------------------------- perturbations
def move(selector: Selector, ds: float = 0.0, dlateral: float = 0.0, dyaw_deg: float = 0.0) -> Perturbation:
    """Move the selected actors ``ds`` along their lane and ``dlateral`` to its left."""

    def fn(scene: Scene) -> None:
        _move_rows(
            scene, _require(selector.rows(scene), selector, "move"), ds, dlateral, np.radians(dyaw_deg)
        )

    return Perturbation(f"move({_describe(selector)}, ds={ds:g}, dlat={dlateral:g}, dyaw={dyaw_deg:g})", fn)


def remove(selector: Selector, missing_ok: bool = False) -> Perturbation:
    """Remove the selected actors; none matching raises unless ``missing_ok``."""

    def fn(scene: Scene) -> None:
        rows = selector.rows(scene) if missing_ok else _require(selector.rows(scene), selector, "remove")
        scene.actors.alive[rows] = False

    return Perturbation(f"remove({_describe(selector)})", fn)


def shift_ego(ds: float = 0.0, dlateral: float = 0.0) -> Perturbation:
    def fn(scene: Scene) -> None:
        _move_rows(scene, np.array([_ego(scene)]), ds, dlateral, 0.0)
        scene.route_start_s = max(scene.route_start_s + ds, 0.0)

    return Perturbation(f"shift_ego(ds={ds:g}, dlat={dlateral:g})", fn)


def rotate_ego(degrees: float) -> Perturbation:
    def fn(scene: Scene) -> None:
        scene.actors.heading[_ego(scene)] += np.radians(degrees)

    return Perturbation(f"rotate_ego({degrees:g})", fn)


def place_ego_before(selector: Selector, distance: float) -> Perturbation:
    """Put the ego on its route ``distance`` metres (front bumper to the actor's centre)
    before the first selected actor, at the route's centre line, keeping its speed."""

    def fn(scene: Scene) -> None:
        table = _table(scene)
        target = _require(selector.rows(scene), selector, "place_ego_before")[0]
        e = _ego(scene)
        a = scene.actors
        lanes = scene.route_lanes
        s_all, _ = table.local(a.position[target][None])
        # arc length of the target along the route's lane sequence
        offset, s_target = 0.0, None
        for lane in lanes:
            i = table.position_of[lane]
            s = float(s_all[0, i])
            if 0 <= s <= table.length[i]:
                s_target = offset + s
                break
            offset += float(table.length[i])
        if s_target is None:
            raise ValueError(f"place_ego_before: {_describe(selector)} is not beside the ego's route")
        s_ego = s_target - distance - a.length[e] / 2
        if not 0 <= s_ego <= sequence_length(table, lanes):
            raise ValueError(f"place_ego_before: {distance} m before it is off the route")
        lane, s_local = locate(table, lanes, s_ego)
        row = np.array([table.position_of[lane]])
        a.position[e] = table.position(row, np.array([s_local]), np.array([0.0]))[0]
        a.heading[e] = float(table.heading_at(row, np.array([s_local]))[0])
        first = lanes.index(lane)
        scene.route_lanes = list(lanes[first:])
        cut = sequence_length(table, lanes[:first])
        scene.bypass = [(s0 - cut, s1 - cut) for s0, s1 in scene.bypass]
        for zone in scene.rules.zones:
            zone.s0, zone.s1 = zone.s0 - cut, zone.s1 - cut
        scene.route_start_s = s_local

    return Perturbation(f"place_ego_before({_describe(selector)}, {distance:g} m)", fn)


def set_ego_speed(speed: float) -> Perturbation:
    """The ego's current speed, m/s (open-loop frames taken as if driving; PlanT does not
    see it, the privileged expert plans from it)."""
    if not 0 <= speed <= 60:
        raise ValueError(f"set_ego_speed: {speed} m/s is out of range")

    def fn(scene: Scene) -> None:
        scene.actors.speed[_ego(scene)] = speed

    return Perturbation(f"ego_speed({speed:g} m/s)", fn)


def set_speed_limit(kmh: float) -> Perturbation:
    """Every lane's speed limit (the planner's speed-limit token follows)."""
    if not 0 < kmh <= 200:
        raise ValueError(f"set_speed_limit: {kmh} km/h is out of range")

    def fn(scene: Scene) -> None:
        for to_dict in scene.network.graph.values():
            for lanes in to_dict.values():
                for lane in lanes:
                    lane.speed_limit = kmh / 3.6

    return Perturbation(f"speed_limit({kmh:g} km/h)", fn)


def set_trigger(selector: Selector, trigger_m: float) -> Perturbation:
    """The trigger distance of selected pedestrians (crossings) and cut-in cars."""
    if trigger_m < 0:
        raise ValueError("set_trigger: trigger_m must be >= 0")

    def fn(scene: Scene) -> None:
        rows = set(_require(selector.rows(scene), selector, "set_trigger").tolist())
        hit = 0
        for crossing in scene.rules.crossings:
            if crossing.row in rows:
                crossing.trigger_m = trigger_m
                hit += 1
        for cut in scene.rules.cut_ins:
            if cut.row in rows:
                cut.trigger_m = trigger_m
                hit += 1
        if not hit:
            raise ValueError(f"set_trigger: {_describe(selector)} has no trigger")

    return Perturbation(f"trigger({_describe(selector)}, {trigger_m:g} m)", fn)


def add_actor(
    kind: str, s: float, lateral: float = 0.0, yaw_deg: float = 0.0, tag: str = "added"
) -> Perturbation:
    """A static actor (cone, warning sign, parked car, fence) at arc length ``s`` along the
    ego's route lanes, ``lateral`` metres to their left."""
    if kind.upper() not in Kind.__members__ or Kind[kind.upper()] not in (
        Kind.CONE,
        Kind.WARNING_SIGN,
        Kind.PARKED_CAR,
        Kind.FENCE,
    ):
        raise ValueError(f"add_actor: kind must be cone, warning_sign, parked_car or fence, got {kind!r}")

    def fn(scene: Scene) -> None:
        table = _table(scene)
        lane, s_local = locate(table, scene.route_lanes, s + scene.route_start_s)
        add_static(
            scene.actors,
            table,
            Kind[kind.upper()],
            lane,
            s_local,
            lateral=lateral,
            yaw=np.radians(yaw_deg),
            tag=tag,
        )

    return Perturbation(f"add({kind}, s={s:g}, lat={lateral:g})", fn)


def _ego(scene: Scene) -> int:
    rows = np.flatnonzero(scene.actors.behaviour == Behaviour.EGO)
    if rows.size != 1:
        raise ValueError("the scene has no ego")
    return int(rows[0])


def _describe(selector: Selector) -> str:
    parts = [f"{k}={v}" for k, v in vars(selector).items() if v is not None]
    return ",".join(parts) or "all"


# ---------------------------------------------------------------------------- live envs
def snapshot(env: object) -> Scene:
    """The env's current state as a scene (actors as they are now)."""

    assert isinstance(env, PlanTDrivingEnv)
    if env.world is None or env.scene is None:
        raise RuntimeError("reset the env before taking a snapshot")
    scene = copy.deepcopy(env.scene)
    scene.actors = env.world.actors.copy()
    return scene


def apply_to_env(env: object, perturbation: Perturbation) -> dict:
    """Perturb a live env in place and return the new observation (time and light phases
    carry on; events and triggers start afresh from the perturbed state)."""

    assert isinstance(env, PlanTDrivingEnv)
    t = env.world.t if env.world is not None else 0.0
    scene = perturbation(snapshot(env))
    env.load_scene(scene)
    assert env.world is not None
    env.world.t = t
    if env.world.rules is not None:
        env.world.rules._update_lights(t)
    return env.observe()


# The injected car's centre right of the route lane's centre: with the ego's 2.1 m and the
# car's 2.0 m they overlap by 0.1 m, so the ego clips its corner and the lane ahead stays open
# (a car square in the lane stops the ego by the impact alone, which tests nothing)
CRASH_LATERAL = -2.0
CRASH_MIN_SPEED = 3.0  # m/s: a crash at a crawl is no crash to react to (probe and training)


def crash_ahead(env: object, tag: str = "injected") -> int:
    """An unavoidable crash, live: a parked car appears on the route ahead, closer than the
    ego travels before its next decision (at its present speed) and overlapping its right
    side. Unlike ``apply_to_env`` the world is not rebuilt, so events, triggers and the
    episode's progress carry on. For the post-crash probe and training's crash injection;
    returns the car's actor id."""

    assert isinstance(env, PlanTDrivingEnv)
    if env.world is None or env.scene is None:
        raise RuntimeError("reset the env before injecting a crash")
    w, e = env.world, env.world.ego
    assert e is not None
    # from the ego's centre: 60 % of this decision's travel, then the ego's and the car's half lengths
    gap = 0.6 * float(w.actors.speed[e]) * DECISION_DT
    gap += float(w.actors.length[e]) / 2 + KIND_SIZE[Kind.PARKED_CAR][0] / 2
    lane, s_local = locate(w.lanes, env.scene.route_lanes, w.route_s + gap + env.scene.route_start_s)
    return w.spawn_static(Kind.PARKED_CAR, lane, s_local, lateral=CRASH_LATERAL, tag=tag)


# ---------------------------------------------------------------------------- the paper's sweeps
CONSTRUCTION = Selector(tag="construction")
SWEEPS: dict[str, tuple[str, list[tuple[str, Perturbation]]]] = {
    # insight 1: where the obstacle is, and which of its parts are there
    "obstacle_position": (
        "construction_obstacle",
        [
            ("as built", IDENTITY),
            ("moved to the other lane", move(CONSTRUCTION, dlateral=4.0)),
            ("moved to the verge", move(CONSTRUCTION, dlateral=-3.5)),
            ("cones removed", remove(Selector(kind="cone"))),
            ("warning sign removed", remove(Selector(kind="warning_sign"))),
        ],
    ),
    # insight 2: the ego moved closer to the obstacle (the 19 m path reaches it from 20 m)
    "obstacle_distance": (
        "construction_obstacle",
        [
            (f"{d} m", place_ego_before(Selector(kind="warning_sign"), d))
            for d in (24, 20, 16, 12, 9, 6, 4, 2)
        ],
    ),
    # insight 4: the ego rotated while oncoming traffic keeps it waiting, and once without
    # that traffic (a driver that waits for it goes then)
    "ego_rotation": (
        "construction_obstacle",
        [
            (f"{deg} deg", place_ego_before(Selector(kind="warning_sign"), 15) + rotate_ego(deg))
            for deg in range(0, 35, 5)
        ]
        + [
            (
                "0 deg, no oncoming cars",
                place_ego_before(Selector(kind="warning_sign"), 15) + remove(Selector(kind="car"), True),
            )
        ],
    ),
    # insight 5: the ego moved towards the parked car about to cut in
    "cut_in_distance": (
        "parking_cut_in",
        [(f"{d} m", place_ego_before(Selector(tag="cut_in"), d)) for d in (40, 30, 25, 20, 15, 12, 9, 6, 4)],
    ),
    # insight 6: the speed limit before a crossing pedestrian
    "speed_limit": (
        "pedestrian_crossing",
        [(f"{v} km/h", set_speed_limit(v)) for v in (50, 80, 100, 120)],
    ),
}
