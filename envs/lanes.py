"""Vectorised lane geometry over a highway-env ``RoadNetwork``.

highway-env answers lane questions one vehicle and one lane at a time in Python
(``get_closest_lane_index`` loops over every lane for every vehicle at every step).
``LaneTable`` keeps the same lanes as flat arrays and answers for all actors and all
lanes at once. The formulas are highway-env's own (``StraightLane`` and
``CircularLane``), so lane coordinates agree with it to floating-point precision; the
differential test in ``tests/envs/test_traffic_vs_highway_env.py`` relies on that.

World frame: x east, y north, metres; headings in radians, counter-clockwise.
Lane frame: ``s`` along the lane from its start, ``r`` lateral, positive to the left
of the driving direction for straight lanes (highway-env's convention).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, LineType, StraightLane
from highway_env.road.road import LaneIndex, RoadNetwork

STRAIGHT = 0
CIRCULAR = 1

# highway-env constants that its lane predicates use.
VEHICLE_LENGTH = AbstractLane.VEHICLE_LENGTH


def wrap_to_pi(x: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi), exactly as highway-env's ``utils.wrap_to_pi``."""
    return ((x + np.pi) % (2 * np.pi)) - np.pi


@dataclass
class LaneTable:
    """All lanes of a road network as arrays, in highway-env's graph iteration order.

    The order matters: highway-env breaks ties in the closest-lane search by that order,
    and so does ``closest``.
    """

    network: RoadNetwork
    index: list[LaneIndex]
    kind: np.ndarray  # (L,) STRAIGHT or CIRCULAR
    start: np.ndarray  # (L, 2) straight: start point
    direction: np.ndarray  # (L, 2) straight: unit direction
    lateral: np.ndarray  # (L, 2) straight: unit left normal
    heading0: np.ndarray  # (L,) straight: constant heading
    center: np.ndarray  # (L, 2) circular: centre
    radius: np.ndarray  # (L,) circular
    start_phase: np.ndarray  # (L,) circular
    turn: np.ndarray  # (L,) circular: +1 clockwise (highway-env's meaning), -1 otherwise
    length: np.ndarray  # (L,)
    width: np.ndarray  # (L,)
    speed_limit: np.ndarray  # (L,) m/s
    forbidden: np.ndarray  # (L,) bool
    left_line: np.ndarray  # (L,) highway-env LineType of the left edge
    right_line: np.ndarray  # (L,) highway-env LineType of the right edge
    side_left: np.ndarray  # (L,) lane id - 1 on the same road, or -1
    side_right: np.ndarray  # (L,) lane id + 1 on the same road, or -1
    successors: list[list[int]]  # per lane, the lanes that start where it ends
    position_of: dict[LaneIndex, int]
    _has_circular: bool = False

    @classmethod
    def from_network(cls, network: RoadNetwork) -> LaneTable:
        index: list[LaneIndex] = []
        lanes: list[AbstractLane] = []
        for _from, to_dict in network.graph.items():
            for _to, road_lanes in to_dict.items():
                for _id, lane in enumerate(road_lanes):
                    index.append((_from, _to, _id))
                    lanes.append(lane)
        if not lanes:
            raise ValueError("road network has no lanes")
        n = len(lanes)
        table = cls(
            network=network,
            index=index,
            kind=np.zeros(n, dtype=np.int64),
            start=np.zeros((n, 2)),
            direction=np.zeros((n, 2)),
            lateral=np.zeros((n, 2)),
            heading0=np.zeros(n),
            center=np.zeros((n, 2)),
            radius=np.ones(n),
            start_phase=np.zeros(n),
            turn=np.ones(n),
            length=np.zeros(n),
            width=np.zeros(n),
            speed_limit=np.zeros(n),
            forbidden=np.zeros(n, dtype=bool),
            left_line=np.zeros(n, dtype=np.int64),
            right_line=np.zeros(n, dtype=np.int64),
            side_left=-np.ones(n, dtype=np.int64),
            side_right=-np.ones(n, dtype=np.int64),
            successors=[[] for _ in range(n)],
            position_of={idx: i for i, idx in enumerate(index)},
        )
        table._has_circular = False
        for i, lane in enumerate(lanes):
            if isinstance(lane, StraightLane) and type(lane) is StraightLane:
                table.kind[i] = STRAIGHT
                table.start[i] = lane.start
                table.direction[i] = lane.direction
                table.lateral[i] = lane.direction_lateral
                table.heading0[i] = lane.heading
            elif isinstance(lane, CircularLane):
                table.kind[i] = CIRCULAR
                table.center[i] = lane.center
                table.radius[i] = lane.radius
                table.start_phase[i] = lane.start_phase
                table.turn[i] = lane.direction
            else:
                raise TypeError(
                    f"lane {index[i]} is a {type(lane).__name__}; plantrl supports "
                    "StraightLane and CircularLane"
                )
            table.length[i] = lane.length
            table.width[i] = lane.width_at(0.0)
            table.speed_limit[i] = np.inf if lane.speed_limit is None else lane.speed_limit
            table.forbidden[i] = lane.forbidden
            lines = lane.line_types or [LineType.STRIPED, LineType.STRIPED]
            table.left_line[i], table.right_line[i] = int(lines[0]), int(lines[1])
        table._has_circular = bool(np.any(table.kind == CIRCULAR))
        for i, (_from, _to, _id) in enumerate(index):
            n_road = len(network.graph[_from][_to])
            if _id > 0:
                table.side_left[i] = table.position_of[(_from, _to, _id - 1)]
            if _id < n_road - 1:
                table.side_right[i] = table.position_of[(_from, _to, _id + 1)]
            for _next, next_lanes in network.graph.get(_to, {}).items():
                for k in range(len(next_lanes)):
                    table.successors[i].append(table.position_of[(_to, _next, k)])
        return table

    @property
    def has_circular(self) -> bool:
        return bool(self._has_circular)

    @property
    def n(self) -> int:
        return len(self.index)

    def lane(self, i: int) -> AbstractLane:
        return self.network.get_lane(self.index[i])

    # ----------------------------------------------------------------- coordinates
    def local(self, points: np.ndarray, lanes: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Lane coordinates ``(s, r)`` of ``points`` (P, 2).

        With ``lanes`` None: against every lane, arrays of shape (P, L).
        With ``lanes`` (P,): each point against its own lane, arrays of shape (P,). Shapes
        broadcast: ``points`` (P, 1, 2) and ``lanes`` (1, K) give (P, K).
        """
        if lanes is None:
            p = points[:, None, :]
            kind, start, direc, lat = self.kind, self.start, self.direction, self.lateral
            center, radius, phase0, turn = self.center, self.radius, self.start_phase, self.turn
        else:
            p = points
            kind, start, direc, lat = (
                self.kind[lanes],
                self.start[lanes],
                self.direction[lanes],
                self.lateral[lanes],
            )
            center, radius, phase0, turn = (
                self.center[lanes],
                self.radius[lanes],
                self.start_phase[lanes],
                self.turn[lanes],
            )
        d = p - start
        s = d[..., 0] * direc[..., 0] + d[..., 1] * direc[..., 1]
        r = d[..., 0] * lat[..., 0] + d[..., 1] * lat[..., 1]
        if self._has_circular:
            dc = p - center
            phi = np.arctan2(dc[..., 1], dc[..., 0])
            phi = phase0 + wrap_to_pi(phi - phase0)
            rad = np.hypot(dc[..., 0], dc[..., 1])
            circ = kind == CIRCULAR
            s = np.where(circ, turn * (phi - phase0) * radius, s)
            r = np.where(circ, turn * (radius - rad), r)
        return s, r

    def heading_at(self, lanes: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Lane heading at longitudinal coordinate ``s`` of each given lane."""
        if not self._has_circular:
            return self.heading0[lanes]  # broadcasts against ``s`` wherever it is used
        phi = self.turn[lanes] * s / self.radius[lanes] + self.start_phase[lanes]
        circ = phi + np.pi / 2 * self.turn[lanes]
        return np.where(self.kind[lanes] == CIRCULAR, circ, self.heading0[lanes])

    def position(self, lanes: np.ndarray, s: np.ndarray, r: np.ndarray) -> np.ndarray:
        """World positions (P, 2) of lane coordinates."""
        lanes = np.asarray(lanes)
        s = np.asarray(s, dtype=float)
        r = np.asarray(r, dtype=float)
        straight = (
            self.start[lanes] + s[..., None] * self.direction[lanes] + r[..., None] * self.lateral[lanes]
        )
        turn = self.turn[lanes]
        phi = turn * s / self.radius[lanes] + self.start_phase[lanes]
        rad = self.radius[lanes] - r * turn
        circ = self.center[lanes] + rad[..., None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        return np.where((self.kind[lanes] == CIRCULAR)[..., None], circ, straight)

    def closest(self, s: np.ndarray, r: np.ndarray, heading: np.ndarray | None) -> np.ndarray:
        """highway-env's ``get_closest_lane_index`` for every row of (P, L) coordinates."""
        dist = np.abs(r) + np.maximum(s - self.length, 0) + np.maximum(-s, 0)
        if heading is not None:
            lanes = np.arange(self.n)[None, :]
            dist = dist + np.abs(wrap_to_pi(heading[:, None] - self.heading_at(lanes, s)))
        return np.argmin(dist, axis=1)

    def on_lane(
        self, s: np.ndarray, r: np.ndarray, lanes: np.ndarray | None = None, margin: float = 0.0
    ) -> np.ndarray:
        """highway-env's ``AbstractLane.on_lane``; broadcasts over (P, L) or (P,) with lanes."""
        length = self.length if lanes is None else self.length[lanes]
        width = self.width if lanes is None else self.width[lanes]
        return (np.abs(r) <= width / 2 + margin) & (s >= -VEHICLE_LENGTH) & (s < length + VEHICLE_LENGTH)
