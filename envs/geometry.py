"""Frame transforms (the one module that converts between the world and the ego frame) and
the distances between oriented boxes.

World frame: x east, y north. Ego frame: origin at the ego's box centre, x forward, y left.
Metres and radians everywhere.
"""

from __future__ import annotations

import numpy as np


def rotation(angle: float) -> np.ndarray:
    """2x2 matrix rotating vectors counter-clockwise by ``angle``."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def to_ego(points: np.ndarray, ego_position: np.ndarray, ego_heading: float) -> np.ndarray:
    """World points (..., 2) into the ego frame."""
    c, s = np.cos(ego_heading), np.sin(ego_heading)
    d = points - ego_position
    return np.stack([d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c], axis=-1)


def to_world(points: np.ndarray, ego_position: np.ndarray, ego_heading: float) -> np.ndarray:
    """Ego-frame points (..., 2) into the world frame."""
    c, s = np.cos(ego_heading), np.sin(ego_heading)
    x, y = points[..., 0], points[..., 1]
    return np.stack([x * c - y * s, x * s + y * c], axis=-1) + ego_position


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


# ------------------------------------------- oriented boxes (centre, yaw, length, width)
def box_corners(centre: np.ndarray, yaw: float, length: float, width: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    return centre + local @ np.array([[c, s], [-s, c]])


def point_box_distance(points: np.ndarray, centre: np.ndarray, yaw: float, length: float, width: float):
    """Distance of each point to an oriented box (0 inside)."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = points - centre
    local = np.stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c], axis=1)
    out = np.maximum(np.abs(local) - [length / 2, width / 2], 0.0)
    return np.linalg.norm(out, axis=1)


def box_gap(a: tuple, b: tuple, samples: int = 12) -> float:
    """Approximate gap between two oriented boxes ``(centre, yaw, length, width)``: the
    smaller of each box's sampled perimeter to the other box (exact to the sample spacing)."""

    def perimeter(box: tuple) -> np.ndarray:
        corners = box_corners(*box)
        t = np.linspace(0, 1, samples, endpoint=False)[:, None]
        return np.concatenate([corners[k] + t * (corners[(k + 1) % 4] - corners[k]) for k in range(4)])

    return float(min(point_box_distance(perimeter(a), *b).min(), point_box_distance(perimeter(b), *a).min()))
