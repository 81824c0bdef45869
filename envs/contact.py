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


def candidate_pairs(
    position: np.ndarray, reach: np.ndarray, rows: np.ndarray, moving: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of ``rows`` whose circumscribed circles may touch, at least one of them moving.

    Sweep and prune along the axis of larger spread: sort by that coordinate and pair each
    row with the following rows within twice the largest reach. Near-linear on roads.
    """
    if rows.size < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    p = position[rows]
    axis = 0 if np.ptp(p[:, 0]) >= np.ptp(p[:, 1]) else 1
    order = np.argsort(p[:, axis], kind="stable")
    key = p[order, axis]
    sorted_rows = rows[order]
    window = 2.0 * float(reach[rows].max())
    hi = np.searchsorted(key, key + window, side="right")
    count = hi - np.arange(rows.size) - 1
    total = int(count.sum())
    if total == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    first = np.repeat(np.arange(rows.size), count)
    # offsets 1..count[i] for each i, flattened
    step = np.arange(total) - np.repeat(np.cumsum(count) - count, count) + 1
    i, j = sorted_rows[first], sorted_rows[first + step]
    keep = moving[i] | moving[j]
    return i[keep], j[keep]


def find_contacts(
    position: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    pairs: tuple[np.ndarray, np.ndarray],
) -> Contacts:
    """Overlapping boxes among the candidate pairs ``(i[k], j[k])``.

    Broad phase: circumscribed circles. Narrow phase: the separating-axis test on the four
    box axes, written with the heading difference; the axes of the first box go first,
    since they reject most side-by-side cars.
    """
    empty = np.zeros(0, dtype=np.int64)
    none = Contacts(empty, empty, np.zeros((0, 2)), np.zeros(0))
    ii, jj = pairs
    if ii.size == 0:
        return none
    half_diag = 0.5 * np.hypot(length, width)
    d = position[ii] - position[jj]
    reach = half_diag[ii] + half_diag[jj]
    close = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= reach * reach
    if not close.any():
        return none
    ii, jj, d = ii[close], jj[close], d[close]
    hi, hj = heading[ii], heading[jj]
    ci, si = np.cos(hi), np.sin(hi)
    cd, sd = np.abs(np.cos(hi - hj)), np.abs(np.sin(hi - hj))
    li, wi, lj, wj = length[ii] / 2, width[ii] / 2, length[jj] / 2, width[jj] / 2
    dx, dy = d[:, 0], d[:, 1]
    # overlap of the projections on the axes forward_i, left_i, then forward_j, left_j
    o1 = li + lj * cd + wj * sd - np.abs(dx * ci + dy * si)
    o2 = wi + lj * sd + wj * cd - np.abs(dy * ci - dx * si)
    hit = (o1 > 0) & (o2 > 0)
    if not hit.any():
        return none
    ii, jj, o1, o2, ci, si, cd, sd, dx, dy = (x[hit] for x in (ii, jj, o1, o2, ci, si, cd, sd, dx, dy))
    li, wi, lj, wj = length[ii] / 2, width[ii] / 2, length[jj] / 2, width[jj] / 2
    cj, sj = np.cos(heading[jj]), np.sin(heading[jj])
    o3 = lj + li * cd + wi * sd - np.abs(dx * cj + dy * sj)
    o4 = wj + li * sd + wi * cd - np.abs(dy * cj - dx * sj)
    hit = (o3 > 0) & (o4 > 0)
    if not hit.any():
        return none
    ii, jj = ii[hit], jj[hit]
    overlap = np.stack([o1[hit], o2[hit], o3[hit], o4[hit]], 1)
    ci, si, cj, sj, dx, dy = ci[hit], si[hit], cj[hit], sj[hit], dx[hit], dy[hit]
    axes = np.stack(
        [np.stack([ci, si], -1), np.stack([-si, ci], -1), np.stack([cj, sj], -1), np.stack([-sj, cj], -1)],
        axis=1,
    )  # (K, 4, 2)
    best = np.argmin(overlap, axis=1)
    k = np.arange(ii.shape[0])
    normal = axes[k, best]
    sign = np.sign(normal[:, 0] * dx + normal[:, 1] * dy)
    sign[sign == 0] = 1.0
    return Contacts(ii, jj, normal * sign[:, None], overlap[k, best])


def remove_inward_speed(speed: float, motion_angle: float, normal_out: np.ndarray) -> float:
    """The ego's speed after losing its velocity component into the body it hit.

    ``normal_out`` points away from the other body. A kinematic bicycle moves along
    ``motion_angle`` (heading plus slip angle), so the speed left is the projection of the
    tangential velocity on that direction: nose-first into a wall with the wheel straight
    leaves nothing, with the wheel turned the car can still creep round.
    """
    direction = np.array([np.cos(motion_angle), np.sin(motion_angle)])
    into = -float(direction @ normal_out)
    if into <= 0 or speed <= 0:
        return speed
    return speed * (1.0 - into**2)
