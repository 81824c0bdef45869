"""Scenario files: a YAML description of a scene, validated on load, built per seed.

A file names a road (one of the scene builders), the ego's route and start, traffic, actors
with their behaviours and triggers, bypass zones, scenario zones and a duration. Wherever a
number is expected, a file may give a random element instead, drawn from the episode's seed:

    12.5                      a number
    {uniform: [100, 140]}     drawn uniformly
    {choice: [1, 2, 4]}       one of these
    site + 6                  a variable from ``vars`` (drawn once per episode), plus or minus a number

Positions along a road are lane-sequence arc lengths ``s`` (metres from the start of the
lane sequence named by ``lane``) and ``lateral`` offsets (metres, left positive). Lanes:
``ego`` (the ego's route), ``ego:K`` (lane K of the ego's direction), ``oncoming`` and
``oncoming:K`` on two-way roads, ``arm:K`` / ``exit:K`` (junction arm K in / out).

Every malformed file raises ``ScenarioError`` naming the file, the field path and the reason:
unknown keys, wrong types, out-of-range values, unknown lanes or variables, overlapping
spawns. See ``envs/scenarios/*.yaml`` for the families and docs/scenarios.md for the schema.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from plantrl.envs.actors import BACKGROUND_TAG, SCENARIO_FLOW_TAG, Actors, Behaviour, Kind
from plantrl.envs.contact import find_contacts
from plantrl.envs.junction import TURNS, four_way_junction
from plantrl.envs.lanes import LaneTable
from plantrl.envs.rule_actors import (
    add_crossing,
    add_cut_in,
    add_emergency,
    add_spawn,
    add_stop_line,
    add_zone,
)
from plantrl.envs.rules import LightCycle, RuleSpec
from plantrl.envs.scenes import (
    LANE_WIDTH,
    Scene,
    add_car,
    add_ego,
    add_static,
    add_traffic_flow,
    kmh,
    locate,
    one_way_road,
    route_lanes,
    sequence_length,
    two_way_road,
)

SCENARIO_DIR = Path(__file__).parent / "scenarios"
ACTOR_KINDS = {
    "cone": Kind.CONE,
    "warning_sign": Kind.WARNING_SIGN,
    "parked_car": Kind.PARKED_CAR,
    "car": Kind.CAR,
    "pedestrian": Kind.PEDESTRIAN,
    "emergency": Kind.EMERGENCY_CAR,
    "fence": Kind.FENCE,
}
_NUM = r"[0-9]*\.?[0-9]+"
# name, then an optional signed factor (* k), then an optional offset (+ x or - x)
_REF = re.compile(rf"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\*\s*(-?{_NUM}))?\s*(?:([+-])\s*({_NUM}))?\s*$")


class ScenarioError(ValueError):
    """A scenario file is malformed. The message is ``FILE: field.path: reason``."""

    def __init__(self, source: str, path: str, reason: str) -> None:
        super().__init__(f"{source}: {path}: {reason}")
        self.source, self.path, self.reason = source, path, reason

    def __reduce__(self):  # a worker's error reaches the parent (the default pickles the message)
        return type(self), (self.source, self.path, self.reason)


# ---------------------------------------------------------------------------- values
@dataclass(frozen=True)
class Value:
    """A number, a random draw, or a reference to a variable (times a scale, plus an
    offset: ``lim * 0.4 + 2``)."""

    kind: str  # "const", "uniform", "choice", "ref"
    args: tuple

    def draw(self, rng: np.random.Generator, variables: dict[str, float]) -> float:
        if self.kind == "const":
            return float(self.args[0])
        if self.kind == "uniform":
            return float(rng.uniform(self.args[0], self.args[1]))
        if self.kind == "choice":
            return float(self.args[int(rng.integers(len(self.args)))])
        name, scale, offset = self.args
        return variables[name] * scale + offset

    def bounds(self, variables: dict[str, tuple[float, float]]) -> tuple[float, float]:
        """The smallest and largest value this can take."""
        if self.kind == "const":
            return float(self.args[0]), float(self.args[0])
        if self.kind == "uniform":
            return float(self.args[0]), float(self.args[1])
        if self.kind == "choice":
            return float(min(self.args)), float(max(self.args))
        lo, hi = variables[self.args[0]]
        _, scale, offset = self.args
        a, b = lo * scale + offset, hi * scale + offset
        return min(a, b), max(a, b)


class _Reader:
    """Typed access to a parsed YAML mapping with errors that name the field path."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.variables: dict[str, tuple[float, float]] = {}

    def fail(self, path: str, reason: str) -> ScenarioError:
        return ScenarioError(self.source, path, reason)

    def mapping(self, d: Any, path: str, keys: set[str], required: set[str] = frozenset()) -> dict:  # type: ignore[assignment]
        if not isinstance(d, dict):
            raise self.fail(path, f"expected a mapping, got {type(d).__name__}")
        for k in d:
            if not isinstance(k, str):
                raise self.fail(path, f"keys must be strings, got {k!r}")
        unknown = sorted(set(d) - keys)
        if unknown:
            raise self.fail(
                f"{path}.{unknown[0]}" if path else unknown[0], f"unknown key; known: {sorted(keys)}"
            )
        missing = sorted(required - set(d))
        if missing:
            raise self.fail(f"{path}.{missing[0]}" if path else missing[0], "required key is missing")
        return d

    def text(
        self, d: dict, key: str, path: str, default: str | None = None, options: tuple[str, ...] = ()
    ) -> str:
        value = d.get(key, default)
        where = f"{path}.{key}" if path else key
        if not isinstance(value, str):
            raise self.fail(where, f"expected a string, got {value!r}")
        if options and value not in options:
            raise self.fail(where, f"must be one of {list(options)}, got {value!r}")
        return value

    def integer(self, d: dict, key: str, path: str, default: int, lo: int, hi: int) -> int:
        value = d.get(key, default)
        where = f"{path}.{key}" if path else key
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(where, f"expected an integer, got {value!r}")
        if not lo <= value <= hi:
            raise self.fail(where, f"out of range [{lo}, {hi}]: {value}")
        return value

    def number(self, d: dict, key: str, path: str, default: float | None, lo: float, hi: float) -> float:
        value = d.get(key, default)
        where = f"{path}.{key}" if path else key
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        if not lo <= value <= hi:
            raise self.fail(where, f"out of range [{lo}, {hi}]: {value}")
        return float(value)

    def value(self, d: dict, key: str, path: str, default: Any, lo: float, hi: float) -> Value:
        raw = d.get(key, default)
        where = f"{path}.{key}" if path else key
        if raw is None:
            raise self.fail(where, "required value is missing")
        v = self._value(raw, where)
        low, high = v.bounds(self.variables)
        if low < lo or high > hi:
            raise self.fail(where, f"out of range [{lo}, {hi}]: can take {low:g} .. {high:g}")
        return v

    def _value(self, raw: Any, where: str) -> Value:
        if isinstance(raw, bool):
            raise self.fail(where, f"expected a number, a random draw or a variable, got {raw!r}")
        if isinstance(raw, int | float):
            if not np.isfinite(raw):
                raise self.fail(where, f"expected a finite number, got {raw!r}")
            return Value("const", (float(raw),))
        if isinstance(raw, str):
            m = _REF.match(raw)
            if not m:
                raise self.fail(
                    where, f"expected 'name', 'name + x', 'name - x' or 'name * k + x', got {raw!r}"
                )
            name = m.group(1)
            if name not in self.variables:
                raise self.fail(where, f"unknown variable {name!r}; defined: {sorted(self.variables)}")
            scale = float(m.group(2)) if m.group(2) else 1.0
            offset = float(m.group(4)) * (-1 if m.group(3) == "-" else 1) if m.group(3) else 0.0
            return Value("ref", (name, scale, offset))
        if isinstance(raw, dict) and len(raw) == 1:
            ((kind, args),) = raw.items()
            if kind == "uniform":
                if (
                    not isinstance(args, list)
                    or len(args) != 2
                    or not all(
                        isinstance(a, int | float) and not isinstance(a, bool) and np.isfinite(a)
                        for a in args
                    )
                    or args[0] > args[1]
                ):
                    raise self.fail(
                        f"{where}.uniform", f"expected [low, high] with low <= high, got {args!r}"
                    )
                return Value("uniform", (float(args[0]), float(args[1])))
            if kind == "choice":
                if (
                    not isinstance(args, list)
                    or not args
                    or not all(
                        isinstance(a, int | float) and not isinstance(a, bool) and np.isfinite(a)
                        for a in args
                    )
                ):
                    raise self.fail(f"{where}.choice", f"expected a non-empty list of numbers, got {args!r}")
                return Value("choice", tuple(float(a) for a in args))
        raise self.fail(
            where, f"expected a number, {{uniform: [a, b]}}, {{choice: [...]}} or a variable, got {raw!r}"
        )


