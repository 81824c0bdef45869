"""``plantrl render``, ``plantrl drive`` and ``plantrl scenarios``: a scene's first frame,
one episode driven by the scripted route-following plan (a smoke test of world, env,
controllers and rendering), and the scenario families, files and suites as text."""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from tqdm import tqdm

from plantrl import atomic
from plantrl.envs.actors import Behaviour, Kind, ObjectClass
from plantrl.envs.catalog import SCENES
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import how_it_ended
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenario import build, list_families, load
from plantrl.envs.scripted import route_plan
from plantrl.envs.suites import get_suite, packaged_suites


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="draw a scene's first frame to a PNG (and an episode to a GIF)")
    p.add_argument(
        "scenario", nargs="?", default="", help="a scenario file or packaged family (else --scene)"
    )
    _scene_args(p)
    p.add_argument("--out", default="scene.png")
    p.add_argument(
        "--gif", default="", help="also drive an episode with the scripted plan and write this GIF"
    )
    p.set_defaults(fn=cmd_render)

    p = sub.add_parser("drive", help="drive a scene with a scripted route-following plan")
    _scene_args(p)
    p.add_argument("--speed", type=float, default=8.0, help="scripted cruise speed, m/s")
    p.add_argument("--out", default="out/drive")
    p.add_argument("--no-gif", action="store_true", help="skip the animated GIF")
    p.set_defaults(fn=cmd_drive)

    p = sub.add_parser("scenarios", help="scenario families, files and suites")
    p.add_argument("action", choices=["list", "show", "suite"])
    p.add_argument("target", nargs="?", default="", help="a scenario file or family (show), a suite (suite)")
    p.add_argument("--seed", type=int, default=0, help="the seed to resolve random elements with (show)")
    p.add_argument("--split", default="test", help="train, val, test or probe (suite)")
    p.set_defaults(fn=cmd_scenarios)


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", default="two_way", choices=sorted(SCENES), help="scene builder")
    p.add_argument("--scene-kwargs", default="", help="builder arguments as JSON, e.g. '{\"curved\": true}'")
    p.add_argument("--seed", type=int, default=0)


def _env_config(args: argparse.Namespace) -> dict:
    if getattr(args, "scenario", None):
        return {"scenario": args.scenario}
    cfg: dict = {"scene": args.scene}
    if args.scene_kwargs:
        try:
            cfg["scene_kwargs"] = json.loads(args.scene_kwargs)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"--scene-kwargs is not valid JSON: {exc}") from None
    return cfg


def cmd_render(args: argparse.Namespace) -> int:
    written = render_scene(
        _env_config(args), seed=args.seed, out=Path(args.out), gif=Path(args.gif) if args.gif else None
    )
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def cmd_drive(args: argparse.Namespace) -> int:
    summary = drive_scripted(
        _env_config(args), seed=args.seed, speed=args.speed, out_dir=Path(args.out), gif=not args.no_gif
    )
    print(json.dumps(summary["result"], indent=2))
    print(
        f"wrote {args.out}/events.json, {args.out}/summary.md, {args.out}/final.png"
        + ("" if args.no_gif else f", {args.out}/episode.gif")
    )
    return 0


def cmd_scenarios(args: argparse.Namespace) -> int:
    if args.action == "list":
        print(list_text())
    elif args.action == "show":
        if not args.target:
            raise SystemExit("plantrl scenarios show FILE: give a scenario file or family name")
        print(show_text(args.target, args.seed))
    else:
        if not args.target:
            raise SystemExit("plantrl scenarios suite NAME --split SPLIT: give a suite name")
        print(suite_text(args.target, args.split))
    return 0


