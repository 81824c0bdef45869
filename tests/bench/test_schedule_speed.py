"""``plantrl bench schedule``: several tiny runs trained at once on the threads asked for."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow
def test_runs_train_at_once_on_the_threads_asked_for(tiny_plant_run: Path) -> None:
    tiny = [
        "--set=n_envs=2",
        "--set=vec_env=dummy",
        "--set=n_steps=16",
        "--set=batch_size=16",
        "--set=n_epochs=1",
        "--set=critic_warmup_iters=1",
    ]
    cmd = [sys.executable, "-m", "plantrl.cli", "bench", "schedule", "--init", str(tiny_plant_run)]
    done = subprocess.run(
        [*cmd, "--seeds", "3,4", "--threads", "1", "--decisions", "32", "--json", *tiny],
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["runs"] == 2 and result["seeds"] == [3, 4] and result["decisions"] == 32
    assert result["run_torch_threads"] == {"3": 1, "4": 1}
    assert result["seconds"] > 0 and all(v > 0 for v in result["run_decisions_per_s"].values())
    refused = subprocess.run([*cmd, "--threads", "0"], capture_output=True, text=True)
    assert refused.returncode != 0 and "--threads must be at least 1" in refused.stderr