# ---------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class ActorSpec:
    kind: str
    lane: str
    s: Value
    lateral: Value
    yaw_deg: Value
    speed: Value
    target_speed: Value | None
    length: Value | None
    width: Value | None
    count: int
    spacing: Value
    zigzag: Value
    to: Value | None
    behaviour: str
    trigger_m: Value
    cross_m: Value
    tag: str
    path: str  # field path in the file, for build-time errors
    present: Value | None = None  # built when the drawn value is >= 0.5; None: always


@dataclass(frozen=True)
class ScenarioSpec:
    source: str
    name: str
    family: str
    description: str
    duration_s: float
    speed_limit_kmh: Value
    road: dict[str, Any]
    route: dict[str, Any]
    ego: dict[str, Value]
    variables: dict[str, Value]
    traffic: dict[str, Any]
    actors: tuple[ActorSpec, ...]
    bypass: tuple[tuple[Value, Value], ...]
    zones: tuple[tuple[Value, Value, float, str], ...]
    light_cycle: LightCycle = field(default_factory=LightCycle)


TOP_KEYS = {
    "name",
    "family",
    "description",
    "duration_s",
    "speed_limit_kmh",
    "road",
    "route",
    "ego",
    "vars",
    "traffic",
    "actors",
    "bypass",
    "zones",
    "lights",
}
ROAD_KEYS = {"type", "lanes", "segments", "control", "arm_length"}
ACTOR_KEYS = {
    "kind",
    "lane",
    "s",
    "lateral",
    "yaw_deg",
    "speed",
    "target_speed",
    "length",
    "width",
    "count",
    "spacing",
    "zigzag",
    "to",
    "behaviour",
    "trigger_m",
    "cross_m",
    "tag",
    "present",
}
FLOW_KEYS = {"density", "speed_factor", "keep_clear_from", "keep_clear_to", "invading"}
# a traffic block's role (CARLA's role_name) and the tag its cars carry
TRAFFIC_TAG = {"background": BACKGROUND_TAG, "scenario": SCENARIO_FLOW_TAG}
TRAFFIC_ROLES = tuple(TRAFFIC_TAG)


