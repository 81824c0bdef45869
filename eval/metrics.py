"""Suite metrics from per-route results (``envs/scoring.py``): the mean of DS, RC, IS and
NDS over routes, of the min-speed factor and of the outside-lanes percentage; the mean
min-speed percentage over all scored checkpoints and how many fell below 100 %; the success
rate in percent, collisions per km by class (all counted
collisions over all driven km), the mean ``post_crash_m`` over all collisions, and the same
keys per family; and the paired bootstrap interval of a DS difference.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from plantrl.envs.scoring import COLLISION_CLASSES, RouteResult


def summarise(results: list[RouteResult]) -> dict[str, Any]:
    """Suite metrics, overall and per family (the same keys in both)."""
    out = _summary(results)
    families = sorted({r.family for r in results})
    out["per_family"] = {f: _summary([r for r in results if r.family == f]) for f in families}
    return out


def _summary(results: list[RouteResult]) -> dict[str, Any]:
    if not results:
        raise ValueError("no routes to summarise")
    km = sum(r.driven_m for r in results) / 1000.0
    per_km: dict[str, float] = {}
    for cls in COLLISION_CLASSES:
        n = sum(r.collisions.get(cls, 0) for r in results)
        per_km[cls] = n / km if km > 0 else 0.0
    per_km["all"] = sum(per_km[c] for c in COLLISION_CLASSES)
    post = [d for r in results for d in r.post_crash_m]
    standing_hits = [r.into_standing_vehicles for r in results if r.into_standing_vehicles is not None]
    checkpoints = [p for r in results for p in r.min_speed_pct]
    lines = [r.line_offset_m for r in results if r.line_offset_m is not None]
    return {
        "routes": len(results),
        "ds": float(np.mean([r.ds for r in results])),
        "rc": float(np.mean([r.rc for r in results])),
        "is": float(np.mean([r.is_ for r in results])),
        "nds": float(np.mean([r.nds for r in results])),
        "min_speed_factor": float(np.mean([r.min_speed_factor for r in results])),
        # Bench2Drive's DS has no minimum-speed test; the factor is never 0 (0.7 per checkpoint at worst)
        "ds_without_min_speed": float(np.mean([r.ds / r.min_speed_factor for r in results])),
        # the scored checkpoints: the mean percentage, and how many fell below 100 %
        "min_speed_pct": float(np.mean(checkpoints)) if checkpoints else 100.0,
        "min_speed_infractions": int(sum(p < 100.0 for p in checkpoints)),
        "outside_lanes_pct": float(np.mean([r.outside_lanes_pct for r in results])),
        "success_rate": 100.0 * float(np.mean([r.success for r in results])),
        "collisions_per_km": per_km,
        "post_crash_m": float(np.mean(post)) if post else 0.0,
        "collisions": int(sum(sum(r.collisions.values()) for r in results)),
        # None when a route lacks it (RouteResult.into_standing_vehicles)
        "into_standing_vehicles": int(sum(standing_hits)) if len(standing_hits) == len(results) else None,
        "red_lights": int(sum(r.red_lights for r in results)),
        "stop_signs": int(sum(r.stop_signs for r in results)),
        "failed_to_yield": int(sum(r.failed_to_yield for r in results)),
        "scenario_timeouts": int(sum(r.scenario_timeouts for r in results)),
        # the mean of the routes' median offsets from the route (m, left +); None when a route lacks it
        "line_offset_m": float(np.mean(lines)) if len(lines) == len(results) else None,
        "driven_km": km,
    }


def paired_bootstrap(
    a: Mapping[tuple[str, int], float],
    b: Mapping[tuple[str, int], float],
    samples: int = 10_000,
    seed: int = 0,
) -> dict[str, Any]:
    """Mean difference a - b over the shared (scenario, seed) pairs and its 95 % bootstrap
    interval (resampling pairs)."""
    keys = sorted(set(a) & set(b))
    if len(keys) < 2:
        raise ValueError(f"a paired comparison needs at least 2 shared routes, got {len(keys)}")
    diff = np.array([a[k] - b[k] for k in keys])
    rng = np.random.default_rng(seed)
    means = diff[rng.integers(0, diff.size, size=(samples, diff.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return {"pairs": len(keys), "mean_diff": float(diff.mean()), "ci_low": float(lo), "ci_high": float(hi)}
