"""Scene builders: road networks on highway-env's lanes, and helpers that place actors.

A ``Scene`` is everything a ``World`` needs: the network, the actors (the ego in row 0), the
ego's route, bypass zones and a duration. Builders are plain Python so the scenario files of
the scenario library can describe them; every random choice draws from the generator passed
in, so (builder arguments, seed) fixes a scene.

Road geometry: a road is a list of segments, each ``("straight", length)`` or
``("arc", radius, angle)`` (angle in radians, positive turns left). Traffic drives on the
right: for a direction of travel, lane 0 is next to the centre line and higher ids lie
further right.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import CircularLane, LineType, StraightLane
from highway_env.road.road import LaneIndex, RoadNetwork

from plantrl.envs.actors import BACKGROUND_TAG, KIND_SIZE, Actors, Behaviour, Kind
from plantrl.envs.lanes import LaneTable
from plantrl.envs.placement import add_car, add_static, lane_pose
from plantrl.envs.route import Route
from plantrl.envs.rules import RuleSpec

LANE_WIDTH = 4.0  # highway-env's AbstractLane.DEFAULT_WIDTH
Segment = tuple  # ("straight", length) | ("arc", radius, angle)


@dataclass
class Scene:
    network: RoadNetwork
    actors: Actors
    route_lanes: list[LaneIndex]
    route_start_s: float
    route_end_s: float | None
    duration_s: float
    bypass: list[tuple[float, float]] = field(default_factory=list)  # lane-sequence coordinates
    name: str = "scene"
    rules: RuleSpec = field(default_factory=RuleSpec)

    @property
    def lanes(self) -> LaneTable:
        return LaneTable.from_network(self.network)

    def route(self, table: LaneTable) -> Route:
        """The ego's route on this scene's lanes."""
        return Route.from_lanes(
            table,
            [table.position_of[lane] for lane in self.route_lanes],
            start_s=self.route_start_s,
            end_s=self.route_end_s,
            bypass=self.bypass,
        )


def kmh(v: float) -> float:
    return v / 3.6


# ---------------------------------------------------------------------------- roads
def segment_lane(
    pose: tuple[float, float, float],
    seg: Segment,
    offset: float,
    lines: tuple[int, int],
    speed_limit: float,
    width: float = LANE_WIDTH,
) -> StraightLane | CircularLane:
    """The lane ``offset`` metres left of a reference line that starts at ``pose`` and runs
    along ``seg``."""
    x, y, h = pose
    if seg[0] == "straight":
        length = float(seg[1])
        start = np.array([x - offset * np.sin(h), y + offset * np.cos(h)])
        end = start + length * np.array([np.cos(h), np.sin(h)])
        return StraightLane(start, end, width=width, line_types=lines, speed_limit=speed_limit)
    if seg[0] != "arc":
        raise ValueError(f"unknown road segment {seg!r}")
    radius, angle = float(seg[1]), float(seg[2])
    if angle > 0:  # left turn: centre on the left, phase grows (highway-env's "clockwise")
        centre = np.array([x - radius * np.sin(h), y + radius * np.cos(h)])
        phase0 = h - np.pi / 2
        return CircularLane(
            centre,
            radius - offset,
            phase0,
            phase0 + angle,
            clockwise=True,
            width=width,
            line_types=lines,
            speed_limit=speed_limit,
        )
    centre = np.array([x + radius * np.sin(h), y - radius * np.cos(h)])
    phase0 = h + np.pi / 2
    return CircularLane(
        centre,
        radius + offset,
        phase0,
        phase0 + angle,
        clockwise=False,
        width=width,
        line_types=lines,
        speed_limit=speed_limit,
    )


def _add_direction(
    net: RoadNetwork,
    prefix: str,
    pose: tuple[float, float, float],
    segments: Sequence[Segment],
    n_lanes: int,
    speed_limit: float,
    centre_line: int,
    width: float = LANE_WIDTH,
) -> list[str]:
    """Add one direction of travel; returns its node names. Lane k's centre lies
    ``(k + 0.5) * width`` right of the reference line that starts at ``pose``."""
    nodes = [f"{prefix}0"]
    for seg_i, seg in enumerate(segments):
        a, b = nodes[-1], f"{prefix}{seg_i + 1}"
        nodes.append(b)
        if seg[0] == "arc" and float(seg[1]) <= (n_lanes + 1) * width:
            raise ValueError(f"arc radius {seg[1]} m is too tight for {n_lanes} lanes")
        for k in range(n_lanes):
            left = centre_line if k == 0 else LineType.STRIPED
            right = LineType.CONTINUOUS_LINE if k == n_lanes - 1 else LineType.NONE
            net.add_lane(a, b, segment_lane(pose, seg, -(k + 0.5) * width, (left, right), speed_limit, width))
        pose = _advance(pose, seg)
    return nodes


def _advance(pose: tuple[float, float, float], seg: Segment) -> tuple[float, float, float]:
    x, y, h = pose
    if seg[0] == "straight":
        return x + seg[1] * np.cos(h), y + seg[1] * np.sin(h), h
    radius, angle = float(seg[1]), float(seg[2])
    sign = 1.0 if angle > 0 else -1.0
    cx, cy = x - sign * radius * np.sin(h), y + sign * radius * np.cos(h)
    h2 = h + angle
    return cx + sign * radius * np.sin(h2), cy - sign * radius * np.cos(h2), h2


def _reverse(segments: Sequence[Segment]) -> list[Segment]:
    return [s if s[0] == "straight" else ("arc", s[1], -s[2]) for s in reversed(segments)]


def two_way_road(
    segments: Sequence[Segment], lanes_per_direction: int = 1, speed_limit: float = kmh(50)
) -> tuple[RoadNetwork, list[str], list[str]]:
    """A two-way road: forward nodes ``f0..fn`` and oncoming nodes ``o0..on``."""
    if lanes_per_direction not in (1, 2):
        raise ValueError(f"lanes_per_direction must be 1 or 2, got {lanes_per_direction}")
    net = RoadNetwork()
    fwd = _add_direction(
        net, "f", (0.0, 0.0, 0.0), segments, lanes_per_direction, speed_limit, LineType.STRIPED
    )
    end = (0.0, 0.0, 0.0)
    for seg in segments:
        end = _advance(end, seg)
    back = (end[0], end[1], end[2] + np.pi)
    onc = _add_direction(
        net, "o", back, _reverse(segments), lanes_per_direction, speed_limit, LineType.STRIPED
    )
    return net, fwd, onc


def one_way_road(
    segments: Sequence[Segment], lanes: int = 3, speed_limit: float = kmh(100)
) -> tuple[RoadNetwork, list[str]]:
    """A multi-lane one-way road (motorway-like), nodes ``f0..fn``."""
    if lanes < 1:
        raise ValueError(f"lanes must be >= 1, got {lanes}")
    net = RoadNetwork()
    nodes = _add_direction(net, "f", (0.0, 0.0, 0.0), segments, lanes, speed_limit, LineType.CONTINUOUS_LINE)
    return net, nodes


def route_lanes(net: RoadNetwork, start: str, goal: str, lane_id: int) -> list[LaneIndex]:
    """Lane sequence from node ``start`` to ``goal`` (highway-env's shortest path)."""
    path = net.shortest_path(start, goal)
    if len(path) < 2:
        raise ValueError(f"no route from {start!r} to {goal!r}")
    out = []
    for a, b in zip(path, path[1:], strict=False):
        n = len(net.graph[a][b])
        out.append((a, b, min(lane_id, n - 1)))
    return out


def locate(table: LaneTable, lanes: Sequence[LaneIndex], s: float) -> tuple[LaneIndex, float]:
    """The lane of a lane sequence at arc length ``s``, and ``s`` on that lane."""
    for lane in lanes[:-1]:
        length = float(table.length[table.position_of[lane]])
        if s < length:
            return lane, s
        s -= length
    return lanes[-1], s


def sequence_length(table: LaneTable, lanes: Sequence[LaneIndex]) -> float:
    return sum(float(table.length[table.position_of[lane]]) for lane in lanes)


# ---------------------------------------------------------------------------- actors
def add_ego(
    actors: Actors,
    table: LaneTable,
    lane: LaneIndex,
    s: float,
    speed: float = 0.0,
    lateral: float = 0.0,
    yaw: float = 0.0,
) -> int:
    pos, heading = lane_pose(table, lane, s, lateral)
    return actors.append(
        Kind.EGO, pos, heading + yaw, speed, behaviour=Behaviour.EGO, lane=table.position_of[lane], tag="ego"
    )


def add_traffic_flow(
    actors: Actors,
    table: LaneTable,
    lanes: Sequence[LaneIndex],
    rng: np.random.Generator,
    density: float,
    speed: float,
    s_range: tuple[float, float],
    keep_clear: tuple[float, float] | list[tuple[float, float]] | None = None,
    tag: str = BACKGROUND_TAG,
) -> int:
    """Cars along a lane sequence at ``density`` cars per 100 m, gaps drawn from the
    generator, speeds around ``speed``; none inside the ``keep_clear`` windows (arc length
    along ``lanes``) and none where it would overlap an actor already placed."""
    windows = [keep_clear] if isinstance(keep_clear, tuple) else list(keep_clear or [])
    s0, s1 = s_range
    s1 = min(s1, sequence_length(table, lanes))
    placed = 0
    reach = 0.5 * float(np.hypot(*KIND_SIZE[Kind.CAR]))
    s = s0 + rng.uniform(0, 100.0 / max(density, 1e-6))
    while s < s1:
        if not any(a <= s <= b for a, b in windows):
            lane, s_local = locate(table, lanes, s)
            row = table.position_of[lane]
            pos = table.position(np.array([row]), np.array([s_local]), np.array([0.0]))[0]
            free = True
            if len(actors):
                gap = np.hypot(*(actors.position - pos).T)
                free = not np.any(
                    actors.solid & (gap < reach + 0.5 * np.hypot(actors.length, actors.width) + 0.5)
                )
            v = speed * rng.uniform(0.85, 1.0)
            delta = rng.uniform(3.5, 4.5)
            if free:
                add_car(actors, table, lane, s_local, v, target_speed=speed, delta=delta, tag=tag)
                placed += 1
        gap_m = max(KIND_SIZE[Kind.CAR][0] + 10.0, rng.exponential(100.0 / max(density, 1e-6)))
        s += gap_m
    return placed


def add_fence(
    actors: Actors,
    table: LaneTable,
    lane: LaneIndex,
    s0: float,
    s1: float,
    lateral: float,
    tag: str = "fence",
) -> int:
    """Fence segments (4 m each) along a lane at a lateral offset. Never tokens."""
    seg = KIND_SIZE[Kind.FENCE][0]
    count = 0
    for s in np.arange(s0 + seg / 2, s1, seg):
        add_static(actors, table, Kind.FENCE, lane, float(s), lateral=lateral, tag=tag)
        count += 1
    return count


# ---------------------------------------------------------------------------- scenes
def scene_two_way(
    rng: np.random.Generator,
    *,
    lanes_per_direction: int = 1,
    curved: bool = False,
    length: float = 250.0,
    speed_limit_kmh: float = 50.0,
    oncoming_density: float = 2.0,
    parked: int = 3,
    cones: bool = True,
    duration_s: float = 40.0,
) -> Scene:
    """A two-way road with oncoming traffic, parked cars on the verge and an optional
    construction site (cones and a warning sign) blocking the ego lane. With all defaults
    this is the benchmark's "scene (c)" family."""
    if curved:
        segs: list[Segment] = [
            ("straight", length * 0.3),
            ("arc", 60.0, np.pi / 4),
            ("straight", length * 0.3),
        ]
    else:
        segs = [("straight", length)]
    limit = kmh(speed_limit_kmh)
    net, fwd, onc = two_way_road(segs, lanes_per_direction, limit)
    table = LaneTable.from_network(net)
    actors = Actors()
    route = route_lanes(net, fwd[0], fwd[-1], 0)
    add_ego(actors, table, route[0], 10.0, speed=0.0)
    # oncoming traffic over the whole road
    onc_route = route_lanes(net, onc[0], onc[-1], 0)
    add_traffic_flow(actors, table, onc_route, rng, oncoming_density, 0.7 * limit, (0.0, 1e9))
    if lanes_per_direction == 2:
        onc_outer = route_lanes(net, onc[0], onc[-1], 1)
        add_traffic_flow(actors, table, onc_outer, rng, oncoming_density / 2, 0.7 * limit, (0.0, 1e9))
    # a lead car ahead of the ego in its lane
    add_traffic_flow(actors, table, route, rng, 0.6, 0.7 * limit, (40.0, 1e9), keep_clear=(90.0, 160.0))
    bypass: list[tuple[float, float]] = []
    total = sequence_length(table, route)
    if cones:
        site = min(120.0, total * 0.5)
        sign_lane, sign_s = locate(table, route, site - 6.0)
        add_static(actors, table, Kind.WARNING_SIGN, sign_lane, sign_s, tag="construction")
        for k in range(5):
            cone_lane, cone_s = locate(table, route, site + 2.0 * k)
            add_static(
                actors, table, Kind.CONE, cone_lane, cone_s, lateral=(k % 2 - 0.5) * 1.2, tag="construction"
            )
        bypass.append((site - 30.0, site + 30.0))
    # parked cars on the right verge, spread along the road
    outer_route = route_lanes(net, fwd[0], fwd[-1], lanes_per_direction - 1)
    verge = -(LANE_WIDTH / 2 + 1.2)
    for s in np.sort(rng.uniform(30.0, total - 20.0, size=parked)):
        lane, s_local = locate(table, outer_route, float(s))
        add_static(actors, table, Kind.PARKED_CAR, lane, s_local, lateral=verge, tag="parked")
    return Scene(net, actors, route, 10.0, None, duration_s, bypass, name="two_way")


def scene_multi_lane(
    rng: np.random.Generator,
    *,
    lanes: int = 3,
    length: float = 400.0,
    speed_limit_kmh: float = 100.0,
    density: float = 3.0,
    curved: bool = False,
    duration_s: float = 40.0,
) -> Scene:
    """A one-way multi-lane road with IDM/MOBIL traffic in every lane."""
    segs: list[Segment] = (
        [("straight", length)]
        if not curved
        else [("straight", length * 0.4), ("arc", 200.0, -np.pi / 6), ("straight", length * 0.4)]
    )
    limit = kmh(speed_limit_kmh)
    net, nodes = one_way_road(segs, lanes, limit)
    table = LaneTable.from_network(net)
    actors = Actors()
    ego_lane = int(rng.integers(lanes))
    route = route_lanes(net, nodes[0], nodes[-1], ego_lane)
    add_ego(actors, table, route[0], 20.0, speed=0.5 * limit)
    for k in range(lanes):
        flow = route_lanes(net, nodes[0], nodes[-1], k)
        clear = (0.0, 45.0) if k == ego_lane else (10.0, 30.0)
        add_traffic_flow(actors, table, flow, rng, density, 0.75 * limit, (0.0, 1e9), keep_clear=clear)
    return Scene(net, actors, route, 20.0, None, duration_s, name="multi_lane")


def scene_highway_v0(
    rng: np.random.Generator, *, vehicles: int = 50, lanes: int = 4, ego_as_traffic: bool = False
) -> Scene:
    """highway-env's ``highway-v0`` scene: 4 lanes on ``straight_road_network`` (limit 30 m/s),
    the ego plus ``vehicles - 1`` IDM cars spaced by ``Vehicle.create_random``'s rule.
    ``ego_as_traffic`` makes the ego's car an IDM car too (the benchmark's like-for-like)."""
    net = RoadNetwork.straight_road_network(lanes, speed_limit=30, length=10000)
    table = LaneTable.from_network(net)
    actors = Actors()
    lane_ids = [("0", "1", k) for k in range(lanes)]
    ego_lane = lane_ids[int(rng.integers(lanes))]
    offset = 2 * (12 + 25.0) * np.exp(-5 / 40 * lanes)
    x = 3 * offset
    if ego_as_traffic:
        add_car(actors, table, ego_lane, x, 25.0, lane_change=False, tag="ego-as-traffic")
    else:
        add_ego(actors, table, ego_lane, x, speed=25.0)
    for _ in range(vehicles - 1):
        speed = rng.uniform(0.7 * 30, 0.8 * 30)
        offset = (12 + speed) * np.exp(-5 / 40 * lanes)
        x += offset * rng.uniform(0.9, 1.1)
        add_car(actors, table, lane_ids[int(rng.integers(lanes))], x, speed, delta=rng.uniform(3.5, 4.5))
    return Scene(
        net,
        actors,
        [ego_lane],
        float(3 * 2 * (12 + 25.0) * np.exp(-5 / 40 * lanes)),
        None,
        40.0,
        name="highway_v0",
    )
