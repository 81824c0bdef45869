"""``plantrl pipeline``: collect -> BC with DAgger rounds -> PPO -> evaluate (expert, lane follower, BC, PPO)
-> probes -> report, stage by stage.

Each stage writes into ``OUT/<stage>`` and is skipped when its output is complete, so a
killed pipeline resumes where it stopped (collection, BC, PPO and evaluation resume inside
too; the probes rerun as a whole). The result: ``OUT/report.md`` and
``OUT/eval/{expert,lane-follower,bc,ppo,ppo-nomap}/summary.json`` (``ppo-nomap``: the PPO
model with its crash map at identity, what PlanT's weights learned apart from the map); and
``OUT/timings.json``, the seconds of each stage summed over resumes.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plantrl import atomic
from plantrl.eval.closed_loop import evaluate
from plantrl.eval.probes import PROBES, run_probes
from plantrl.eval.report import write_report
from plantrl.il_pretrain.bc import BCConfig
from plantrl.il_pretrain.collect import collect
from plantrl.il_pretrain.dagger import DAggerConfig, train_dagger
from plantrl.rl_finetune.finetune import finetune
from plantrl.rl_finetune.finetune_config import FinetuneConfig


@dataclass(frozen=True)
class PipelinePreset:
    collect_routes: int  # from short/train, families interleaved
    model_preset: str
    path_base: str  # ModelConfig.path_base of the BC model (and so of PPO's)
    bc_budget_min: float  # training minutes over BC and its DAgger rounds
    # optimizer steps per stage (BC, then each round) instead of the budget (): a timed budget
    # rounds to whole epochs, so the same command's step counts, and its model, vary by run
    bc_stage_steps: tuple[int, ...]
    dagger_rounds: int
    dagger_routes: int  # short/train routes the learner drives per round (the first of the data's)
    ppo_decisions: int  # PPO env steps
    ppo_lr: float  # FinetuneConfig.lr, the actor's rate (decaying to 0)
    ppo_eval_every: int  # iterations between closed-loop evaluations on short/val (0: none)
    # FinetuneConfig.crash_injection (the share of PPO training episodes given one crash) and
    # crash_lr: 12 iterations need every episode's crash and a faster map to learn the stop
    ppo_crash_injection: float
    ppo_crash_lr: float
    # FinetuneConfig.critic_warmup_iters: the iterations the actor (here the crash map) waits
    # for the fresh critic
    ppo_critic_warmup_iters: int
    eval_routes: int | None  # from short/test; None = all 209
    probe_seeds: int | None  # probe seeds per probe; None = all 5
    workers: int = 2
    ppo_n_steps: int = 128
    # One PPO run per seed and their greedy soup on short/val (FinetuneConfig.seeds, soup)
    ppo_seeds: tuple[int, ...] = (0,)


PIPELINE_PRESETS = {
    # under 15 min on 2 cores for scripts/main.sh from a fresh clone, setup included (README)
    "quick": PipelinePreset(
        collect_routes=220,
        model_preset="quick",
        # this BC scraped InvadingTurn's fence (which no token shows) on every route with
        # "none", and a slowed ego scrapes it more often; "route_shape" keeps off it, and then
        # PPO's crash map learns the stop (docs/ppo.md, "The crash response in 12 iterations")
        path_base="route_shape",
        bc_budget_min=3.5,  # not used: the steps are fixed
        # about 3 min of training here, which keeps the main job (13 min) clear of 15
        bc_stage_steps=(444, 560),
        dagger_rounds=1,
        dagger_routes=66,  # 6 per family
        ppo_decisions=6144,
        # 10x the cpu preset's rate: nine runs from three BC models scored DS +2.8 and 5.4
        # collisions fewer than their BC on short/val on average, the best mean DS of five
        # settings, where the crash map alone (PlanT's weights held) left both as BC had them
        # (docs/ppo.md, "The main job")
        ppo_lr=1e-4,
        ppo_eval_every=0,
        ppo_crash_injection=1.0,
        ppo_crash_lr=1.0,
        # with a 2-iteration warm-up the 10 left learned the stop in 11 of 12 runs from four BC
        # models, with 5 in 3 of 5 (docs/ppo.md, "The critic warm-up in 12 iterations")
        ppo_critic_warmup_iters=2,
        eval_routes=66,  # 6 per family
        probe_seeds=2,
        # runs from one BC model end far apart (short/val DS 62.5 to 69.2 from one BC of 66.2);
        # the greedy soup picks on short/val; the two more runs and the soup cost about 3 min
        ppo_seeds=(0, 1, 2),
    ),
    "cpu": PipelinePreset(
        collect_routes=660,
        model_preset="cpu",
        path_base="none",
        bc_budget_min=30.0,
        bc_stage_steps=(),
        dagger_rounds=2,
        dagger_routes=660,
        ppo_decisions=92_160,
        ppo_lr=1e-5,
        ppo_eval_every=15,
        ppo_crash_injection=0.5,
        ppo_crash_lr=0.5,
        ppo_critic_warmup_iters=5,
        eval_routes=None,
        probe_seeds=None,
        ppo_seeds=(10, 11, 12),
    ),
    "smoke": PipelinePreset(
        collect_routes=11,
        model_preset="tiny",
        path_base="route_shape",  # quick's, so that the tests cover the override
        bc_budget_min=0.2,
        bc_stage_steps=(),
        dagger_rounds=1,
        dagger_routes=11,
        ppo_decisions=64,
        ppo_lr=1e-4,  # quick's
        ppo_eval_every=0,
        ppo_crash_injection=1.0,
        ppo_crash_lr=1.0,
        ppo_critic_warmup_iters=2,
        eval_routes=11,
        probe_seeds=1,
        ppo_n_steps=32,
    ),
}
STAGES = 6


def _stage(k: int, text: str) -> None:
    print(f"[{k}/{STAGES}] {text}", flush=True)


class StageClock:
    """Wall seconds per stage, summed over every run of one pipeline folder, in
    ``OUT/timings.json`` (rewritten after each stage): a pipeline resumed across sessions
    still gets its end-to-end time. The file names the stage in progress, so a run that
    reads it back finds an attempt that was killed part-way; the seconds of such an attempt
    are lost (its kept work is not redone), and ``interrupted`` lists the stage, so that the
    total is known to be short."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / "timings.json"
        self.record: dict[str, Any] = {"seconds": {}, "runs": 0, "interrupted": []}
        if self.path.exists():
            try:
                record = json.loads(self.path.read_text())
            except json.JSONDecodeError as e:
                raise ValueError(f"{self.path}: not JSON ({e})") from e
            if not isinstance(record, dict) or not {"seconds", "runs", "interrupted"} <= record.keys():
                raise ValueError(f"{self.path}: not a pipeline timings file (seconds, runs, interrupted)")
            self.record = record
        running = self.record.pop("running", None)
        if running is not None:
            self.record["interrupted"].append(running)
        self.record["runs"] += 1
        atomic.write_json(self.path, self.record)

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        atomic.write_json(self.path, {**self.record, "running": name})
        start = time.perf_counter()
        yield
        seconds = self.record["seconds"]
        seconds[name] = round(seconds.get(name, 0.0) + time.perf_counter() - start, 1)
        self.record["total_s"] = round(sum(seconds.values()), 1)
        atomic.write_json(self.path, self.record)


