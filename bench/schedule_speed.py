"""``plantrl bench schedule``: the wall time of several PPO runs trained at once from one
model, each learner on a given number of torch threads.

The runs go through the code ``plantrl finetune`` trains several seeds with
(``soup.train_at_once``), into a temporary folder, without periodic evaluations and without
the soup. On a machine with few cores the learners' threads decide the time: learners that
hold more threads in all than the machine has cores spin against each other. One seed at a
time gives the time of one run; three runs one after another take three times that.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import start_run_folder
from plantrl.rl_finetune.soup import member_summaries, train_at_once


def run(init: Path, cfg: FinetuneConfig, threads: int) -> dict[str, Any]:
    """Train the runs of ``cfg.seeds`` at once from ``init`` (a BC run folder or a PlanT
    checkpoint) on ``threads`` learner threads each; returns the wall time from the first
    start to the last end and each run's decisions per second."""
    if threads < 1:
        raise ValueError(f"bench schedule: --threads must be at least 1, got {threads}")
    cfg = dataclasses.replace(cfg, eval_every=0)
    with tempfile.TemporaryDirectory(prefix="plantrl-bench-schedule-") as tmp:
        out = Path(tmp)
        ckpt = start_run_folder(init, out, cfg)
        start = time.perf_counter()
        train_at_once(ckpt, out, cfg, threads, progress_bar=False)
        wall = time.perf_counter() - start
        members = member_summaries(out, cfg.seeds)
    return {
        "init": str(init),
        "runs": len(cfg.seeds),
        "seeds": list(cfg.seeds),
        "decisions": cfg.total_decisions,  # per run
        "learner_threads": threads,
        "seconds": wall,
        "run_decisions_per_s": {str(s): m["decisions_per_s"] for s, m in members.items()},
        "run_torch_threads": {str(s): m["torch_threads"] for s, m in members.items()},
    }
