"""One episode of one driver, decision by decision: what to read when a benchmark number
needs explaining (why a route ended where it did, what the car did before a collision).

``trace_route(driver, scenario, seed)`` returns one row per decision, taken after it: time,
the ego's lateral offset from its route (positive: left of it; read 2.5 m ahead), speed,
the plan's target speed, the ``collided`` flag the env sends after a crash, route
progress, the nearest object tokens and the collisions of that decision. ``plantrl trace``
prints them as a table and can write them as CSV.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from plantrl import atomic
from plantrl.envs.actors import ObjectClass
from plantrl.eval.closed_loop import episode

NEAREST = 3  # object tokens per row (the observation sorts them nearest first)
COLUMNS = ("t", "offset_m", "speed", "target_speed", "collided", "progress_m", "nearest", "collisions")


def _nearest(obs: dict[str, Any]) -> str:
    """The first tokens as ``class@(x, y) speed``, in the ego frame (m, m/s)."""
    objects, classes = obs["objects"], obs["object_class"]
    parts = []
    for i in range(min(NEAREST, int((classes > 0).sum()))):
        x, y, _, v = (float(objects[i, k]) for k in range(4))
        parts.append(f"{ObjectClass(int(classes[i])).name.lower()}@({x:.1f}, {y:+.1f}) {v:.1f}")
    return "; ".join(parts)


def trace_route(driver_spec: str, scenario: str, seed: int) -> list[dict[str, Any]]:
    """The episode ``run_route`` scores (``benchmark.episode``), one row per decision."""
    rows = []
    for env, obs, info in episode(driver_spec, scenario, seed):
        assert env.world is not None and env.last_plan is not None
        events = info["events"]
        e = env.world.ego
        rows.append(
            {
                "t": round(float(info["t"]), 2),
                # minus the ego-frame y of the route's first point, 2.5 m ahead: the ego's
                # offset from its route on a straight (a bend or a yawed ego adds to it)
                "offset_m": round(-float(obs["route"][0, 1]), 2) + 0.0,  # + 0.0: no "-0.0"
                "speed": round(float(env.world.actors.speed[e]), 2),
                "target_speed": round(float(env.last_plan.target_speed), 2),
                "collided": int(obs["collided"][0] > 0.5),
                "progress_m": round(float(events["progress_m"]), 1),
                "nearest": _nearest(obs),
                "collisions": "; ".join(
                    f"{c['other_class']} at {c['impact_speed']:.1f} m/s" for c in events["collisions"]
                ),
            }
        )
    return rows


def table(rows: list[dict[str, Any]], every: int = 1) -> str:
    """Every ``every``-th row, and every row with a collision, as fixed-width text."""
    head = (
        f"{'t s':>6} {'offset m':>8} {'v m/s':>6} {'target':>6} {'crash':>5} {'progress':>8}"
        "  nearest tokens: class@(x, y) speed"
    )
    lines = [head]
    for k, r in enumerate(rows):
        if k % max(1, every) and not r["collisions"]:
            continue
        tail = r["nearest"] + (f"  COLLISION {r['collisions']}" if r["collisions"] else "")
        lines.append(
            f"{r['t']:6.2f} {r['offset_m']:+8.2f} {r['speed']:6.2f} {r['target_speed']:6.2f} "
            f"{r['collided']:5d} {r['progress_m']:8.1f}  {tail}"
        )
    return "\n".join(lines)


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    atomic.write_text(Path(path), buf.getvalue())


def summary_line(rows: list[dict[str, Any]]) -> str:
    speeds = np.array([r["speed"] for r in rows])
    hits = sum(1 for r in rows if r["collisions"])
    return (
        f"{len(rows)} decisions, {rows[-1]['t']:.1f} s, progress {rows[-1]['progress_m']:.1f} m, "
        f"mean speed {speeds.mean():.2f} m/s, decisions with a collision: {hits}"
    )
