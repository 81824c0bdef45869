"""Text for ``plantrl scenarios list | show | suite``."""

from __future__ import annotations

import numpy as np

from plantrl.envs.actors import Behaviour, Kind, ObjectClass
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenario import build, list_families, load
from plantrl.envs.suites import SUITES, get_suite


def list_text() -> str:
    lines = ["families (packaged scenario files):"]
    for family, path in list_families():
        spec = load(path)
        summary = spec.description.strip().split(". ")[0].rstrip(".")
        lines.append(f"  {family:32s} {path.stem:34s} {summary}")
    lines.append("")
    lines.append("suites:")
    for name, suite in SUITES.items():
        counts = ", ".join(f"{k} {v * len(suite.scenarios)}" for k, v in suite.per_scenario.items())
        lines.append(f"  {name:8s} {len(suite.scenarios)} scenarios; pairs: {counts}")
    return "\n".join(lines)


def show_text(target: str, seed: int) -> str:
    spec = load(target)
    scene = build(spec, np.random.default_rng(seed))
    table = LaneTable.from_network(scene.network)
    route = scene.route(table)
    a = scene.actors
    lines = [
        f"scenario {spec.name} (family {spec.family}) from {spec.source}, seed {seed}: valid",
        f"road: {spec.road['type']}, {table.n} lanes in the network; "
        f"speed limit {spec.speed_limit_kmh:g} km/h",
        f"route: {len(scene.route_lanes)} lane(s), {route.length:.1f} m; duration {scene.duration_s:g} s",
        f"bypass zones (lane-sequence m): {[(round(x, 1), round(y, 1)) for x, y in scene.bypass]}",
        f"{len(a)} actors:",
        f"  {'row':>4s} {'kind':14s} {'class':12s} {'behaviour':9s} {'x':>8s} {'y':>8s} "
        f"{'yaw':>6s} {'speed':>6s}  tag",
    ]
    for row in range(len(a)):
        kind = Kind(int(a.kind[row])).name.lower()
        cls = ObjectClass(int(a.cls[row])).name.lower()
        behaviour = Behaviour(int(a.behaviour[row])).name.lower()
        x, y = a.position[row]
        lines.append(
            f"  {row:4d} {kind:14s} {cls:12s} {behaviour:9s} {x:8.1f} {y:8.1f} "
            f"{np.degrees(a.heading[row]):6.1f} {a.speed[row]:6.1f}  {a.tag[row]}"
        )
    r = scene.rules
    lines.append(
        f"rules: {len(r.stop_lines)} stop lines, {len(r.crossings)} crossings, {len(r.cut_ins)} cut-ins, "
        f"{len(r.zones)} zones, {len(r.spawns)} spawners"
    )
    return "\n".join(lines)


def suite_text(name: str, split: str) -> str:
    return "\n".join(f"{scenario} {seed}" for scenario, seed in get_suite(name).pairs(split))