# ---------------------------------------------------------------------------- scripted drive
def _png_bytes(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    return buf.getvalue()


def _gif_bytes(frames: list[Image.Image], frame_s: float) -> bytes:
    buf = io.BytesIO()
    frames[0].save(
        buf, format="GIF", save_all=True, append_images=frames[1:], duration=int(frame_s * 1000), loop=0
    )
    return buf.getvalue()


def run_scripted(
    env: PlanTDrivingEnv, speed: float, frame_every: int = 0
) -> tuple[list[dict], list[Image.Image]]:
    """Drive the env (already reset) with the scripted plan until the episode ends; returns
    each decision's events and, every ``frame_every`` decisions, a half-size frame."""
    if not np.isfinite(speed) or speed < 0:
        raise ValueError(f"speed must be a finite number >= 0, got {speed}")
    frames: list[Image.Image] = []
    steps: list[dict] = []
    total = int(np.ceil((env.cfg.duration_s or env.scene.duration_s) / 0.25)) if env.scene else None
    with tqdm(total=total, desc="drive", unit="decision", leave=False) as bar:
        while True:
            assert env.world is not None
            _, _, terminated, truncated, info = env.step(route_plan(env.world, speed).to_action())
            steps.append(info["events"])
            if frame_every and len(steps) % frame_every == 0:
                image = env.render()
                assert image is not None
                frames.append(Image.fromarray(image).resize((image.shape[1] // 2, image.shape[0] // 2)))
            bar.update(1)
            if terminated or truncated:
                return steps, frames


def render_scene(
    config: dict[str, Any], seed: int, out: Path, gif: Path | None = None, speed: float = 8.0
) -> list[Path]:
    """The scene's first frame as a PNG; with ``gif``, also an animated GIF of an episode
    driven by the scripted plan."""
    env = PlanTDrivingEnv(config, render_mode="rgb_array")
    env.reset(seed=seed)
    image = env.render()
    assert image is not None
    written = [atomic.write_bytes(out, _png_bytes(image))]
    if gif is not None:
        _, frames = run_scripted(env, speed, frame_every=2)
        written.append(atomic.write_bytes(gif, _gif_bytes(frames, 0.5)))
    return written


def drive_scripted(config: dict[str, Any], seed: int, speed: float, out_dir: Path, gif: bool = True) -> dict:
    """Drive until the episode ends; write events.json, summary.md, final.png (and episode.gif)."""
    env = PlanTDrivingEnv(config, render_mode="rgb_array")
    env.reset(seed=seed)
    steps, frames = run_scripted(env, speed, frame_every=2 if gif else 0)
    last = steps[-1]
    collisions = [c for s in steps for c in s["collisions"]]
    post_crash = [p for s in steps for p in s["post_crash_stops"]]
    result = {
        "scene": env.scene.name if env.scene else config.get("scene"),
        "seed": seed,
        "decisions": len(steps),
        "sim_time_s": round(last["t"], 2),
        "route_length_m": round(last["route_length_m"], 1),
        "progress_m": round(last["progress_m"], 1),
        "progress_pct": round(last["progress_pct"], 1),
        "collisions": len(collisions),
        "collisions_standing": sum(c["ego_standing"] for c in collisions),
        "collision_classes": sorted({c["other_kind"] for c in collisions}),
        "post_crash_stop_m": [round(p["distance_m"], 2) for p in post_crash],
        "outside_lanes_pct": round(last["outside_lanes_pct"], 2),
        "red_lights": sum(len(s["red_lights"]) for s in steps),
        "stop_signs": sum(len(s["stop_signs"]) for s in steps),
        "failed_to_yield": sum(len(s["failed_to_yield"]) for s in steps),
        "scenario_timeouts": sum(len(s["scenario_timeouts"]) for s in steps),
        "ended_by": how_it_ended(last),
    }
    out_dir = Path(out_dir)
    atomic.write_json(out_dir / "events.json", {"result": result, "steps": steps})
    final = env.render()
    assert final is not None
    atomic.write_bytes(out_dir / "final.png", _png_bytes(final))
    if gif and frames:
        atomic.write_bytes(out_dir / "episode.gif", _gif_bytes(frames, 0.5))
    lines = [
        "# Scripted drive",
        "",
        f"Scene `{result['scene']}`, seed {seed}, cruise {speed} m/s.",
        "",
        "| metric | value |",
        "| --- | --- |",
    ]
    lines += [f"| {k} | {v} |" for k, v in result.items()]
    lines += ["", "![final frame](final.png)", ""]
    atomic.write_text(out_dir / "summary.md", "\n".join(lines))
    return {"result": result}


# ---------------------------------------------------------------------------- scenarios as text
def list_text() -> str:
    lines = ["families (packaged scenario files):"]
    for family, path in list_families():
        spec = load(path)
        summary = spec.description.strip().split(". ")[0].rstrip(".")
        lines.append(f"  {family:32s} {path.stem:34s} {summary}")
    lines.append("")
    lines.append("suites:")
    for name, suite in packaged_suites().items():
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
        f"speed limit {route.speed_limit_at(float(route.s[0])) * 3.6:.0f} km/h",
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
