"""Placing actors on lanes: the pieces both scene builders (``scenes.py``) and the world's
own traffic spawners (``world.py``) need, kept below both."""

from __future__ import annotations

import numpy as np
from highway_env.road.road import LaneIndex

from plantrl.envs.actors import BACKGROUND_TAG, Actors, Behaviour, Kind
from plantrl.envs.lanes import LaneTable
from plantrl.envs.traffic import initial_timer


def lane_pose(table: LaneTable, lane: LaneIndex, s: float, lateral: float = 0.0) -> tuple[np.ndarray, float]:
    """World position and lane heading at lane coordinates (s, lateral)."""
    row = np.array([table.position_of[lane]])
    pos = table.position(row, np.array([s]), np.array([lateral]))[0]
    return pos, float(table.heading_at(row, np.array([s]))[0])


def add_car(
    actors: Actors,
    table: LaneTable,
    lane: LaneIndex,
    s: float,
    speed: float,
    target_speed: float | None = None,
    delta: float = 4.0,
    lane_change: bool = True,
    tag: str = BACKGROUND_TAG,
) -> int:
    """An IDM/MOBIL car on a lane (highway-env's default timer phase)."""
    pos, heading = lane_pose(table, lane, s)
    row = table.position_of[lane]
    return actors.append(
        Kind.CAR,
        pos,
        heading,
        speed,
        behaviour=Behaviour.IDM,
        lane=row,
        target_speed=target_speed,
        delta=delta,
        timer=float(initial_timer(pos)),
        lane_change=lane_change,
        tag=tag,
    )


def add_static(
    actors: Actors,
    table: LaneTable,
    kind: Kind,
    lane: LaneIndex,
    s: float,
    lateral: float = 0.0,
    yaw: float = 0.0,
    length: float | None = None,
    width: float | None = None,
    tag: str = "",
) -> int:
    """A parked car, cone, warning sign or fence segment at lane coordinates."""
    if kind in (Kind.EGO, Kind.CAR):
        raise ValueError(f"{kind.name} is not a static actor")
    pos, heading = lane_pose(table, lane, s, lateral)
    heading += yaw
    return actors.append(
        kind,
        pos,
        heading,
        0.0,
        behaviour=Behaviour.STILL,
        length=length,
        width=width,
        tag=tag or kind.name.lower(),
    )
