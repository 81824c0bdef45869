"""Placing rule-bearing actors in a scene: stop lines with their signal tokens, pedestrian
crossings, cut-in cars, emergency vehicles, scenario zones and traffic spawners. Each helper
adds the actor rows and the matching entry of the scene's ``RuleSpec``."""

from __future__ import annotations

import numpy as np
from highway_env.road.road import LaneIndex

from plantrl.envs.actors import BACKGROUND_TAG, Actors, Behaviour, Kind, ObjectClass
from plantrl.envs.lanes import LaneTable
from plantrl.envs.placement import add_car, lane_pose
from plantrl.envs.rules import Crossing, CutIn, RuleSpec, Spawn, StopLine, Zone


def add_stop_line(
    actors: Actors,
    table: LaneTable,
    spec: RuleSpec,
    lane: LaneIndex,
    s: float | None = None,
    kind: str = "light",
    group: int = 0,
) -> int:
    """A stop line across ``lane`` (at its end by default) and its signal token."""
    if kind not in ("light", "stop"):
        raise ValueError(f"stop line kind must be 'light' or 'stop', got {kind!r}")
    length = float(table.length[table.position_of[lane]])
    s = length - 0.5 if s is None else s
    if not 0 <= s <= length:
        raise ValueError(f"stop line at s={s} is off lane {lane} (length {length:.1f} m)")
    pos, heading = lane_pose(table, lane, s)
    signal = Kind.TRAFFIC_LIGHT if kind == "light" else Kind.STOP_SIGN
    row = actors.append(
        signal,
        pos,
        heading,
        0.0,
        behaviour=Behaviour.SIGNAL,
        width=float(table.width[table.position_of[lane]]),
        tag=kind,
    )
    spec.stop_lines.append(StopLine(lane, s, kind, group, row))
    return row


def add_crossing(
    actors: Actors,
    table: LaneTable,
    spec: RuleSpec,
    lane: LaneIndex,
    s: float,
    cross_m: float,
    speed: float = 1.4,
    trigger_m: float = 25.0,
    kerb_m: float = 1.5,
    from_right: bool = True,
) -> int:
    """A pedestrian waiting ``kerb_m`` beyond the edge of ``lane`` who, once the ego is
    within ``trigger_m``, walks ``cross_m`` across the road at ``speed``."""
    if speed <= 0 or cross_m <= 0 or trigger_m < 0:
        raise ValueError("a crossing needs speed > 0, cross_m > 0 and trigger_m >= 0")
    half = float(table.width[table.position_of[lane]]) / 2
    side = -1.0 if from_right else 1.0
    start, heading = lane_pose(table, lane, s, side * (half + kerb_m))
    normal = np.array([-np.sin(heading), np.cos(heading)]) * (-side)
    end = start + normal * cross_m
    row = actors.append(
        Kind.PEDESTRIAN,
        start,
        float(np.arctan2(normal[1], normal[0])),
        0.0,
        behaviour=Behaviour.STILL,
        tag="pedestrian",
    )
    spec.crossings.append(
        Crossing(row, (float(start[0]), float(start[1])), (float(end[0]), float(end[1])), speed, trigger_m)
    )
    return row


def add_cut_in(
    actors: Actors,
    table: LaneTable,
    spec: RuleSpec,
    lane: LaneIndex,
    s: float,
    trigger_m: float = 20.0,
    speed: float = 6.0,
    lateral: float = -3.2,
) -> int:
    """A car parked ``lateral`` metres beside ``lane`` that pulls out into it once the ego is
    within ``trigger_m``."""
    pos, heading = lane_pose(table, lane, s, lateral)
    row = actors.append(Kind.PARKED_CAR, pos, heading, 0.0, behaviour=Behaviour.STILL, tag="cut_in")
    spec.cut_ins.append(CutIn(row, lane, speed, trigger_m))
    return row


def add_emergency(
    actors: Actors,
    table: LaneTable,
    lane: LaneIndex,
    s: float,
    speed: float,
    target_speed: float,
    next_lane: LaneIndex | None = None,
) -> int:
    """An emergency vehicle: IDM traffic of its own class, over the limit, ignoring lights."""
    row = add_car(
        actors, table, lane, s, speed, target_speed=target_speed, lane_change=False, tag="emergency"
    )
    actors.kind[row] = Kind.EMERGENCY_CAR
    actors.cls[row] = ObjectClass.EMERGENCY
    actors.exempt_limit[row] = True
    actors.length[row], actors.width[row] = 5.5, 2.1
    if next_lane is not None:
        actors.next_lane[row] = table.position_of[next_lane]
    return row


def add_zone(spec: RuleSpec, s0: float, s1: float, timeout_s: float, name: str = "scenario") -> None:
    if not (s1 > s0 and timeout_s > 0):
        raise ValueError(f"a scenario zone needs s1 > s0 and timeout_s > 0, got {s0}, {s1}, {timeout_s}")
    spec.zones.append(Zone(s0, s1, timeout_s, name))


def add_spawn(
    spec: RuleSpec, lane: LaneIndex, per_minute: float, speed: float, tag: str = BACKGROUND_TAG
) -> None:
    if per_minute < 0 or speed < 0:
        raise ValueError("a spawn needs per_minute >= 0 and speed >= 0")
    spec.spawns.append(Spawn(lane, per_minute, speed, tag))
