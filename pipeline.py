"""``plantrl pipeline``: collect -> BC -> evaluate (expert, lane follower, BC), stage by stage.

Each stage writes into ``OUT/<stage>`` and is skipped when its output is complete, so a
killed pipeline resumes where it stopped (the stages resume inside too). The PPO, probe and
report stages join when they exist.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plantrl import atomic


@dataclass(frozen=True)
class PipelinePreset:
    collect_routes: int  # from short/train, families interleaved
    bc_preset: str
    bc_budget_min: float
    eval_routes: int | None  # from short/test; None = all 209
    workers: int = 2


PIPELINE_PRESETS = {
    "quick": PipelinePreset(collect_routes=220, bc_preset="quick", bc_budget_min=4.0, eval_routes=110),
    "cpu": PipelinePreset(collect_routes=660, bc_preset="cpu", bc_budget_min=25.0, eval_routes=None),
    "smoke": PipelinePreset(collect_routes=11, bc_preset="tiny", bc_budget_min=0.2, eval_routes=11),
}


def run_pipeline(preset_name: str, out: Path) -> dict[str, Any]:
    from plantrl.eval.benchmark import evaluate
    from plantrl.il_pretrain.bc import BCConfig, train_bc
    from plantrl.il_pretrain.collect import collect

    if preset_name not in PIPELINE_PRESETS:
        raise ValueError(f"unknown pipeline preset {preset_name!r}; known: {sorted(PIPELINE_PRESETS)}")
    p = PIPELINE_PRESETS[preset_name]
    out = Path(out)
    print(f"[1/3] collect: expert data on {p.collect_routes} short/train routes -> {out / 'data'}")
    data = collect("short", "train", out / "data", workers=p.workers, limit=p.collect_routes)
    print(f"[2/3] train-bc: preset {p.bc_preset}, budget {p.bc_budget_min} min -> {out / 'bc'}")
    bc = train_bc(out / "data", out / "bc", BCConfig(preset=p.bc_preset, budget_min=p.bc_budget_min))
    summaries = {}
    for name, driver in (
        ("expert", "expert"),
        ("lane-follower", "lane-follower"),
        ("bc", f"bc:{out / 'bc'}"),
    ):
        print(f"[3/3] evaluate {name} on short/test -> {out / 'eval' / name}")
        summaries[name] = evaluate(
            driver, "short", "test", out / "eval" / name, workers=p.workers, limit=p.eval_routes
        )
    result = {
        "data": data,
        "bc": bc,
        "eval": {
            k: {m: s[m] for m in ("ds", "rc", "success_rate", "collisions_per_km", "post_crash_m")}
            for k, s in summaries.items()
        },
    }
    atomic.write_json(out / "pipeline.json", result)
    lines = [
        "# plantrl pipeline",
        "",
        f"preset `{preset_name}`",
        "",
        "| driver | DS | RC | SR % | collisions/km | post-crash m |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for k, s in summaries.items():
        lines.append(
            f"| {k} | {s['ds']:.1f} | {s['rc']:.1f} | {s['success_rate']:.1f} | "
            f"{s['collisions_per_km']['all']:.2f} | {s['post_crash_m']:.1f} |"
        )
    lines += [
        "",
        f"data: {data['samples']} samples from {data['kept_routes']} routes; BC: {bc['epochs']} epochs",
        "",
    ]
    atomic.write_text(out / "report.md", "\n".join(lines))
    return result