def load(path: str | Path) -> ScenarioSpec:
    """Read and validate a scenario file (a path, or the name of a packaged family)."""
    p = resolve_path(path)
    source = str(p)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError(source, "(file)", f"cannot read: {exc.strerror or exc}") from None
    return parse(text, source)


def resolve_path(path: str | Path) -> Path:
    """A file path as given, or a packaged scenario by file stem (``parking_cut_in``) or by
    family name (``ParkingCutIn``)."""
    p = Path(path)
    if p.exists() or p.suffix in (".yaml", ".yml"):
        return p
    packaged = SCENARIO_DIR / f"{path}.yaml"
    if packaged.exists():
        return packaged
    for candidate in sorted(SCENARIO_DIR.glob("*.yaml")):
        head = yaml.safe_load(candidate.read_text())
        if isinstance(head, dict) and head.get("family") == str(path):
            return candidate
    return p


def parse(text: str, source: str = "<string>") -> ScenarioSpec:
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(source, "(file)", f"not valid YAML: {str(exc).splitlines()[0]}") from None
    rd = _Reader(source)
    top = rd.mapping(raw, "", TOP_KEYS, {"name", "family", "road"})
    name = rd.text(top, "name", "")
    family = rd.text(top, "family", "")
    description = rd.text(top, "description", "", default="")
    duration = rd.number(top, "duration_s", "", 40.0, 1.0, 1800.0)
    road = _parse_road(rd, top["road"])
    route = _parse_route(rd, top.get("route", {}), road)
    variables: dict[str, Value] = {}
    raw_vars = top.get("vars", {})
    raw_vars = rd.mapping(raw_vars, "vars", set(raw_vars) if isinstance(raw_vars, dict) else set())
    for key in raw_vars:
        if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", key):
            raise rd.fail(f"vars.{key}", "variable names are letters, digits and _")
        variables[key] = rd.value(raw_vars, key, "vars", None, -1e5, 1e5)
        rd.variables[key] = variables[key].bounds(rd.variables)
    limit = rd.value(top, "speed_limit_kmh", "", 50.0, 10.0, 130.0)
    ego_raw = rd.mapping(top.get("ego", {}), "ego", {"s", "lateral", "yaw_deg", "speed"})
    ego = {
        "s": rd.value(ego_raw, "s", "ego", 10.0, 0.0, 1e4),
        "lateral": rd.value(ego_raw, "lateral", "ego", 0.0, -10.0, 10.0),
        "yaw_deg": rd.value(ego_raw, "yaw_deg", "ego", 0.0, -180.0, 180.0),
        "speed": rd.value(ego_raw, "speed", "ego", 0.0, 0.0, 40.0),
    }
    traffic = _parse_traffic(rd, top.get("traffic", {}), road)
    actors_raw = top.get("actors", [])
    if not isinstance(actors_raw, list):
        raise rd.fail("actors", f"expected a list, got {type(actors_raw).__name__}")
    actors = tuple(_parse_actor(rd, a, f"actors[{i}]", road) for i, a in enumerate(actors_raw))
    bypass = []
    bypass_raw = top.get("bypass", [])
    if not isinstance(bypass_raw, list):
        raise rd.fail("bypass", "expected a list of {from, to}")
    for i, b in enumerate(bypass_raw):
        m = rd.mapping(b, f"bypass[{i}]", {"from", "to"}, {"from", "to"})
        bypass.append(
            (
                rd.value(m, "from", f"bypass[{i}]", None, 0, 1e4),
                rd.value(m, "to", f"bypass[{i}]", None, 0, 1e4),
            )
        )
    zones = []
    zones_raw = top.get("zones", [])
    if not isinstance(zones_raw, list):
        raise rd.fail("zones", "expected a list of {from, to, timeout_s}")
    for i, z in enumerate(zones_raw):
        m = rd.mapping(z, f"zones[{i}]", {"from", "to", "timeout_s", "name"}, {"from", "to", "timeout_s"})
        zones.append(
            (
                rd.value(m, "from", f"zones[{i}]", None, 0, 1e4),
                rd.value(m, "to", f"zones[{i}]", None, 0, 1e4),
                rd.number(m, "timeout_s", f"zones[{i}]", None, 1.0, 1800.0),
                rd.text(m, "name", f"zones[{i}]", default=family),
            )
        )
    lights_raw = rd.mapping(top.get("lights", {}), "lights", {"green_s", "yellow_s", "all_red_s", "offset_s"})
    cycle = LightCycle(
        green_s=rd.number(lights_raw, "green_s", "lights", 12.0, 1.0, 120.0),
        yellow_s=rd.number(lights_raw, "yellow_s", "lights", 3.0, 0.0, 10.0),
        all_red_s=rd.number(lights_raw, "all_red_s", "lights", 2.0, 0.0, 10.0),
        offset_s=rd.number(lights_raw, "offset_s", "lights", 0.0, 0.0, 600.0),
    )
    return ScenarioSpec(
        source,
        name,
        family,
        description,
        duration,
        limit,
        road,
        route,
        ego,
        variables,
        traffic,
        actors,
        tuple(bypass),
        tuple(zones),
        cycle,
    )