def run_pipeline(preset_name: str, out: Path) -> dict[str, Any]:
    if preset_name not in PIPELINE_PRESETS:
        raise ValueError(f"unknown pipeline preset {preset_name!r}; known: {sorted(PIPELINE_PRESETS)}")
    p = PIPELINE_PRESETS[preset_name]
    out = Path(out)
    clock = StageClock(out)
    _stage(1, f"collect: expert data on {p.collect_routes} short/train routes -> {out / 'data'}")
    with clock.stage("collect"):
        data = collect("short", "train", out / "data", workers=p.workers, limit=p.collect_routes)
    training = (
        f"{', '.join(map(str, p.bc_stage_steps))} optimizer steps"
        if p.bc_stage_steps
        else f"{p.bc_budget_min} min of training"
    )
    _stage(
        2,
        f"dagger: model preset {p.model_preset} (path base {p.path_base}), "
        f"{p.dagger_rounds} DAgger round(s), {training} -> {out / 'bc'}",
    )
    dagger_cfg = DAggerConfig(
        rounds=p.dagger_rounds,
        budget_min=p.bc_budget_min,
        stage_steps=p.bc_stage_steps,
        routes=p.dagger_routes,
        workers=p.workers,
    )
    with clock.stage("dagger"):
        dagger = train_dagger(
            out / "data",
            out / "bc",
            BCConfig(model_preset=p.model_preset),
            dagger_cfg,
            model_overrides={"path_base": p.path_base},
        )
    bc = dagger["stages"][-1]["train"]
    runs = f"{len(p.ppo_seeds)} runs, their greedy soup" if len(p.ppo_seeds) > 1 else "one run"
    _stage(3, f"finetune: PPO for {p.ppo_decisions} decisions ({runs}) -> {out / 'ppo'}")
    ppo_cfg = FinetuneConfig(
        total_decisions=p.ppo_decisions,
        n_steps=p.ppo_n_steps,
        eval_every=p.ppo_eval_every,
        batch_size=min(256, p.ppo_n_steps * 4),
        seeds=p.ppo_seeds,
        lr=p.ppo_lr,
        crash_injection=p.ppo_crash_injection,
        crash_lr=p.ppo_crash_lr,
        critic_warmup_iters=p.ppo_critic_warmup_iters,
    )
    with clock.stage("finetune"):
        ppo = finetune(out / "bc", out / "ppo", ppo_cfg)
    summaries = {}
    drivers = {
        "expert": "expert",
        "lane-follower": "lane-follower",
        "bc": f"bc:{out / 'bc'}",
        "ppo": f"ppo:{out / 'ppo'}",
        # what PlanT's weights learned apart from the two-number crash map
        "ppo-nomap": f"ppo-nomap:{out / 'ppo'}",
    }
    for name, driver in drivers.items():
        _stage(4, f"evaluate {name} on short/test -> {out / 'eval' / name}")
        with clock.stage(f"evaluate {name}"):
            summaries[name] = evaluate(
                driver, "short", "test", out / "eval" / name, workers=p.workers, limit=p.eval_routes
            )
    probed = {name: d for name, d in drivers.items() if name != "lane-follower"}
    _stage(5, f"probes: {len(PROBES)} analyses, {' vs '.join(probed)} -> {out / 'probes'}")
    probes_done = out / "probes" / "done.json"
    with clock.stage("probes"):
        if not probes_done.exists():
            run_probes(list(PROBES), list(probed.values()), out / "probes", p.probe_seeds)
            atomic.write_json(probes_done, {"seeds": p.probe_seeds})
    _stage(6, f"report -> {out / 'report.md'}")
    epochs = sum(st["train"]["epochs"] for st in dagger["stages"])
    preamble = (
        f"Pipeline preset `{preset_name}`: data {data['samples']} samples from {data['kept_routes']} routes; "
        f"BC `{p.model_preset}` (path base `{p.path_base}`) with {p.dagger_rounds} DAgger round(s), "
        f"{epochs:.1f} epochs in all; PPO {ppo['decisions']} decisions "
        f"({ppo['iterations']} iterations), {runs}."
    )
    with clock.stage("report"):
        write_report(
            [out / "eval" / n for n in drivers], out / "probes", out / "report.md", preamble=preamble
        )
    result = {
        "preset": preset_name,
        "data": data,
        "bc": bc,
        "ppo": {k: v for k, v in ppo.items() if k not in ("param_drift", "members")},
        "eval": {
            k: {m: s[m] for m in ("ds", "rc", "success_rate", "collisions_per_km", "post_crash_m")}
            for k, s in summaries.items()
        },
        # summed over every run of this folder, so a resumed pipeline's are its whole cost
        "seconds": clock.record["seconds"],
        "total_s": clock.record["total_s"],
        "interrupted": clock.record["interrupted"],
    }
    atomic.write_json(out / "pipeline.json", result)
    return result
