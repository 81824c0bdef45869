"""Several PPO runs and the mean of their weights (uniform or the greedy soup); the
``seeds`` config."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from plantrl.policies import checkpoint
from plantrl.rl_finetune import soup
from plantrl.rl_finetune.finetune import finetune
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import start_run_folder
from plantrl.rl_finetune.rewards import RewardConfig
from plantrl.rl_finetune.soup import RunsFailed, greedy_soup, learner_threads, member_folder, run_cores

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
    soup="uniform",
)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return checkpoint.load(path)[0].state_dict()


@pytest.mark.slow
def test_two_seeds_train_two_runs_and_export_the_mean_of_their_weights(
    tiny_plant_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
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
    # the same finished runs with the greedy soup: run 1 scores best and the mean lower, so
    # model.pt becomes run 1's weights
    table = {"seed_0": 70.0, "seed_1": 80.0, "mean_1_0": 75.0}
    monkeypatch.setattr(
        soup,
        "evaluate",
        lambda d, su, sp, o, w=2, li=None, backend=None: {"ds": table[o.name.rsplit("_", 1)[0]]},
    )
    greedy = finetune(
        tiny_plant_run, out, FinetuneConfig(**{**TWO_RUNS, "soup": "greedy"}), progress_bar=False
    )
    assert greedy["soup"]["kept"] == [1]
    assert all(torch.equal(_weights(out / "model.pt")[k], b[k]) for k in b)


@pytest.mark.slow
def test_two_seeds_and_their_greedy_soup_on_ray_give_the_local_models(
    tiny_plant_run: Path, tmp_path: Path, ray_address: str
) -> None:
    # a two-route validation split keeps the soup's three evaluations short
    suite = tmp_path / "suite.yaml"
    suite.write_text("scenarios: [construction_obstacle, parking_cut_in]\nseeds: {train: 4, val: 1}\n")
    cfg = FinetuneConfig(**{**TWO_RUNS, "soup": "greedy", "suite": str(suite), "eval_workers": 2})
    digests, soups = {}, {}
    for backend in ("local", "ray"):
        out = tmp_path / backend
        summary = finetune(tiny_plant_run, out, cfg, progress_bar=False, backend=backend)
        soups[backend] = summary["soup"]
        digests[backend] = [
            hashlib.sha256(p.read_bytes()).hexdigest()
            for p in (
                member_folder(out, 0) / "model.pt",
                member_folder(out, 1) / "model.pt",
                out / "model.pt",
            )
        ]
        assert len(list((out / "soup").glob("*/routes.jsonl"))) == 3  # two runs and one mean scored
    assert digests["ray"] == digests["local"]
    assert soups["ray"] == soups["local"]


@pytest.mark.slow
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


def test_a_ray_task_claims_the_cores_its_envs_or_its_learner_keep_busy() -> None:
    default = FinetuneConfig()  # 4 env processes, 2 learner threads
    assert run_cores(default, 2) == 2 and run_cores(default, 16) == 4
    assert run_cores(FinetuneConfig(n_envs=8), 16) == 8
    assert run_cores(FinetuneConfig(vec_env="dummy", torch_threads=1), 2) == 1
    assert run_cores(FinetuneConfig(vec_env="dummy", torch_threads=3), 2) == 2


def test_learners_trained_at_once_share_the_cores() -> None:
    three = FinetuneConfig(seeds=(10, 11, 12))  # 2 learner threads each
    assert learner_threads(three, 2) == 1  # never less than one
    assert learner_threads(three, 6) == 2
    assert learner_threads(three, 64) == 2  # never more than the config asks
    assert learner_threads(FinetuneConfig(seeds=(0,), torch_threads=4), 3) == 3


@pytest.mark.slow
def test_a_ray_task_learns_on_no_more_threads_than_it_claimed(
    tiny_plant_run: Path, tmp_path: Path, ray_address: str
) -> None:
    # the session's Ray instance holds 2 CPUs, so each task claims 2 and its learner must not
    # take the 3 threads the config asks for
    out = tmp_path / "ppo"
    cfg = FinetuneConfig(**{**TWO_RUNS, "total_decisions": 32, "torch_threads": 3})
    finetune(tiny_plant_run, out, cfg, progress_bar=False, backend="ray")
    runs = [json.loads((member_folder(out, s) / "finetune.json").read_text()) for s in (0, 1)]
    assert [run["torch_threads"] for run in runs] == [2, 2]


@pytest.mark.slow
def test_runs_on_shared_cores_train_at_once_on_fewer_threads(
    tiny_plant_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(soup.os, "cpu_count", lambda: 2)
    out = tmp_path / "ppo"
    cfg = FinetuneConfig(**{**TWO_RUNS, "total_decisions": 32, "torch_threads": 2})
    finetune(tiny_plant_run, out, cfg, progress_bar=False)
    runs = [json.loads((member_folder(out, s) / "finetune.json").read_text()) for s in (0, 1)]
    assert [run["torch_threads"] for run in runs] == [1, 1]
    # each run's config is the one asked for, so the same command resumes on any machine
    saved = json.loads((member_folder(out, 0) / "config.json").read_text())
    assert saved["finetune"]["torch_threads"] == 2
    assert (out / "model.pt").exists()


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
    # and one written before the reward's static margin existed resumes under today's defaults
    before_margin = FinetuneConfig(seeds=(2,)).to_dict()
    del before_margin["reward"]["margin_m"], before_margin["reward"]["weights"]["static_margin"]
    (run / "config.json").write_text(json.dumps({"init": init, "finetune": before_margin}))
    start_run_folder(tiny_plant_run, run, FinetuneConfig(seeds=(2,)))
    (run / "config.json").write_text(json.dumps({"init": init, "finetune": before_margin}))
    with pytest.raises(ValueError, match="another config"):
        start_run_folder(tiny_plant_run, run, FinetuneConfig(seeds=(2,), reward=RewardConfig(margin_m=2.0)))


def _fake_runs(init: Path, out: Path, seeds: tuple[int, ...]) -> None:
    """Finished runs without training: the init model with each seed's weights nudged."""
    for seed in seeds:
        model = checkpoint.load(checkpoint.resolve(init))[0]
        with torch.no_grad():
            for p in model.parameters():
                p.add_(0.01 * seed)
        checkpoint.save(member_folder(out, seed) / "model.pt", model)


