"""Behaviour cloning: the loss pieces, the augmentation, overfitting 256 samples, resume."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from plantrl.il_pretrain.bc import BCConfig, augment, bc_losses, to_tensors, train_bc, two_hot
from plantrl.il_pretrain.collect import collect, load_shards
from plantrl.policies.plant import SPEED_BINS, PlanT, model_preset


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("data")
    collect("short", "train", out, workers=2, limit=4)
    return out


def test_two_hot_puts_the_mass_on_the_two_neighbouring_bins() -> None:
    t = two_hot(torch.tensor([9.0, 0.0, 25.0]))
    assert torch.allclose(t.sum(-1), torch.ones(3))
    assert torch.isclose(t[0, 2], torch.tensor(0.5)) and torch.isclose(t[0, 3], torch.tensor(0.5))  # 8 and 10
    assert t[1, 0] == 1 and t[2, -1] == 1
    assert torch.isclose((t[0] * torch.tensor(SPEED_BINS)).sum(), torch.tensor(9.0))


def test_augmentation_moves_inputs_and_labels_together(dataset: Path) -> None:
    data = to_tensors(load_shards(dataset))
    batch = {k: v[:16] for k, v in data.items()}
    same = augment(batch, 0.0, 1.0, 5.0, torch.Generator().manual_seed(0))
    assert torch.equal(same["waypoints"], batch["waypoints"])
    moved = augment(batch, 1.0, 1.0, 5.0, torch.Generator().manual_seed(0))
    # a rigid motion of the frame keeps distances between any two points
    d0 = torch.cdist(batch["route"], batch["waypoints"])
    d1 = torch.cdist(moved["route"], moved["waypoints"])
    assert torch.allclose(d0, d1, atol=1e-4)
    assert not torch.allclose(moved["route"], batch["route"])
    shift = (moved["route"][:, 0] - batch["route"][:, 0]).norm(dim=-1)
    assert shift.max() < 1.0 + 3.0 * math.radians(5) + 1e-3  # at most the shift plus the rotation's sweep


@pytest.mark.slow
def test_a_few_steps_lower_the_loss(dataset: Path) -> None:
    torch.manual_seed(0)
    data = to_tensors(load_shards(dataset))
    batch = {k: v[:64] for k, v in data.items()}
    model = PlanT(model_preset("tiny"))
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    cfg = BCConfig()
    first = float(bc_losses(model, model(batch), batch, cfg)["loss"])
    for _ in range(40):
        terms = bc_losses(model, model(batch), batch, cfg)
        opt.zero_grad()
        terms["loss"].backward()
        opt.step()
    assert float(terms["loss"]) < 0.7 * first
    assert set(terms) == {"waypoints_l1", "path_l1", "forecast_ce", "loss"}


@pytest.mark.slow
def test_train_bc_writes_a_run_and_resumes_on_the_same_curve_after_a_kill(
    dataset: Path, tmp_path: Path, wait_for: Callable[..., bool]
) -> None:
    import subprocess
    import sys

    cfg = BCConfig(model_preset="tiny", epochs=6, batch_size=32)
    full = train_bc(dataset, tmp_path / "full", cfg)
    assert (tmp_path / "full" / "model.pt").exists() and (tmp_path / "full" / "config.json").exists()
    assert list((tmp_path / "full" / "tb").iterdir())
    run = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "plantrl.cli",
        "train-bc",
        "--data",
        str(dataset),
        "--out",
        str(run),
        "--preset",
        "tiny",
        "--epochs",
        "6",
        "--batch-size",
        "32",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for((run / "state.pt").exists, proc, poll_s=0.02)
    proc.kill()  # SIGKILL
    proc.wait()
    killed_at = torch.load(run / "state.pt", weights_only=False)["step"]
    assert 0 < killed_at < full["steps"], "the kill must land mid-run"
    resumed = train_bc(dataset, run, cfg)
    assert resumed["steps"] == full["steps"]
    assert np.isclose(resumed["loss"], full["loss"], rtol=1e-5)
    with pytest.raises(ValueError, match="another model config"):
        train_bc(dataset, tmp_path / "full", BCConfig(model_preset="quick", epochs=1))


def test_the_same_seed_and_step_count_rebuild_the_weights_bit_for_bit(dataset: Path, tmp_path: Path) -> None:
    # what makes a DAgger or PPO result rebuildable on one machine: no timing or thread
    # nondeterminism reaches the weights (other CPUs may round differently)
    cfg = BCConfig(model_preset="tiny", steps=12, batch_size=32)
    weights = {}
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        train_bc(dataset, tmp_path / name, dataclasses.replace(cfg, seed=seed))
        weights[name] = torch.load(tmp_path / name / "model.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(weights["a"][k], weights["b"][k]) for k in weights["a"])
    assert any(not torch.equal(weights["a"][k], weights["c"][k]) for k in weights["a"])


@pytest.mark.slow
def test_a_time_budget_below_one_epoch_trains_part_of_one_and_saves_it(dataset: Path, tmp_path: Path) -> None:
    # loading and the probe take longer than 0.02 s: one step trains, not the ~16 of an epoch
    out = train_bc(
        dataset, tmp_path / "part", BCConfig(model_preset="tiny", batch_size=32, budget_min=0.02 / 60)
    )
    resolved = json.loads((tmp_path / "part" / "config.json").read_text())
    steps_per_epoch = math.ceil(resolved["train_samples"] / 32)
    assert 1 <= out["steps"] < steps_per_epoch and out["epochs"] < 1
    assert (tmp_path / "part" / "model.pt").exists()  # saved at the run's end, not only per epoch


def test_fit_steps_keeps_whole_epochs_and_leaves_room_for_validation() -> None:
    from plantrl.il_pretrain.bc import fit_steps

    assert fit_steps(600.0, 0.4, 2000) == 1304  # part of an epoch: 600 / (0.4 * 1.15)
    assert fit_steps(700.0, 0.4, 440) == 1320  # 1521 steps fit: three whole epochs of 440
    assert fit_steps(-5.0, 0.4, 440) == 1  # loading ate the budget: one step still trains


@pytest.mark.slow
def test_init_starts_from_a_checkpoints_weights(dataset: Path, tmp_path: Path) -> None:
    from plantrl.policies import checkpoint

    first = train_bc(dataset, tmp_path / "a", BCConfig(model_preset="tiny", epochs=2, batch_size=32))
    init = tmp_path / "a" / "model.pt"
    cont = train_bc(
        dataset, tmp_path / "b", BCConfig(model_preset="tiny", epochs=2, batch_size=32), init=init
    )
    fresh = train_bc(dataset, tmp_path / "c", BCConfig(model_preset="tiny", epochs=2, batch_size=32))
    assert json.loads((tmp_path / "b" / "config.json").read_text())["init"] == str(init)
    # two more epochs from the first run's weights fit better than two from scratch
    assert cont["loss"] < min(first["loss"], fresh["loss"])
    with pytest.raises(checkpoint.CheckpointError, match="another model config"):
        train_bc(dataset, tmp_path / "d", BCConfig(model_preset="quick", epochs=1), init=init)