def _parse_road(rd: _Reader, raw: Any) -> dict[str, Any]:
    road = rd.mapping(raw, "road", ROAD_KEYS, {"type"})
    kind = rd.text(road, "type", "road", options=("two_way", "one_way", "junction"))
    out: dict[str, Any] = {"type": kind}
    if kind == "junction":
        for key in ("lanes", "segments"):
            if key in road:
                raise rd.fail(f"road.{key}", "a junction has fixed 1+1-lane arms")
        out["control"] = rd.text(road, "control", "road", default="lights", options=("lights", "stop"))
        out["arm_length"] = rd.number(road, "arm_length", "road", 80.0, 30.0, 500.0)
        return out
    if "control" in road or "arm_length" in road:
        raise rd.fail("road.control" if "control" in road else "road.arm_length", "only a junction has this")
    out["lanes"] = rd.integer(
        road, "lanes", "road", 1 if kind == "two_way" else 3, 1, 2 if kind == "two_way" else 6
    )
    segs_raw = road.get("segments", [["straight", 250]])
    if not isinstance(segs_raw, list) or not segs_raw:
        raise rd.fail(
            "road.segments", "expected a non-empty list of [straight, length] or [arc, radius, degrees]"
        )
    segs: list[tuple] = []
    for i, seg in enumerate(segs_raw):
        where = f"road.segments[{i}]"
        if not isinstance(seg, list) or not seg or seg[0] not in ("straight", "arc"):
            raise rd.fail(where, f"expected [straight, length] or [arc, radius, degrees], got {seg!r}")
        nums = seg[1:]
        if not all(isinstance(x, int | float) and not isinstance(x, bool) and np.isfinite(x) for x in nums):
            raise rd.fail(where, f"segment values must be finite numbers, got {seg!r}")
        if seg[0] == "straight":
            if len(nums) != 1 or not 1.0 <= nums[0] <= 5000.0:
                raise rd.fail(where, f"[straight, length] needs 1 <= length <= 5000, got {seg!r}")
            segs.append(("straight", float(nums[0])))
        else:
            if len(nums) != 2 or not (3 * LANE_WIDTH < nums[0] <= 2000.0 and 0 < abs(nums[1]) <= 180.0):
                raise rd.fail(
                    where,
                    f"[arc, radius, degrees] needs 12 < radius <= 2000 and 0 < |degrees| <= 180, got {seg!r}",
                )
            segs.append(("arc", float(nums[0]), float(np.radians(nums[1]))))
    out["segments"] = segs
    return out


