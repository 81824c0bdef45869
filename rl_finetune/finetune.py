"""``finetune(init, out, cfg)``: PPO fine-tuning of a BC PlanT, the entry point of the
``plantrl finetune`` command. One seed: one run into ``out`` (``ppo.py``). Several: one run
per seed, trained at once into ``out/seed_<n>/``, and ``out/model.pt`` made from their
weights (``soup.py``). With ``cfg.auto_focus`` the IL first drives some training routes and
the focus of the episodes is set from them, once for all seeds (``auto_focus.py``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from plantrl.rl_finetune.auto_focus import resolve_auto_focus
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import finetune_run
from plantrl.rl_finetune.soup import finetune_several


def finetune(
    init: Path,
    out: Path,
    cfg: FinetuneConfig,
    progress_bar: bool = True,
    backend: str | None = None,
    device: str = "cpu",
) -> dict[str, Any]:
    """Run (or resume) PPO fine-tuning; returns the run's summary. Several ``cfg.seeds``:
    one run per seed, all at once, and a mean of their weights (``soup.py``), the runs as
    local processes or Ray tasks (``backend``). One seed runs here; its envs go to Ray with
    ``cfg.vec_env = "ray"``. ``device``: where each learner sits (``auto``, ``cpu``, ``cuda``)."""
    cfg = resolve_auto_focus(init, out, cfg)
    if len(cfg.seeds) > 1:
        return finetune_several(init, out, cfg, progress_bar, backend, device)
    return finetune_run(init, out, cfg, progress_bar, device=device)
