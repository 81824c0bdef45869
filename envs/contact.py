"""Contact between oriented boxes: broad phase by distance, exact separating-axis test on
the candidate pairs, and resolution along the minimum-translation vector.

Bodies never interpenetrate after ``resolve``: each overlapping pair is pushed apart along
the axis of least overlap, and the ego loses the part of its velocity that points into the
other body, so a crash costs progress.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Contacts:
    """Overlapping pairs ``(a[k], b[k])`` (row indices into the box arrays given) and, for
    each, the unit normal pointing from b to a and the penetration depth along it."""

    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray  # (K, 2)
    depth: np.ndarray  # (K,)

    def __len__(self) -> int:
        return int(self.a.shape[0])


def _axes(heading: np.ndarray) -> np.ndarray:
    """(K, 2, 2): each box's forward and left unit axes."""
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], axis=1)


def find_contacts(
    position: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    pair_mask: np.ndarray | None = None,
    pairs: tuple[np.ndarray, np.ndarray] | None = None,
) -> Contacts:
    """Overlapping box pairs among (N,) boxes.

    Candidate pairs are either given (``pairs``) or all i < j allowed by ``pair_mask`` (N, N).
    """
    if pairs is None:
        n = position.shape[0]
        ii, jj = np.triu_indices(n, k=1)
        if pair_mask is not None:
            keep = pair_mask[ii, jj]
            ii, jj = ii[keep], jj[keep]
    else:
        ii, jj = pairs
    if ii.size == 0:
        return Contacts(ii, jj, np.zeros((0, 2)), np.zeros(0))
    # broad phase: circumscribed circles
    half_diag = 0.5 * np.hypot(length, width)
    d = position[ii] - position[jj]
    close = (d[:, 0] ** 2 + d[:, 1] ** 2) <= (half_diag[ii] + half_diag[jj]) ** 2
    ii, jj, d = ii[close], jj[close], d[close]
    if ii.size == 0:
        return Contacts(ii, jj, np.zeros((0, 2)), np.zeros(0))
    # separating axes: 2 of each box
    axes = np.concatenate([_axes(heading[ii]), _axes(heading[jj])], axis=1)  # (K, 4, 2)
    half = np.stack([length / 2, width / 2], -1)

    def radius(rows: np.ndarray) -> np.ndarray:
        own = _axes(heading[rows])  # (K, 2, 2)
        proj = np.abs(np.einsum("kad,kbd->kab", axes, own))  # (K, 4 axes, 2 own axes)
        return np.einsum("kab,kb->ka", proj, half[rows])

    centre_gap = np.abs(np.einsum("kad,kd->ka", axes, d))
    overlap = radius(ii) + radius(jj) - centre_gap  # (K, 4)
    hit = np.all(overlap > 0, axis=1)
    ii, jj, d, axes, overlap = ii[hit], jj[hit], d[hit], axes[hit], overlap[hit]
    best = np.argmin(overlap, axis=1)
    k = np.arange(ii.shape[0])
    normal = axes[k, best]
    sign = np.sign(np.einsum("kd,kd->k", normal, d))
    sign[sign == 0] = 1.0
    return Contacts(ii, jj, normal * sign[:, None], overlap[k, best])


def remove_inward_speed(speed: float, heading: float, normal_out: np.ndarray) -> float:
    """The ego's speed after losing its velocity component into the body it hit.

    ``normal_out`` points away from the other body. A kinematic bicycle moves along its
    heading, so the speed left is the projection of the tangential velocity on the heading.
    """
    direction = np.array([np.cos(heading), np.sin(heading)])
    into = -float(direction @ normal_out)
    if into <= 0 or speed <= 0:
        return speed
    return speed * (1.0 - into**2)
