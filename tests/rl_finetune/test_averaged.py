"""Several PPO runs at once and the mean of their weights; the ``seeds`` config."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from plantrl.policies import checkpoint
from plantrl.rl_finetune.averaged import RunsFailed, member_folder
from plantrl.rl_finetune.ppo import FinetuneConfig, finetune, start_run_folder

# three iterations per run: the first is the critic warm-up, the second moves the actor, the
# third's learning rate has decayed to 0
TWO_RUNS = dict(
    total_decisions=96,
    n_envs=2,
    vec_env="dummy",
    n_steps=16,
    batch_size=16,
    n_epochs=1,
    eval_every=0,
    critic_warmup_iters=1,
    torch_threads=1,
    seeds=(0, 1),
)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return checkpoint.load(path)[0].state_dict()


def test_two_seeds_train_two_runs_and_export_the_mean_of_their_weights(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "ppo"
    summary = finetune(tiny_plant_run, out, FinetuneConfig(**TWO_RUNS), progress_bar=False)
    assert summary["runs"] == 2 and summary["seeds"] == [0, 1]
    assert summary["decisions"] == 96 and summary["iterations"] == 3
    assert set(summary["members"]) == {"0", "1"}
    for seed in (0, 1):
        run = json.loads((member_folder(out, seed) / "config.json").read_text())
        assert run["finetune"]["seeds"] == [seed]  # each run is a single run of its own seed
    a, b = (_weights(member_folder(out, s) / "model.pt") for s in (0, 1))
    mean = _weights(out / "model.pt")
    moved = [k for k in a if a[k].is_floating_point() and not torch.equal(a[k], b[k])]
    assert moved, "the two seeds trained the same weights"
    for key in moved:
        assert torch.allclose(mean[key], (a[key] + b[key]) / 2)
    drift = json.loads((out / "param_drift.json").read_text())
    assert max(v.get("relative_l2", 0.0) for v in drift.values()) > 0  # the mean moved from BC
    again = finetune(tiny_plant_run, out, FinetuneConfig(**TWO_RUNS), progress_bar=False)
    assert again["decisions"] == 96 and _weights(out / "model.pt").keys() == mean.keys()
    assert all(torch.equal(_weights(out / "model.pt")[k], mean[k]) for k in mean)  # done runs stay done
    with pytest.raises(ValueError, match="another config"):
        finetune(tiny_plant_run, out, FinetuneConfig(**{**TWO_RUNS, "seeds": (0, 2)}), progress_bar=False)


def test_a_failed_run_is_named_and_writes_no_mean(tiny_plant_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ppo"
    cfg = FinetuneConfig(**{**TWO_RUNS, "total_decisions": 32})
    # seed 1's folder holds a run of another config, so that run refuses to start
    other = FinetuneConfig(**{**TWO_RUNS, "seeds": (1,), "lr": 1.0})
    start_run_folder(tiny_plant_run, member_folder(out, 1), other)
    with pytest.raises(RunsFailed, match=r"seeds \[1\] failed"):
        finetune(tiny_plant_run, out, cfg, progress_bar=False)
    assert (member_folder(out, 0) / "model.pt").exists()  # the other run finished
    assert not (out / "model.pt").exists()


def test_seeds_are_distinct_integers_and_a_config_from_before_them_reads_as_one_run(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    assert FinetuneConfig(seeds=[3, 4]).seeds == (3, 4)  # type: ignore[arg-type]
    assert FinetuneConfig(seeds=5).seed == 5  # type: ignore[arg-type]
    for bad in ((), (1, 1), ("a",)):
        with pytest.raises(ValueError, match="distinct integers"):
            FinetuneConfig(seeds=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="several runs"):
        _ = FinetuneConfig(seeds=(1, 2)).seed
    legacy = FinetuneConfig(seeds=(2,)).to_dict()
    legacy["seed"] = legacy.pop("seeds")[0]
    assert FinetuneConfig.from_dict(legacy) == FinetuneConfig(seeds=(2,))
    # a run folder written before ``seeds`` existed resumes with the same one seed, not another
    run = tmp_path / "old_run"
    run.mkdir()
    init = str(checkpoint.resolve(tiny_plant_run))
    (run / "config.json").write_text(json.dumps({"init": init, "finetune": legacy}))
    start_run_folder(tiny_plant_run, run, FinetuneConfig(seeds=(2,)))
    with pytest.raises(ValueError, match="another config"):
        start_run_folder(tiny_plant_run, run, FinetuneConfig(seeds=(3,)))