def test_the_greedy_soup_adds_runs_best_first_while_validation_ds_does_not_fall(
    tiny_plant_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "ppo"
    _fake_runs(tiny_plant_run, out, (10, 11, 12))
    # validation DS by what is scored: run 11 is best, then 12, then 10; the mean of 11 and 12
    # ties 11 alone (kept: at least as good), and adding 10 to them lowers it (left out)
    table = {"seed_10": 80.0, "seed_11": 90.0, "seed_12": 85.0, "mean_11_12": 90.0, "mean_11_12_10": 89.0}
    scored: list[str] = []

    def fake_evaluate(
        driver: str, suite: str, split: str, out_dir: Path, workers: int = 2, limit=None, backend=None
    ):
        assert split == "val" and limit is None  # all routes of the eval split
        scored.append(Path(out_dir).name)
        return {"ds": table[Path(out_dir).name.rsplit("_", 1)[0]]}

    monkeypatch.setattr(soup, "evaluate", fake_evaluate)
    cfg = FinetuneConfig(seeds=(10, 11, 12))
    result = greedy_soup(out, cfg)
    assert result["kept"] == [11, 12] and result["ds"] == 90.0
    assert [step["seeds"] for step in result["steps"]] == [[11, 12], [11, 12, 10]]
    assert [step["kept"] for step in result["steps"]] == [True, False]
    assert json.loads((out / "soup" / "soup.json").read_text()) == json.loads(json.dumps(result))
    mean = _weights(out / "soup" / "mean_11_12.pt")
    a, b = (_weights(member_folder(out, s) / "model.pt") for s in (11, 12))
    assert all(torch.allclose(mean[k], (a[k] + b[k]) / 2) for k in mean if mean[k].is_floating_point())
    # a run whose weights changed (resumed with more decisions) is scored afresh, not resumed
    first = list(scored)
    with torch.no_grad():
        model = checkpoint.load(member_folder(out, 10) / "model.pt")[0]
        next(model.parameters()).add_(1.0)
        checkpoint.save(member_folder(out, 10) / "model.pt", model)
    scored.clear()
    greedy_soup(out, cfg)
    changed = [name for name in scored if name.startswith("seed_10_")]
    assert changed and changed[0] not in first
    assert [n for n in scored if n.startswith("seed_11_")] == [n for n in first if n.startswith("seed_11_")]


KILLED_PARENT = """
import sys
from pathlib import Path
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.finetune import finetune
cfg = FinetuneConfig(**{**eval(sys.argv[3]), "total_decisions": 10**7})  # runs far longer than the test
finetune(Path(sys.argv[1]), Path(sys.argv[2]), cfg, progress_bar=False)
"""


@pytest.mark.slow
def test_runs_end_with_their_parent_however_it_is_killed(
    tiny_plant_run: Path, tmp_path: Path, wait_for: Callable[..., bool]
) -> None:
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / "ppo"
    parent = subprocess.Popen(
        [sys.executable, "-c", KILLED_PARENT, str(tiny_plant_run), str(out), repr(TWO_RUNS)]
    )
    locks = [member_folder(out, s) / ".lock" for s in (0, 1)]
    try:  # each run writes its pid into its folder's lock once it has started
        started = wait_for(
            lambda: all(p.exists() and p.read_text().strip() for p in locks), parent, poll_s=0.2
        )
        assert started, "the runs did not start"
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait()
    pids = [int(p.read_text()) for p in locks]

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    gone = wait_for(lambda: not any(alive(pid) for pid in pids), timeout_s=30, poll_s=0.2)
    assert gone, "a run trained on after its parent was killed"
