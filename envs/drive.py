"""Drive one episode with the scripted route-following plan and summarise it: the main job
until learned drivers exist, and a smoke test of world, env, controllers and rendering."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from tqdm import tqdm

from plantrl import atomic
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import how_it_ended
from plantrl.envs.scripted import route_plan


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
