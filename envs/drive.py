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
from plantrl.envs.scripted import route_plan


def _png_bytes(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(image).save(buf, format="PNG")
    return buf.getvalue()


def render_scene(config: dict[str, Any], seed: int, out: Path) -> Path:
    env = PlanTDrivingEnv(config, render_mode="rgb_array")
    env.reset(seed=seed)
    image = env.render()
    assert image is not None
    return atomic.write_bytes(out, _png_bytes(image))


def drive_scripted(config: dict[str, Any], seed: int, speed: float, out_dir: Path, gif: bool = True) -> dict:
    """Drive until the episode ends; write events.json, summary.md, final.png (and episode.gif)."""
    if not np.isfinite(speed) or speed < 0:
        raise ValueError(f"speed must be a finite number >= 0, got {speed}")
    env = PlanTDrivingEnv(config, render_mode="rgb_array")
    env.reset(seed=seed)
    frames: list[Image.Image] = []
    steps = []
    total = int(np.ceil((env.cfg.duration_s or env.scene.duration_s) / 0.25)) if env.scene else None
    with tqdm(total=total, desc="drive", unit="decision", leave=False) as bar:
        while True:
            assert env.world is not None
            _, _, terminated, truncated, info = env.step(route_plan(env.world, speed).to_action())
            steps.append(info["events"])
            if gif and len(steps) % 2 == 0:
                image = env.render()
                assert image is not None
                frames.append(Image.fromarray(image).resize((image.shape[1] // 2, image.shape[0] // 2)))
            bar.update(1)
            if terminated or truncated:
                break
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
        "ended_by": next(
            (k for k in ("completed", "route_deviation", "blocked", "timeout") if last[k]), "duration"
        ),
    }
    out_dir = Path(out_dir)
    atomic.write_json(out_dir / "events.json", {"result": result, "steps": steps})
    final = env.render()
    assert final is not None
    atomic.write_bytes(out_dir / "final.png", _png_bytes(final))
    if gif and frames:
        buf = io.BytesIO()
        frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=500, loop=0)
        atomic.write_bytes(out_dir / "episode.gif", buf.getvalue())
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
