"""Behaviour cloning with DAgger rounds (Ross et al., 2011): train on the expert's data, let
the model drive the same training routes while the expert labels every state it reaches,
train on everything so far, repeat.

Why: a BC model trained only on the expert's states drifts closed-loop into states the
expert never visited (creeping up to an obstacle it should have started to pass, standing
behind it, hugging a fence after a wide swerve) and has no label for them. On `short` the
`cpu` BC model failed every bypass family this way (docs/plant.md). The expert is
privileged and can label any state, so the remedy costs only the learner's rollouts.

The time budget is training time: ``first_share`` of it for BC from scratch on the expert
data, the rest split evenly over the rounds, each of which fine-tunes the previous round's
weights on the aggregated data (a fresh optimizer, the same recipe). A stage gets its share
of what the earlier stages left: time that one did not use (it rounds down to whole epochs)
or overran goes to or comes from the later ones. Collection is not counted in it. Layout
of a run folder::

    RUN/round_0/            BC on the expert data (a train-bc run folder)
    RUN/data_round_K/       the learner of round K-1 driving, labelled by the expert
    RUN/round_K/            fine-tuned on the expert data and data_round_1..K
    RUN/model.pt            the last round's model (what ``evaluate --driver bc:RUN`` reads)
    RUN/dagger.json         per stage: validation metrics, samples, seconds

Every stage resumes (train-bc and collect do), so a killed run continues where it stopped.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plantrl import atomic
from plantrl.il_pretrain.bc import BCConfig, train_bc
from plantrl.il_pretrain.collect import collect, recorded_split
from plantrl.policies.plant import model_preset


@dataclass(frozen=True)
class DAggerConfig:
    rounds: int = 2  # one round fewer scores lower (docs/plant.md, "Alternatives measured")
    budget_min: float = 30.0  # training minutes over all stages; its rollouts come on top
    first_share: float = 0.4  # of the budget for BC on the expert data alone (all of it with 0 rounds)
    suite: str = "short"  # the routes the learner drives: the expert data's own suite and split
    split: str = "train"
    routes: int | None = None  # the first N routes of the split per round (None: all)
    workers: int = 2  # rollout processes: one per core
    backend: str | None = None  # the rounds' rollouts: "local" or "ray" (None: RAY_ADDRESS decides)
    # Optimizer steps per stage (BC, then each round) instead of the timed budget, to repeat
    # a run's step counts (its dagger.json lists them) on another seed or base.
    stage_steps: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if self.rounds < 0 or self.budget_min <= 0 or not 0 < self.first_share <= 1:
            raise ValueError("DAggerConfig: rounds >= 0, budget_min > 0 and first_share in (0, 1]")
        if self.stage_steps and (len(self.stage_steps) != self.rounds + 1 or min(self.stage_steps) < 1):
            raise ValueError(
                f"DAggerConfig.stage_steps needs {self.rounds + 1} counts >= 1 (BC and {self.rounds} "
                f"rounds), got {self.stage_steps}"
            )

    def stage_budgets(self) -> list[float]:
        """The planned minutes per stage (BC, then each round), before any has run."""
        if self.rounds == 0:
            return [self.budget_min]
        rest = (1 - self.first_share) * self.budget_min / self.rounds
        return [self.first_share * self.budget_min] + [rest] * self.rounds

    def stage_budget(self, k: int, spent_min: float) -> float:
        """Minutes for stage ``k`` once the stages before it trained ``spent_min``: its share
        of what is left. At least a quarter of its planned minutes, so that an earlier
        overrun (another job slowing the machine) cannot leave a round without training."""
        planned = self.stage_budgets()
        left = self.budget_min - spent_min
        return max(left * planned[k] / sum(planned[k:]), 0.25 * planned[k])


def train_dagger(
    expert_data: Path,
    run_dir: Path,
    bc: BCConfig,
    cfg: DAggerConfig,
    model_overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    run_dir = Path(run_dir)
    origin = recorded_split(Path(expert_data))
    if origin is not None and origin != (cfg.suite, cfg.split):
        raise ValueError(
            f"{expert_data}: expert data of {origin[0]}/{origin[1]}, but the DAgger rounds would drive "
            f"{cfg.suite}/{cfg.split}; give the data's suite and split"
        )
    with atomic.hold(run_dir):  # creates it
        log_path = run_dir / "dagger.json"
        log: dict[str, Any] = {"dagger": dataclasses.asdict(cfg), "bc": dataclasses.asdict(bc), "stages": []}
        # seconds that earlier sessions spent on the stages they finished: a resume adds to them
        earlier = json.loads(log_path.read_text())["stages"] if log_path.exists() else []
        spent = {(s["round"], key): s[key] for s in earlier for key in ("collect_s", "train_s") if key in s}
        datasets = [Path(expert_data)]
        # a map-token model reads rasters, so its rounds record them as its expert data does
        map_raster = model_preset(bc.model_preset, **(model_overrides or {})).map_token
        trained_s = 0.0  # by the stages before this one
        for k in range(cfg.rounds + 1):
            budget = cfg.stage_budget(k, trained_s / 60)
            stage: dict[str, Any] = {"round": k, "budget_min": round(budget, 3)}
            init = None
            if k > 0:
                learner = run_dir / f"round_{k - 1}" / "model.pt"
                data_dir = run_dir / f"data_round_{k}"
                print(f"[dagger] round {k}: {learner} drives, the expert labels -> {data_dir}", flush=True)
                t0 = time.perf_counter()
                stage["collect"] = collect(
                    cfg.suite,
                    cfg.split,
                    data_dir,
                    workers=cfg.workers,
                    limit=cfg.routes,
                    learner=learner,
                    map_raster=map_raster,
                    backend=cfg.backend,
                )
                stage["collect_s"] = spent.get((k, "collect_s"), 0.0) + time.perf_counter() - t0
                datasets.append(data_dir)
                init = learner
            print(f"[dagger] round {k}: train-bc on {len(datasets)} dataset(s), {budget:.1f} min", flush=True)
            t0 = time.perf_counter()
            stage["train"] = train_bc(
                list(datasets),
                run_dir / f"round_{k}",
                dataclasses.replace(
                    bc, budget_min=budget, epochs=None, steps=cfg.stage_steps[k] if cfg.stage_steps else None
                ),
                model_overrides=model_overrides,
                init=init,
            )
            # a stage killed before it finished loses the time of that try
            stage["train_s"] = spent.get((k, "train_s"), 0.0) + time.perf_counter() - t0
            trained_s += stage["train_s"]
            log["stages"].append(stage)
            atomic.write_json(log_path, log)
        final = run_dir / f"round_{cfg.rounds}" / "model.pt"
        atomic.write_bytes(run_dir / "model.pt", final.read_bytes())
        return log
