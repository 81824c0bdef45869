"""Frame transforms: the one module that converts between the world and the ego frame.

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