def _parse_route(rd: _Reader, raw: Any, road: dict) -> dict[str, Any]:
    route = rd.mapping(raw, "route", {"lane", "turn", "end_s"})
    if road["type"] == "junction":
        if "lane" in route:
            raise rd.fail("route.lane", "a junction route starts on arm 3's only lane")
        return {
            "turn": rd.text(
                route, "turn", "route", default="straight", options=("straight", "left", "right")
            ),
            "end_s": None,
        }
    if "turn" in route:
        raise rd.fail("route.turn", "only a junction route turns")
    out: dict[str, Any] = {"lane": rd.integer(route, "lane", "route", 0, 0, road["lanes"] - 1), "end_s": None}
    if "end_s" in route:
        out["end_s"] = rd.number(route, "end_s", "route", None, 1.0, 1e4)
    return out


def _parse_traffic(rd: _Reader, raw: Any, road: dict) -> dict[str, Any]:
    allowed = {
        "two_way": {"oncoming", "ahead", "role"},
        "one_way": {"lanes", "role"},
        "junction": {"spawn_per_minute", "queue", "role"},
    }
    traffic = rd.mapping(raw, "traffic", allowed[road["type"]])
    out: dict[str, Any] = {}
    if "role" in traffic:
        out["role"] = rd.text(traffic, "role", "traffic", options=TRAFFIC_ROLES)
    for key in ("oncoming", "ahead", "lanes"):
        if key in traffic:
            m = rd.mapping(traffic[key], f"traffic.{key}", FLOW_KEYS)
            where = f"traffic.{key}"
            out[key] = {
                "density": rd.value(m, "density", where, 1.0, 0.0, 20.0),
                "speed_factor": rd.value(m, "speed_factor", where, 0.7, 0.0, 1.5),
                "keep_clear": (
                    rd.value(m, "keep_clear_from", where, -1.0, -1.0, 1e4),
                    rd.value(m, "keep_clear_to", where, -1.0, -1.0, 1e4),
                ),
                "invading": rd.value(m, "invading", where, 0.0, 0.0, 3.0),
            }
    if "spawn_per_minute" in traffic:
        out["spawn_per_minute"] = rd.value(traffic, "spawn_per_minute", "traffic", None, 0.0, 60.0)
    if "queue" in traffic:
        out["queue"] = rd.value(traffic, "queue", "traffic", None, 0.0, 10.0)
    return out


