"""PPO fine-tuning end to end on a tiny budget: files, logs, resume, the BC-exact start."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from plantrl.eval.closed_loop import run_route
from plantrl.rl_finetune.finetune import finetune
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import (
    RegularisedPPO,
    centred_within_crashes,
    group_learning_rate,
    keep_brake_only,
)

TINY = dict(
    n_envs=2,
    vec_env="dummy",
    n_steps=16,
    batch_size=16,
    n_epochs=2,
    eval_every=1,
    eval_routes=1,
    eval_workers=1,
    critic_warmup_iters=1,
    bc_decay_iters=2,
    torch_threads=1,
    crash_response=True,  # the default, named so this path stays tested: it, too, starts at BC
    seeds=(0,),  # one run (the default is three and their soup: test_soup.py)
)


def test_the_crash_baseline_centres_the_post_crash_rows_only() -> None:
    adv = torch.tensor([1.0, -2.0, -4.0, 3.0, -3.0])
    collided = torch.tensor([[0.0], [1.0], [1.0], [0.0], [1.0]])
    out = centred_within_crashes(adv, {"collided": collided})
    crashed = collided.reshape(-1) > 0.5
    assert torch.equal(out[~crashed], adv[~crashed])
    assert torch.allclose(out[crashed], torch.tensor([1.0, -1.0, 0.0]))  # -2, -4, -3 less their mean
    one = torch.tensor([[0.0], [1.0], [0.0], [0.0], [0.0]])
    assert torch.equal(centred_within_crashes(adv, {"collided": one}), adv)  # no baseline from one row
    assert torch.equal(centred_within_crashes(adv, {}), adv)


def test_a_held_draw_needs_a_lateral_one_and_a_hold_of_one_decision_or_more(tiny_plant_run: Path) -> None:
    # speed_lateral, the default sampler, takes it, and the policy is built with it
    assert FinetuneConfig(noise_hold=8).policy_kwargs(tiny_plant_run / "model.pt")["noise_hold"] == 8
    with pytest.raises(ValueError, match="sampler 'speed' has none to hold"):
        FinetuneConfig(noise_hold=8, sampler="speed")
    with pytest.raises(ValueError, match="noise_hold must be >= 1"):
        FinetuneConfig(noise_hold=0)


@pytest.mark.parametrize("option", ["isolate_crash_rows", "crash_baseline"])
def test_post_crash_options_without_the_crash_response_are_refused(option: str) -> None:
    others_off = {"isolate_crash_rows": False, "crash_baseline": False, option: True}
    with pytest.raises(ValueError, match="need crash_response"):
        FinetuneConfig(crash_response=False, **others_off)
    with pytest.raises(ValueError, match="set crash_baseline=false too"):
        FinetuneConfig(crash_response=False)  # the baseline is on by default
    assert not FinetuneConfig(crash_response=False, crash_baseline=False).crash_response


def test_a_held_crash_rate_stays_at_its_start_while_the_others_decay() -> None:
    scales = {"critic": 10.0, "crash": 0.2 / 1e-5}
    late, start = 1e-6, 1e-5  # a tenth of the run left
    assert group_learning_rate("crash", late, start, scales, hold_crash_lr=True) == pytest.approx(0.2)
    assert group_learning_rate("crash", late, start, scales, hold_crash_lr=False) == pytest.approx(0.02)
    for held in (True, False):  # the actor's and the critic's rates decay either way
        assert group_learning_rate("actor", late, start, scales, held) == pytest.approx(1e-6)
        assert group_learning_rate("critic", late, start, scales, held) == pytest.approx(1e-5)
    assert FinetuneConfig().hold_crash_lr  # on by default


def test_a_brake_only_map_is_put_back_on_its_bounds_and_only_there() -> None:
    speeding = torch.nn.Parameter(torch.tensor([0.3, 2.0]))  # gain 1.35, +2 m/s: faster after a crash
    keep_brake_only(speeding)
    assert speeding.tolist() == [0.0, 0.0]  # back at identity, the nearest map that only brakes
    braking = torch.nn.Parameter(torch.tensor([-0.5, 1.5]))
    keep_brake_only(braking)
    assert braking.tolist() == [-0.5, 0.0]  # a slower gain stays; the positive offset goes
    keep_brake_only(None)  # a policy without a crash response: nothing to do
    assert FinetuneConfig().crash_brake_only and FinetuneConfig().crash_injection == 0.5
    with pytest.raises(ValueError, match="crash_injection must be in"):
        FinetuneConfig(crash_injection=-0.1)


def test_the_bc_regulariser_decays_over_the_whole_run_unless_told() -> None:
    def decay(decisions: int, **kw: int) -> int:
        return FinetuneConfig(total_decisions=decisions, **kw).resolved_bc_decay_iters

    per_iteration = 128 * 4  # n_steps x n_envs
    assert decay(60 * per_iteration) == 60
    assert decay(180 * per_iteration) == 180
    assert decay(12 * per_iteration + 1) == 13  # a partial last iteration counts
    assert decay(180 * per_iteration, bc_decay_iters=60) == 60
    with pytest.raises(ValueError, match="bc_decay_iters must be >= 1"):
        FinetuneConfig(bc_decay_iters=0)
    with pytest.raises(ValueError, match="bc_lateral_coef must be >= 0"):
        FinetuneConfig(bc_lateral_coef=-1.0)
    with pytest.raises(ValueError, match="lateral_shift_coef must be >= 0"):
        FinetuneConfig(lateral_shift_coef=-1.0)
    with pytest.raises(ValueError, match="lateral_mirror_coef must be >= 0"):
        FinetuneConfig(lateral_mirror_coef=-1.0)


@pytest.mark.slow
def test_without_train_planner_only_the_crash_map_and_the_critic_move(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    cfg = FinetuneConfig(total_decisions=96, train_planner=False, crash_injection=1.0, **TINY)
    drift = finetune(tiny_plant_run, tmp_path / "ppo", cfg, progress_bar=False)["param_drift"]
    assert all(v["relative_l2"] == 0 for v in drift.values() if "relative_l2" in v)
    # the critic starts as a copy of the actor, which stayed put: a difference is the critic's training
    policy = RegularisedPPO.load(tmp_path / "ppo" / "ppo.zip", device="cpu").policy
    pairs = zip(policy.critic.parameters(), policy.actor.parameters(), strict=True)
    assert any(float((p - q).detach().abs().max()) > 0 for p, q in pairs)
    with pytest.raises(ValueError, match="needs crash_response"):
        FinetuneConfig(train_planner=False, crash_response=False, crash_baseline=False)


@pytest.mark.slow
def test_value_epochs_train_the_critic_further_and_leave_the_actor_as_it_was(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    policies, drift = {}, {}
    for epochs in (0, 3):
        # the actor trains from the first iteration, where value-only epochs follow its update; at
        # the second (the last) every rate has decayed to 0, so only the first moves anything
        tiny = {**TINY, "critic_warmup_iters": 0, "hold_crash_lr": False}
        cfg = FinetuneConfig(total_decisions=64, value_epochs=epochs, **tiny)
        drift[epochs] = finetune(tiny_plant_run, tmp_path / f"v{epochs}", cfg, progress_bar=False)[
            "param_drift"
        ]
        policies[epochs] = RegularisedPPO.load(tmp_path / f"v{epochs}" / "ppo.zip", device="cpu").policy
    plain, longer = policies[0], policies[3]
    assert max(v.get("relative_l2", 0) for v in drift[3].values()) > 0  # the actor did train
    actor_pairs = zip(plain.actor_parameters(), longer.actor_parameters(), strict=True)
    assert all(torch.equal(p, q) for p, q in actor_pairs)
    critic_pairs = zip(plain.critic_parameters(), longer.critic_parameters(), strict=True)
    assert any(not torch.equal(p, q) for p, q in critic_pairs)
    with pytest.raises(ValueError, match="value_epochs must be >= 0"):
        FinetuneConfig(value_epochs=-1)


@pytest.mark.slow
def test_finetune_writes_a_run_logs_its_terms_and_resumes(tiny_plant_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ppo"
    first = finetune(tiny_plant_run, out, FinetuneConfig(total_decisions=32, **TINY), progress_bar=False)
    assert first["decisions"] == 32 and first["iterations"] == 1
    for name in ("config.json", "ppo.zip", "model.pt", "param_drift.json", "eval_history.jsonl"):
        assert (out / name).exists(), name
    # iteration 1 was the critic warm-up: the actor did not move
    drift = first["param_drift"]
    assert all(v["relative_l2"] == 0 for k, v in drift.items() if "relative_l2" in v)
    assert len([k for k in drift if "relative_l2" in drift[k]]) >= 5  # the actor's modules are there
    assert drift["crash_speed_map"]["gain"] == 1 and drift["crash_speed_map"]["offset"] == 0  # no reaction
    again = finetune(tiny_plant_run, out, FinetuneConfig(total_decisions=96, **TINY), progress_bar=False)
    assert again["decisions"] == 96 and again["iterations"] == 3  # resumed, not restarted
    assert max(v.get("relative_l2", 0) for v in again["param_drift"].values()) > 0  # it trained
    record = (out / "finetune.json").read_text()
    third = finetune(tiny_plant_run, out, FinetuneConfig(total_decisions=96, **TINY), progress_bar=False)
    assert third["seconds"] == again["seconds"] > 0  # a finished run keeps its record
    assert (out / "finetune.json").read_text() == record
    lrs = {
        g["name"]: g["lr"]
        for g in RegularisedPPO.load(out / "ppo.zip", device="cpu").policy.optimizer.param_groups
    }
    cfg = FinetuneConfig()
    assert lrs["crash"] == pytest.approx(cfg.crash_lr)  # held (the default) at its start
    assert lrs["actor"] < cfg.lr / 2  # while the actor's decayed (to 0 at the last update)
    history = [json.loads(line) for line in (out / "eval_history.jsonl").read_text().splitlines()]
    assert [h["iteration"] for h in history] == [0, 1, 2]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for run in (out / "tb").iterdir():
        acc = EventAccumulator(str(run))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert {"reward/progress", "reward/post_crash", "eval/ds", "train/approx_kl", "train/bc_reg"} <= tags


@pytest.mark.slow
def test_before_any_update_the_exported_policy_drives_exactly_as_bc(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    out = tmp_path / "ppo"
    finetune(tiny_plant_run, out, FinetuneConfig(total_decisions=32, **TINY), progress_bar=False)
    before = out / "checkpoints" / "iter_0000.pt"  # exported after the first rollout, before its update
    route = ("parked_obstacle", 300_000)
    assert run_route(f"ppo:{before}", *route) == run_route(f"bc:{tiny_plant_run}", *route)


def test_a_run_folder_with_another_config_is_refused(tiny_plant_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "ppo"
    finetune(
        tiny_plant_run,
        out,
        FinetuneConfig(total_decisions=16, **{**TINY, "eval_every": 0}),
        progress_bar=False,
    )
    with pytest.raises(ValueError, match="another config"):
        finetune(
            tiny_plant_run, out, FinetuneConfig(total_decisions=16, **{**TINY, "eval_every": 0, "lr": 1.0})
        )
