"""``train-bc`` under ``torchrun`` with two CPU ranks (gloo) follows the loss curve of one
process with the same global batch."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from plantrl.il_pretrain.collect import collect
from plantrl.il_pretrain.distributed import Ranks
from plantrl.policies.plant import resolve_device

TERMS = ("bc/loss", "bc/waypoints_l1", "bc/path_l1", "bc/forecast_ce")


def _curve(run: Path) -> dict[str, list[tuple[int, float]]]:
    events = EventAccumulator(str(run / "tb"))
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in (*TERMS, "bc/val_loss")}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_one_process_is_one_rank_and_shards_split_a_batch() -> None:
    one = Ranks()
    assert one.main and not one.distributed
    idx = torch.arange(7)
    assert torch.equal(one.shard(idx), idx) and one.broadcast_int(5) == 5
    parts = [Ranks(r, 2).shard(idx) for r in range(2)]
    assert torch.equal(torch.cat(parts), idx) and [len(p) for p in parts] == [4, 3]


@pytest.mark.slow
def test_two_ranks_follow_the_single_process_loss_curve(tmp_path: Path) -> None:
    data = tmp_path / "data"
    collect("short", "train", data, workers=2, limit=4)
    # batches of 29 split 15 + 14 over the two ranks (380 training samples: the last batch of
    # an epoch, 3, splits 2 + 1), so each rank's loss must be weighed by its share
    args = ["train-bc", "--data", str(data), "--model-preset", "tiny", "--steps", "41", "--batch-size", "29"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    one, two = tmp_path / "one", tmp_path / "two"
    subprocess.run([sys.executable, "-m", "plantrl.cli", *args, "--out", str(one)], check=True, env=env)
    torchrun = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node=2",
        f"--master_port={_free_port()}",
    ]
    done = subprocess.run(
        [*torchrun, "-m", "plantrl.cli", *args, "--out", str(two)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.count("wrote ") == 1  # rank 0 alone reports
    assert json.loads((two / "config.json").read_text())["ranks"] == 2
    a, b = _curve(one), _curve(two)
    for tag in a:
        assert [s for s, _ in a[tag]] == [s for s, _ in b[tag]], tag
        assert np.allclose([v for _, v in a[tag]], [v for _, v in b[tag]], rtol=1e-4, atol=1e-5), tag
    assert len(a["bc/loss"]) == 3 and a["bc/loss"][-1][1] < a["bc/loss"][0][1]  # steps 0, 20, 40: it learned


def test_the_device_flag_resolves_or_names_the_problem() -> None:
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected and resolve_device("cpu").type == "cpu"
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="--device cuda: torch sees no GPU"):
            resolve_device("cuda")
    with pytest.raises(ValueError, match="auto, cpu or cuda"):
        resolve_device("tpu")