def _parse_actor(rd: _Reader, raw: Any, path: str, road: dict) -> ActorSpec:
    a = rd.mapping(raw, path, ACTOR_KEYS, {"kind", "s"})
    kind = rd.text(a, "kind", path, options=tuple(ACTOR_KINDS))
    lane = rd.text(a, "lane", path, default="ego")
    _check_lane_name(rd, lane, f"{path}.lane", road)
    behaviour = rd.text(
        a,
        "behaviour",
        path,
        default="cut_in" if "trigger_m" in a and kind == "parked_car" else "static",
        options=("static", "cut_in", "idm", "crossing"),
    )
    expected = {"pedestrian": "crossing", "car": "idm", "emergency": "idm"}.get(kind)
    if kind in ("pedestrian", "car", "emergency"):
        if "behaviour" in a and behaviour != expected:
            raise rd.fail(f"{path}.behaviour", f"a {kind} is '{expected}', got {behaviour!r}")
        behaviour = expected or behaviour
    elif behaviour not in ("static", "cut_in") or (behaviour == "cut_in" and kind != "parked_car"):
        raise rd.fail(
            f"{path}.behaviour",
            f"a {kind} can be 'static'" + (" or 'cut_in'" if kind == "parked_car" else ""),
        )
    opt = {k: (rd.value(a, k, path, None, 0.3, 30.0) if k in a else None) for k in ("length", "width")}
    return ActorSpec(
        kind=kind,
        lane=lane,
        s=rd.value(a, "s", path, None, -50.0, 1e4),
        lateral=rd.value(a, "lateral", path, 0.0, -15.0, 15.0),
        yaw_deg=rd.value(a, "yaw_deg", path, 0.0, -180.0, 180.0),
        speed=rd.value(a, "speed", path, 0.0, 0.0, 40.0),
        target_speed=rd.value(a, "target_speed", path, None, 0.0, 45.0) if "target_speed" in a else None,
        length=opt["length"],
        width=opt["width"],
        count=rd.integer(a, "count", path, 1, 1, 500),
        spacing=rd.value(a, "spacing", path, 2.0, 0.1, 100.0),
        zigzag=rd.value(a, "zigzag", path, 0.0, 0.0, 3.0),
        to=rd.value(a, "to", path, None, 0.0, 1e4) if "to" in a else None,
        behaviour=behaviour,
        trigger_m=rd.value(a, "trigger_m", path, 25.0, 0.0, 300.0),
        cross_m=rd.value(a, "cross_m", path, 10.0, 1.0, 40.0),
        tag=rd.text(a, "tag", path, default=kind),
        path=path,
        present=rd.value(a, "present", path, None, 0.0, 1.0) if "present" in a else None,
    )


def _check_lane_name(rd: _Reader, lane: str, where: str, road: dict) -> None:
    name, _, index = lane.partition(":")
    if road["type"] == "junction":
        ok = name in ("arm", "exit") and index.isdigit() and int(index) < 4 or lane == "ego"
    else:
        names = ("ego", "oncoming") if road["type"] == "two_way" else ("ego",)
        ok = name in names and (not index or (index.isdigit() and int(index) < road["lanes"]))
    if not ok:
        raise rd.fail(where, f"unknown lane {lane!r}")


