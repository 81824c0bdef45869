"""Actors as a struct of arrays.

Every actor in the world (the ego, traffic, parked cars, cones, warning signs, fence
segments, and the rule-bearing actors of later issues) is one row of ``Actors``. The world
steps them with vectorised numpy; behaviour codes say which model moves a row.

Units: metres, radians, m/s. Positions are box centres in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import IntEnum

import numpy as np


class ObjectClass(IntEnum):
    """PlanT 2.0 token classes (FACTS.md). ``PAD`` marks empty token slots; ``LAYOUT``
    actors (fences, walls) collide but are never tokens (the paper's insight 8)."""

    PAD = 0
    VEHICLE = 1
    PEDESTRIAN = 2
    STATIC = 3
    STOP_SIGN = 4
    TRAFFIC_LIGHT = 5
    EMERGENCY = 6
    LAYOUT = 7


class Behaviour(IntEnum):
    """Which model moves an actor."""

    EGO = 0  # the planner's car: kinematic bicycle driven by steer/throttle/brake
    IDM = 1  # highway-env IDM + MOBIL traffic
    STILL = 2  # parked cars, cones, signs, fences: never move on their own
    WRECK = 3  # a hit actor: brakes to a stop and is removed after ``despawn_s``
    WALKER = 4  # a pedestrian walking a straight crossing path once triggered (envs/rules.py)
    SIGNAL = 5  # a traffic light or stop sign: a token, never a body


class Kind(IntEnum):
    """What an actor is, finer than its token class (used for rendering and selectors)."""

    EGO = 0
    CAR = 1
    PARKED_CAR = 2
    CONE = 3
    WARNING_SIGN = 4
    FENCE = 5
    PEDESTRIAN = 6
    EMERGENCY_CAR = 7
    TRAFFIC_LIGHT = 8
    STOP_SIGN = 9


KIND_CLASS = {
    Kind.EGO: ObjectClass.VEHICLE,
    Kind.CAR: ObjectClass.VEHICLE,
    Kind.PARKED_CAR: ObjectClass.VEHICLE,
    Kind.CONE: ObjectClass.STATIC,
    Kind.WARNING_SIGN: ObjectClass.STATIC,
    Kind.FENCE: ObjectClass.LAYOUT,
    Kind.PEDESTRIAN: ObjectClass.PEDESTRIAN,
    Kind.EMERGENCY_CAR: ObjectClass.EMERGENCY,
    Kind.TRAFFIC_LIGHT: ObjectClass.TRAFFIC_LIGHT,
    Kind.STOP_SIGN: ObjectClass.STOP_SIGN,
}

# Tags of IDM traffic, as CARLA's role_name: background cars are what the minimum-speed test
# compares the ego with; a scenario's own flows (CARLA's OppositeActorFlow, InvadingActorFlow,
# ActorFlow: role "scenario") are not.
BACKGROUND_TAG = "traffic"
SCENARIO_FLOW_TAG = "flow"

# Default footprints (length, width) in metres.
KIND_SIZE = {
    Kind.EGO: (4.9, 2.1),  # about a Lincoln MKZ, CARLA's default ego
    Kind.CAR: (5.0, 2.0),  # highway-env's Vehicle.LENGTH / WIDTH
    Kind.PARKED_CAR: (4.8, 2.0),
    Kind.CONE: (0.4, 0.4),
    Kind.WARNING_SIGN: (0.6, 1.6),
    Kind.FENCE: (4.0, 0.3),
    Kind.PEDESTRIAN: (0.6, 0.6),
    Kind.EMERGENCY_CAR: (5.5, 2.1),
    Kind.TRAFFIC_LIGHT: (0.5, 4.0),  # a bar across the lane at the stop line
    Kind.STOP_SIGN: (0.5, 4.0),
}


@dataclass
class Actors:
    """Struct of arrays, one row per actor. Row order is stable for the life of a world."""

    id: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    cls: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    behaviour: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    alive: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    heading: np.ndarray = field(default_factory=lambda: np.zeros(0))
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    length: np.ndarray = field(default_factory=lambda: np.zeros(0))
    width: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # traffic state (highway-env IDMVehicle)
    lane: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    target_lane: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    target_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    timer: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lane_change: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    steering: np.ndarray = field(default_factory=lambda: np.zeros(0))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # rule-bearing behaviour (envs/rules.py)
    solid: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))  # takes part in contact
    lat_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))  # m left of its lane's centre
    # brakes for vehicles whose body is in the strip it sweeps at its offset, whatever their
    # lane (CARLA's BasicAgent with an offset, as InvadingActorFlow drives; envs/traffic.py)
    checks_path: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    next_lane: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # chosen turn, -1 none
    speed_factor: np.ndarray = field(
        default_factory=lambda: np.zeros(0)
    )  # target speed x, e.g. when making way
    exempt_limit: np.ndarray = field(
        default_factory=lambda: np.zeros(0, dtype=bool)
    )  # emergency: over the limit
    # contact state
    wreck_since: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tag: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.id.shape[0])

    def box(self, row: int) -> tuple[np.ndarray, float, float, float]:
        """The row's oriented box ``(centre, yaw, length, width)``, as ``envs/geometry``'s box
        functions take it (the centre a copy, so the box outlives the next tick)."""
        centre = self.position[row].copy()
        return (centre, float(self.heading[row]), float(self.length[row]), float(self.width[row]))

    def append(
        self,
        kind: Kind,
        position: tuple[float, float] | np.ndarray,
        heading: float,
        speed: float = 0.0,
        *,
        behaviour: Behaviour,
        length: float | None = None,
        width: float | None = None,
        lane: int = -1,
        target_speed: float | None = None,
        delta: float = 4.0,
        timer: float = 0.0,
        lane_change: bool = False,
        tag: str = "",
    ) -> int:
        """Add one actor and return its row. Rare (scene building, spawns), so it copies."""
        default_length, default_width = KIND_SIZE[kind]
        row = {
            "id": (int(self.id.max()) + 1) if len(self) else 0,
            "kind": int(kind),
            "cls": int(KIND_CLASS[kind]),
            "behaviour": int(behaviour),
            "alive": True,
            "position": np.asarray(position, dtype=float).reshape(1, 2),
            "heading": float(heading),
            "speed": float(speed),
            "length": float(default_length if length is None else length),
            "width": float(default_width if width is None else width),
            "lane": lane,
            "target_lane": lane,
            "target_speed": float(speed if target_speed is None else target_speed),
            "delta": float(delta),
            "timer": float(timer),
            "lane_change": bool(lane_change),
            "steering": 0.0,
            "acceleration": 0.0,
            "wreck_since": np.inf,
            "solid": behaviour != Behaviour.SIGNAL,
            "lat_offset": 0.0,
            "checks_path": False,
            "next_lane": -1,
            "speed_factor": 1.0,
            "exempt_limit": kind == Kind.EMERGENCY_CAR,
        }
        for f in fields(self):
            if f.name == "tag":
                continue
            current = getattr(self, f.name)
            value = row[f.name]
            if f.name == "position":
                setattr(self, f.name, np.concatenate([current, value], axis=0))
            else:
                setattr(self, f.name, np.append(current, np.asarray(value, dtype=current.dtype)))
        self.tag.append(tag)
        return len(self) - 1

    def copy(self) -> Actors:
        out = Actors()
        for f in fields(self):
            value = getattr(self, f.name)
            setattr(out, f.name, list(value) if f.name == "tag" else value.copy())
        return out

    def corners(self, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """Box corners (R, 4, 2) counter-clockwise from front-left."""
        c, s = np.cos(self.heading[rows]), np.sin(self.heading[rows])
        hl, hw = self.length[rows] / 2, self.width[rows] / 2
        fx, fy = c * hl, s * hl  # half-length along heading
        lx, ly = -s * hw, c * hw  # half-width to the left
        p = self.position[rows]
        return np.stack(
            [
                p + np.stack([fx + lx, fy + ly], -1),
                p + np.stack([-fx + lx, -fy + ly], -1),
                p + np.stack([-fx - lx, -fy - ly], -1),
                p + np.stack([fx - lx, fy - ly], -1),
            ],
            axis=1,
        )
