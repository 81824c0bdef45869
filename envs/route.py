"""The ego's route: a lane sequence from start to goal with a dense centreline.

Progress is the arc length of the ego's projection on the centreline, searched in a window
around the last projection so a route that passes near itself cannot jump ahead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from plantrl.envs.lanes import LaneTable

SPEED_LIMITS_KMH = (50, 80, 100, 120)  # PlanT 2.0's speed-limit token vocabulary
CENTRELINE_STEP = 0.5  # m


def speed_limit_index(limit_ms: float) -> int:
    """Index of the nearest of PlanT's speed-limit classes {50, 80, 100, 120} km/h."""
    kmh = limit_ms * 3.6
    return int(np.argmin([abs(kmh - v) for v in SPEED_LIMITS_KMH]))


@dataclass
class Route:
    lanes: list[int]  # lane rows of the LaneTable, in driving order
    points: np.ndarray  # (P, 2) dense centreline, world frame
    s: np.ndarray  # (P,) arc length at each point
    lane_of_point: np.ndarray  # (P,) lane row for each point
    speed_limit: np.ndarray  # (P,) m/s
    bypass: list[tuple[float, float]] = field(default_factory=list)  # [s0, s1], sequence coordinates
    start_s: float = 0.0  # where on its first lane the route starts

    def sequence_s(self, s: float) -> float:
        """Route arc length ``s`` in lane-sequence coordinates: metres from the start of the
        route's first lane, the coordinates scenes place things in."""
        return s + self.start_s

    @classmethod
    def from_lanes(
        cls,
        table: LaneTable,
        lanes: list[int],
        start_s: float = 0.0,
        end_s: float | None = None,
        bypass: list[tuple[float, float]] | None = None,
    ) -> Route:
        """Route along ``lanes``, from ``start_s`` on the first to ``end_s`` on the last."""
        if not lanes:
            raise ValueError("a route needs at least one lane")
        for a, b in zip(lanes, lanes[1:], strict=False):
            if b not in table.successors[a] and b not in (table.side_left[a], table.side_right[a]):
                raise ValueError(f"route lanes {table.index[a]} -> {table.index[b]} are not connected")
        pts, lane_ids = [], []
        for k, lane in enumerate(lanes):
            length = float(table.length[lane])
            s0 = start_s if k == 0 else 0.0
            s1 = (end_s if end_s is not None else length) if k == len(lanes) - 1 else length
            if s1 <= s0:
                raise ValueError(f"route segment on {table.index[lane]} is empty ({s0} .. {s1} m)")
            ss = np.arange(s0, s1, CENTRELINE_STEP)
            if k == len(lanes) - 1:
                ss = np.append(ss, s1)
            pts.append(table.position(np.full(ss.shape, lane), ss, np.zeros_like(ss)))
            lane_ids.append(np.full(ss.shape, lane))
        points = np.concatenate(pts)
        lane_of_point = np.concatenate(lane_ids)
        step = np.linalg.norm(np.diff(points, axis=0), axis=1)
        keep = np.concatenate([[True], step > 1e-6])
        points, lane_of_point = points[keep], lane_of_point[keep]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        return cls(
            lanes=list(lanes),
            points=points,
            s=s,
            lane_of_point=lane_of_point,
            speed_limit=table.speed_limit[lane_of_point],
            bypass=list(bypass or []),
            start_s=start_s,
        )

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def project(self, position: np.ndarray, hint: int, window: int = 400) -> tuple[int, float, float]:
        """(point index, arc length, distance) of the closest centreline point near ``hint``."""
        lo = max(hint - 40, 0)
        hi = min(hint + window, self.points.shape[0])
        d2 = np.sum((self.points[lo:hi] - position) ** 2, axis=1)
        k = int(np.argmin(d2))
        idx = lo + k
        # refine on the adjacent segment for a continuous arc length
        s = float(self.s[idx])
        if idx + 1 < self.points.shape[0]:
            seg = self.points[idx + 1] - self.points[idx]
            t = float(np.clip((position - self.points[idx]) @ seg / max(seg @ seg, 1e-12), 0, 1))
            s += t * float(self.s[idx + 1] - self.s[idx])
        return idx, s, float(np.sqrt(d2[k]))

    def lateral_offset(self, position: np.ndarray, s: float) -> float:
        """Signed distance (m) of ``position`` from the centreline near arc length ``s``,
        positive to the left of the direction of travel."""
        position = np.asarray(position, dtype=float)
        hint = int(np.clip(np.searchsorted(self.s, s), 0, self.points.shape[0] - 1))
        idx, _, distance = self.project(position, hint)
        a, b = (idx, idx + 1) if idx + 1 < self.points.shape[0] else (idx - 1, idx)
        seg, rel = self.points[b] - self.points[a], position - self.points[idx]
        return float(np.copysign(distance, seg[0] * rel[1] - seg[1] * rel[0]))

    def arc_length_of(self, point: np.ndarray) -> float:
        """Arc length of a point's projection, searched over the whole route (no hint): for
        actors and triggers, which may lie anywhere along it."""
        return self.project(np.asarray(point, dtype=float), 0, window=self.points.shape[0])[1]

    def sample(self, s: np.ndarray) -> np.ndarray:
        """Centreline points at arc lengths ``s`` (extrapolated straight past the end)."""
        s = np.asarray(s, dtype=float)
        x = np.interp(s, self.s, self.points[:, 0])
        y = np.interp(s, self.s, self.points[:, 1])
        out = np.stack([x, y], -1)
        past = s > self.s[-1]
        if np.any(past):
            direction = self.points[-1] - self.points[-2]
            direction = direction / np.linalg.norm(direction)
            out[past] = self.points[-1] + (s[past] - self.s[-1])[:, None] * direction
        before = s < 0
        if np.any(before):
            direction = self.points[1] - self.points[0]
            direction = direction / np.linalg.norm(direction)
            out[before] = self.points[0] + s[before][:, None] * direction
        return out

    def speed_limit_at(self, s: float) -> float:
        idx = int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, self.s.shape[0] - 1))
        return float(self.speed_limit[idx])

    def in_bypass(self, s: float) -> bool:
        """Whether route arc length ``s`` lies in a bypass zone."""
        seq = self.sequence_s(s)
        return any(a <= seq <= b for a, b in self.bypass)