# ---------------------------------------------------------------------------- build
def build(spec: ScenarioSpec, rng: np.random.Generator) -> Scene:
    """The scene of one episode: every random element drawn from ``rng``."""
    variables: dict[str, float] = {}
    for key, value in spec.variables.items():
        variables[key] = value.draw(rng, variables)

    def draw(v: Value) -> float:
        return v.draw(rng, variables)

    # drawn after the variables, so files with a fixed limit draw exactly as before
    limit = kmh(draw(spec.speed_limit_kmh))
    road = spec.road
    rules = RuleSpec(cycle=spec.light_cycle)
    actors = Actors()
    if road["type"] == "junction":
        net, inbound, connectors = four_way_junction(road["arm_length"], speed_limit=limit)
        rules.junction_connectors = connectors
        table = LaneTable.from_network(net)
        exit_arm = (3 + TURNS[spec.route["turn"]]) % 4
        route = route_lanes(net, "a3", f"b{exit_arm}", 0)
        lanes = {
            "ego": route,
            **{f"arm:{k}": [inbound[k]] for k in range(4)},
            **{f"exit:{k}": [(f"x{k}", f"b{k}", 0)] for k in range(4)},
        }
    else:
        if road["type"] == "two_way":
            net, fwd, onc = two_way_road(road["segments"], road["lanes"], limit)
        else:
            net, fwd = one_way_road(road["segments"], road["lanes"], limit)
            onc = []
        table = LaneTable.from_network(net)
        route = route_lanes(net, fwd[0], fwd[-1], spec.route["lane"])
        lanes = {"ego": route}
        for k in range(road["lanes"]):
            lanes[f"ego:{k}"] = route_lanes(net, fwd[0], fwd[-1], k)
            if onc:
                lanes[f"oncoming:{k}"] = route_lanes(net, onc[0], onc[-1], k)
        if onc:
            lanes["oncoming"] = lanes["oncoming:0"]
    ego_s = draw(spec.ego["s"])
    ego_lane, ego_local = _locate_checked(spec, table, lanes["ego"], ego_s, "ego.s")
    add_ego(
        actors,
        table,
        ego_lane,
        ego_local,
        speed=draw(spec.ego["speed"]),
        lateral=draw(spec.ego["lateral"]),
        yaw=float(np.radians(draw(spec.ego["yaw_deg"]))),
    )
    for a in spec.actors:
        _build_actor(spec, a, table, lanes, actors, rules, draw)
    if road["type"] == "junction":
        arms = [lanes[f"arm:{k}"][0] for k in range(4)]
        control = "light" if road["control"] == "lights" else "stop"
        per_minute = draw(spec.traffic["spawn_per_minute"]) if "spawn_per_minute" in spec.traffic else 10.0
        queue = draw(spec.traffic["queue"]) if "queue" in spec.traffic else 1.5
        tag = _traffic_tag(spec)
        for k, lane in enumerate(arms):
            add_stop_line(actors, table, rules, lane, kind=control, group=k % 2)
            if k != 3:  # the ego's arm gets no traffic
                add_traffic_flow(
                    actors, table, [lane], rng, queue, 0.7 * limit, (0.0, road["arm_length"] - 15.0), tag=tag
                )
                add_spawn(rules, lane, per_minute, 0.7 * limit, tag=tag)
    _build_traffic(spec, table, lanes, actors, rng, draw, limit, ego_s)
    _check_overlaps(spec, actors)
    # the episode's route runs from the ego's lane (to ``end_s`` if given); scene positions
    # (bypass, zones) are in its lane-sequence coordinates, so shift them by what is cut off
    first = route.index(ego_lane)
    cut = sequence_length(table, route[:first])
    end_local = None
    if spec.route["end_s"] is not None:
        end_lane, end_local = _locate_checked(spec, table, route, spec.route["end_s"], "route.end_s")
        route = route[: route.index(end_lane) + 1]
        if end_lane == ego_lane and end_local <= ego_local:
            raise ScenarioError(
                spec.source, "route.end_s", f"the route ends behind the ego ({spec.route['end_s']:g} m)"
            )
    route = route[first:]
    bypass = [(draw(a) - cut, draw(b) - cut) for a, b in spec.bypass]
    for s0, s1, timeout, name in spec.zones:
        lo, hi = draw(s0) - cut, draw(s1) - cut
        if hi <= lo:
            raise ScenarioError(spec.source, "zones", f"a zone must end after it starts ({lo:g} .. {hi:g})")
        add_zone(rules, lo, hi, timeout, name)
    return Scene(
        net, actors, route, ego_local, end_local, spec.duration_s, bypass, name=spec.name, rules=rules
    )


def _locate_checked(spec: ScenarioSpec, table: LaneTable, lanes: list, s: float, where: str):
    total = sequence_length(table, lanes)
    if not -5.0 <= s <= total:
        raise ScenarioError(
            spec.source, where, f"s = {s:.1f} m is off its lane sequence (0 .. {total:.1f} m)"
        )
    return locate(table, lanes, s)


def _traffic_tag(spec: ScenarioSpec) -> str:
    return TRAFFIC_TAG[spec.traffic.get("role", "background")]


def _build_traffic(spec, table, lanes, actors, rng, draw, limit, ego_s: float) -> None:
    for key, flow in spec.traffic.items():
        if key not in ("oncoming", "ahead", "lanes"):
            continue
        density, factor = draw(flow["density"]), draw(flow["speed_factor"])
        clear0, clear1 = draw(flow["keep_clear"][0]), draw(flow["keep_clear"][1])
        windows = [(clear0, clear1)] if clear1 > clear0 >= 0 else []
        if key == "oncoming":
            names = [n for n in lanes if n.startswith("oncoming:")]
        else:  # the ego's direction: leave room around the ego
            names = [n for n in lanes if n.startswith("ego:")] if key == "lanes" else ["ego"]
            windows.append((ego_s - 15.0, ego_s + 25.0))
        invading = draw(flow["invading"])
        tag = _traffic_tag(spec)
        for name in names:
            start = len(actors)
            add_traffic_flow(
                actors,
                table,
                lanes[name],
                rng,
                density,
                factor * limit,
                (0.0, 1e9),
                keep_clear=windows,
                tag=tag,
            )
            if invading:
                actors.lat_offset[start:] = invading  # left of their lane: over the centre line
                actors.checks_path[start:] = True


def _build_actor(spec, a: ActorSpec, table, lanes, actors: Actors, rules: RuleSpec, draw) -> None:
    # drawn first and only where given, so files without ``present`` draw exactly as before
    if a.present is not None and draw(a.present) < 0.5:
        return
    seq = lanes[a.lane] if a.lane in lanes else lanes["ego"]
    s0 = draw(a.s)
    count = a.count
    spacing = draw(a.spacing)
    if a.to is not None:
        end = draw(a.to)
        if end <= s0:
            raise ScenarioError(spec.source, f"{a.path}.to", f"must be beyond s ({end:g} <= {s0:g})")
        count = max(1, int((end - s0) // spacing))
    zig = draw(a.zigzag)
    lateral = draw(a.lateral)
    yaw = float(np.radians(draw(a.yaw_deg)))
    length = draw(a.length) if a.length is not None else None
    width = draw(a.width) if a.width is not None else None
    for k in range(count):
        s = s0 + k * spacing
        lane, s_local = _locate_checked(spec, table, seq, s, f"{a.path}.s")
        lat = lateral + (zig if k % 2 else -zig)
        kind = ACTOR_KINDS[a.kind]
        if a.kind == "pedestrian":
            row = add_crossing(
                actors,
                table,
                rules,
                lane,
                s_local,
                cross_m=draw(a.cross_m),
                speed=max(draw(a.speed), 0.5),
                trigger_m=draw(a.trigger_m),
                from_right=lateral <= 0,
            )
        elif a.behaviour == "cut_in":
            row = add_cut_in(
                actors,
                table,
                rules,
                lane,
                s_local,
                trigger_m=draw(a.trigger_m),
                speed=max(draw(a.speed), 3.0),
                lateral=lat,
            )
        elif a.kind == "emergency":
            limit = float(table.speed_limit[table.position_of[lane]])
            target = draw(a.target_speed) if a.target_speed is not None else 1.4 * limit
            straight_on = None
            if a.lane.startswith("arm:"):  # through the junction, straight on
                arm = int(a.lane.split(":")[1])
                straight_on = (f"i{arm}", f"x{(arm + 2) % 4}", 0)
            row = add_emergency(
                actors, table, lane, s_local, speed=draw(a.speed), target_speed=target, next_lane=straight_on
            )
        elif a.kind == "car":
            target = draw(a.target_speed) if a.target_speed is not None else draw(a.speed)
            row = add_car(
                actors, table, lane, s_local, draw(a.speed), target_speed=target, lane_change=False, tag=a.tag
            )
            actors.lat_offset[row] = lat
        else:  # statics take their size and tag directly
            add_static(
                actors,
                table,
                kind,
                lane,
                s_local,
                lateral=lat,
                yaw=yaw,
                length=length,
                width=width,
                tag=a.tag,
            )
            continue
        actors.tag[row] = a.tag
        if length is not None:
            actors.length[row] = length
        if width is not None:
            actors.width[row] = width


def _check_overlaps(spec: ScenarioSpec, actors: Actors) -> None:
    """Bodies must not overlap at spawn (fence segments and cones may touch each other)."""
    solid = np.flatnonzero(actors.solid)
    if solid.size < 2:
        return
    ii, jj = np.triu_indices(solid.size, k=1)
    pairs = (solid[ii], solid[jj])
    found = find_contacts(actors.position, actors.heading, actors.length, actors.width, pairs)
    for i, j, depth in zip(found.a, found.b, found.depth, strict=True):
        if depth < 0.05:
            continue
        ki, kj = Kind(int(actors.kind[i])), Kind(int(actors.kind[j]))
        if ki == kj and ki in (Kind.FENCE, Kind.CONE):
            continue
        both_traffic = actors.behaviour[i] == Behaviour.IDM and actors.behaviour[j] == Behaviour.IDM
        if both_traffic:
            continue  # flows space their own cars; an overlap there is the flow's business
        raise ScenarioError(
            spec.source,
            "actors",
            f"overlapping spawn: {actors.tag[i]!r} ({ki.name.lower()}) and {actors.tag[j]!r} "
            f"({kj.name.lower()}) overlap by {depth:.2f} m",
        )


def list_families() -> list[tuple[str, Path]]:
    """(family name, file) of every packaged scenario file."""
    out = []
    for p in sorted(SCENARIO_DIR.glob("*.yaml")):
        spec = load(p)
        out.append((spec.family, p))
    return out
