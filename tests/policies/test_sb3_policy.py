"""PlanT as an SB3 policy: built from BC without losing it, exact in deterministic mode,
samplers consistent, critic isolated from the actor, save/load round trip."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from plantrl.envs.controllers import target_speed_from_waypoints
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.plan import Plan
from plantrl.policies import checkpoint
from plantrl.policies.plant import PlanT, plan_vector
from plantrl.policies.sb3_policy import (
    PlanTPolicy,
    SpeedLateralGaussian,
    adjust_plan,
    mirrored,
    speed_lateral,
)

SCENARIO = "parked_obstacle"


@pytest.fixture(scope="module")
def bc_checkpoint(tiny_plant_run: Path) -> Path:
    return tiny_plant_run / "model.pt"


def _env() -> PlanTDrivingEnv:
    return PlanTDrivingEnv({"scenario": SCENARIO, "observation": {"privileged": True}})


def _ppo(
    bc_checkpoint: Path, sampler: str = "speed_lateral", crash_response: bool | None = None, **extra: Any
) -> PPO:
    venv = DummyVecEnv([_env])
    kwargs = PlanTPolicy.kwargs_from_checkpoint(
        bc_checkpoint, sampler=sampler, crash_response=crash_response, **extra
    )
    return PPO(PlanTPolicy, venv, n_steps=8, batch_size=8, policy_kwargs=kwargs, device="cpu", seed=0)


def _recorded_observations(n: int = 12) -> list[dict]:
    env = _env()
    obs, _ = env.reset(seed=100_003)
    out = [obs]
    for _ in range(n - 1):
        obs, *_ = env.step(
            Plan(np.c_[np.arange(20.0), np.zeros(20)], np.c_[2.0 * np.arange(1, 9), np.zeros(8)]).to_action()
        )
        out.append(obs)
    return out


def _bc_plan(model: PlanT, obs: dict) -> np.ndarray:
    batch = {
        k: torch.as_tensor(np.asarray(obs[k]))[None]
        for k in ("objects", "object_class", "route", "speed_limit")
    }
    with torch.no_grad():
        return plan_vector(model(batch))[0].numpy()


@pytest.mark.parametrize("sampler", ["speed_lateral", "plan", "speed"])
def test_deterministic_actions_are_the_bc_plans(bc_checkpoint: Path, sampler: str) -> None:
    bc, _ = checkpoint.load(bc_checkpoint)
    bc.eval()
    ppo = _ppo(bc_checkpoint, sampler)
    for obs in _recorded_observations():
        action, _ = ppo.predict(obs, deterministic=True)
        np.testing.assert_allclose(action, _bc_plan(bc, obs), atol=1e-5)
    # and construction kept every BC weight (no re-initialisation by SB3's _build)
    for name, p in bc.state_dict().items():
        assert torch.equal(ppo.policy.actor.state_dict()[name], p), name
        assert torch.equal(ppo.policy.critic.state_dict()[name], p), name


def test_the_low_dimensional_adjustment_is_exact_and_its_log_prob_consistent(bc_checkpoint: Path) -> None:
    torch.manual_seed(1)
    plan = torch.randn(5, 56)
    target = torch.randn(5, 2) * 3
    assert (target[:, 0] < 0).any() and (target[:, 0] > 0).any()
    clipped = torch.stack([target[:, 0].clamp(min=0), target[:, 1]], dim=-1)
    assert torch.allclose(speed_lateral(adjust_plan(plan, target)), clipped, atol=1e-5)
    ppo = _ppo(bc_checkpoint, "speed_lateral")
    obs = ppo.policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    actions, _, log_prob = ppo.policy(obs)
    dist = ppo.policy.distribution(ppo.policy.mean_plan(obs), obs)
    u = speed_lateral(actions)
    assert (u[:, 0] > 0).all()  # no clipped sample here: the plain Gaussian density
    expected = (
        torch.distributions.Normal(speed_lateral(dist.mode()), ppo.policy.log_std.exp()).log_prob(u).sum(-1)
    )
    assert torch.allclose(log_prob, expected, atol=1e-5)
    assert not torch.allclose(actions, dist.mode())  # it did sample


def test_the_speed_sampler_explores_the_target_speed_and_keeps_the_heads_lateral_offset(
    bc_checkpoint: Path,
) -> None:
    ppo = _ppo(bc_checkpoint, "speed")
    assert ppo.policy.log_std.shape == (1,)
    obs = ppo.policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    torch.manual_seed(3)
    actions, _, log_prob = ppo.policy(obs)
    mode = ppo.policy.distribution(ppo.policy.mean_plan(obs), obs).mode()
    u, m = speed_lateral(actions), speed_lateral(mode)
    assert not torch.allclose(u[:, 0], m[:, 0])  # the speed was sampled
    assert torch.allclose(actions[:, :40], mode[:, :40])  # the path is the head's, untouched
    assert (u[:, 0] > 0).all()
    expected = torch.distributions.Normal(m[:, 0], ppo.policy.log_std.exp()[0]).log_prob(u[:, 0])
    assert torch.allclose(log_prob, expected, atol=1e-5)


def test_the_sampled_speed_is_the_controllers_target_and_a_negative_one_a_stop() -> None:
    torch.manual_seed(2)
    plan = torch.randn(4, 56)
    target = torch.tensor([[3.0, 0.5], [0.7, -1.0], [-0.5, 0.2], [-4.0, 0.0]])
    moved = adjust_plan(plan, target)
    waypoints = moved[:, 40:].reshape(4, 8, 2).numpy()
    controller = [target_speed_from_waypoints(w) for w in waypoints]
    # what the controllers will drive at: the sample itself, and a stop for samples below 0
    assert np.allclose(controller, [3.0, 0.7, 0.0, 0.0], atol=1e-5)
    # the log-probability of a stop is the mass of every sample at or below 0
    mean, std = torch.tensor([[2.0, 0.0]]).expand(4, 2), torch.tensor([0.5, 0.3])
    dist = SpeedLateralGaussian(adjust_plan(plan, mean), std)
    got = dist.log_prob(moved)
    lateral = torch.distributions.Normal(0.0, 0.3).log_prob(target[:, 1])
    stop = torch.log(torch.distributions.Normal(2.0, 0.5).cdf(torch.tensor(0.0)))
    speed = torch.distributions.Normal(2.0, 0.5).log_prob(target[:2, 0])
    assert torch.allclose(got, torch.cat([speed, stop.expand(2)]) + lateral, atol=1e-3)


def test_the_value_loss_reaches_the_critic_only(bc_checkpoint: Path) -> None:
    ppo = _ppo(bc_checkpoint)
    obs = ppo.policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    ppo.policy.optimizer.zero_grad()
    ppo.policy.predict_values(obs).sum().backward()
    assert all(p.grad is None or not p.grad.any() for p in ppo.policy.actor_parameters())
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in ppo.policy.critic.parameters())


@pytest.mark.parametrize("critic_token", ["value", "plan"])
def test_either_critic_reads_the_privileged_keys_and_leaves_the_plans_alone(
    bc_checkpoint: Path, critic_token: str
) -> None:
    bc, _ = checkpoint.load(bc_checkpoint)
    ppo = _ppo(bc_checkpoint, critic_token=critic_token)
    policy = ppo.policy
    obs = policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    with torch.no_grad():
        value = policy.predict_values(obs)
        faster = policy.predict_values({**obs, "ego_speed": obs["ego_speed"] + 5.0})
    assert value.shape == (1, 1) and not torch.equal(value, faster)
    critic_group = next(g["params"] for g in policy.optimizer.param_groups if g["name"] == "critic")
    if critic_token == "value":  # one token, from the mean of the BC queries, trained with the critic
        assert policy.value_query is not None and policy.value_query.shape == (1, 1, bc.cfg.hidden)
        assert torch.allclose(policy.value_query, bc.query.mean(dim=1, keepdim=True))
        assert any(p is policy.value_query for p in critic_group)
    else:
        assert policy.value_query is None
    action, _ = ppo.predict(_recorded_observations(2)[1], deterministic=True)
    np.testing.assert_allclose(action, _bc_plan(bc.eval(), _recorded_observations(2)[1]), atol=1e-5)


def test_sb3_save_and_load_round_trip(bc_checkpoint: Path, tmp_path: Path) -> None:
    ppo = _ppo(bc_checkpoint)
    with torch.no_grad():
        for p in ppo.policy.actor.parameters():
            p.add_(0.01)  # as if trained: the file, not the BC checkpoint, must hold this
    ppo.save(tmp_path / "ppo.zip")
    loaded = PPO.load(tmp_path / "ppo.zip", device="cpu")
    for obs in _recorded_observations(4):
        a, _ = ppo.predict(obs, deterministic=True)
        b, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, b)
    assert loaded.policy.sampler == "speed_lateral"


def test_the_crash_response_starts_at_bc_and_has_its_own_optimizer_group(bc_checkpoint: Path) -> None:
    bc, _ = checkpoint.load(bc_checkpoint)
    bc.eval()
    ppo = _ppo(bc_checkpoint, crash_response=True, crash_speed_std=3.0)
    policy = ppo.policy
    change = policy.actor.crash_speed_map
    assert change is not None and change.detach().tolist() == [0.0, 0.0]
    groups = {g["name"]: g["params"] for g in policy.optimizer.param_groups}
    assert [p is change for p in groups["crash"]] == [True]
    assert all(p is not change for p in groups["actor"])
    observations = _recorded_observations(4)
    for obs in observations:  # collided or not, the start is the BC plan
        for flag in (0.0, 1.0):
            action, _ = ppo.predict({**obs, "collided": np.array([flag], np.float32)}, deterministic=True)
            np.testing.assert_allclose(action, _bc_plan(bc, obs), atol=1e-5)
    # the BC regulariser leaves out post-crash states, whose plans the response may change
    with torch.no_grad():
        change[1] = -0.5
    batch = policy.obs_to_tensor(observations[1])[0]
    mean = policy.mean_plan(batch)
    assert float(policy.bc_distance(batch, mean)) < 1e-10
    crashed = {**batch, "collided": torch.ones(1, 1)}
    mean = policy.mean_plan(crashed)
    assert float(policy.bc_distance(crashed, mean)) < 1e-10
    assert not torch.allclose(mean, policy.reference_plan(crashed))  # it did slow down
    # after a crash the target speed is explored widely, the lateral offset as before
    both = {k: torch.cat([batch[k], crashed[k]]) for k in batch}
    std = policy.distribution(policy.mean_plan(both), both).normal.scale
    assert torch.allclose(std[1], torch.tensor([3.0, float(np.exp(-2.0))]))
    assert torch.allclose(std[0], torch.full((2,), float(np.exp(-2.0))))


def test_the_lateral_regularisers_read_the_samplers_lateral_offset_before_crashes_only(
    bc_checkpoint: Path,
) -> None:
    policy = _ppo(bc_checkpoint, crash_response=True).policy
    batch = policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    mean = policy.mean_plan(batch)
    assert float(policy.bc_lateral_distance(batch, mean)) < 1e-10
    shifted = adjust_plan(mean, speed_lateral(mean) + torch.tensor([[0.0, 0.3]]))
    assert float(policy.bc_lateral_distance(batch, shifted)) == pytest.approx(0.09, rel=1e-4)
    faster = adjust_plan(mean, speed_lateral(mean) + torch.tensor([[1.0, 0.0]]))
    assert float(policy.bc_lateral_distance(batch, faster)) < 1e-10  # the speed is not its business
    assert float(policy.bc_distance(batch, faster)) > 0
    crashed = {**batch, "collided": torch.ones(1, 1)}
    assert float(policy.bc_lateral_distance(crashed, shifted)) == 0.0
    # the shared shift: changes of opposite sign in two scenes cancel, a common one does not
    pair = {k: torch.cat([batch[k], batch[k]]) for k in batch}
    means = torch.cat([mean, mean])
    apart = adjust_plan(means, speed_lateral(means) + torch.tensor([[0.0, 0.3], [0.0, -0.3]]))
    together = adjust_plan(means, speed_lateral(means) + torch.tensor([[0.0, 0.3], [0.0, 0.3]]))
    assert float(policy.lateral_shift(pair, apart)) < 1e-10
    assert float(policy.lateral_shift(pair, together)) == pytest.approx(0.09, rel=1e-4)
    assert float(policy.bc_lateral_distance(pair, apart)) == pytest.approx(0.09, rel=1e-4)


def test_the_mirror_swaps_left_and_right_and_twice_gives_the_scene_back(bc_checkpoint: Path) -> None:
    policy = _ppo(bc_checkpoint).policy
    batch = policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    mirror = mirrored(batch)
    objects, flipped = batch["objects"], mirror["objects"]
    assert int((batch["object_class"] > 0).sum()) > 0 and float(objects[..., 1].abs().max()) > 0.5
    torch.testing.assert_close(flipped[..., 1:3], -objects[..., 1:3])
    torch.testing.assert_close(flipped[..., [0, 3, 4, 5]], objects[..., [0, 3, 4, 5]])
    torch.testing.assert_close(mirror["route"][..., 1], -batch["route"][..., 1])
    torch.testing.assert_close(mirror["object_class"], batch["object_class"])
    for key, value in mirrored(mirror).items():
        torch.testing.assert_close(value, batch[key])
    raster = torch.arange(6.0).reshape(1, 2, 3)  # columns run left to right
    assert mirrored({**batch, "map": raster})["map"][0, 0].tolist() == [2.0, 1.0, 0.0]


def test_the_mirror_regulariser_lets_a_change_that_follows_the_scene_pass_and_a_shift_not(
    bc_checkpoint: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    policy = _ppo(bc_checkpoint, crash_response=True).policy
    batch = policy.obs_to_tensor(_recorded_observations(2)[1])[0]
    with torch.no_grad():
        assert float(policy.lateral_asymmetry(batch, policy.mean_plan(batch))) < 1e-10  # BC itself

    def moved(shift: Any) -> Any:
        def mean_plan(obs: dict[str, torch.Tensor]) -> torch.Tensor:
            reference = policy.reference_plan(obs)
            delta = torch.zeros(reference.shape[0], 2)
            delta[:, 1] = shift(obs)
            return adjust_plan(reference, speed_lateral(reference) + delta)

        return mean_plan

    # 0.3 m toward the nearest object's side: in the mirror that side is the other one
    toward_object = moved(lambda obs: 0.3 * torch.sign(obs["objects"][:, 0, 1]))
    monkeypatch.setattr(policy, "mean_plan", toward_object)
    assert float(policy.lateral_asymmetry(batch, toward_object(batch))) < 1e-10
    right = moved(lambda obs: torch.full((obs["objects"].shape[0],), -0.3))  # every line 0.3 m right
    monkeypatch.setattr(policy, "mean_plan", right)
    assert float(policy.lateral_asymmetry(batch, right(batch))) == pytest.approx(0.36, rel=1e-4)
    crashed = {**batch, "collided": torch.ones(1, 1)}
    assert float(policy.lateral_asymmetry(crashed, right(crashed))) == 0.0


def test_held_parameters_stay_as_bc_had_them_while_the_rest_and_the_critic_learn(
    bc_checkpoint: Path,
) -> None:
    ppo = _ppo(bc_checkpoint, crash_response=True, held_parameters=("query", "path_head.out"))
    policy = ppo.policy
    before = {n: p.detach().clone() for n, p in policy.actor.named_parameters()}
    ppo.learn(16)
    after = dict(policy.actor.named_parameters())
    held = [n for n in before if n == "query" or n.startswith("path_head.out.")]
    assert held and all(torch.equal(before[n], after[n]) for n in held)
    assert any(not torch.equal(before[n], after[n]) for n in before if n not in held)
    assert policy.critic.path_head.out.weight.requires_grad  # the critic's copy is its own
    with pytest.raises(ValueError, match="'quer' names no PlanT parameter; its modules: .*'query'"):
        _ppo(bc_checkpoint, held_parameters=("quer",))


def test_isolated_post_crash_rows_train_the_crash_response_only(bc_checkpoint: Path) -> None:
    observations = _recorded_observations(3)
    isolated = _ppo(bc_checkpoint, crash_response=True, isolate_crash_rows=True).policy
    plain = _ppo(bc_checkpoint, crash_response=True).policy
    batch = isolated.obs_to_tensor(observations[1])[0]
    with torch.no_grad():
        for policy in (isolated, plain):
            policy.actor.crash_speed_map[1] = -0.5  # so that the map's gradient is not 0
    crashed = {**batch, "collided": torch.ones(1, 1)}
    both = {k: torch.cat([batch[k], crashed[k]]) for k in batch}
    # the same plans, with or without the isolation
    torch.testing.assert_close(isolated.mean_plan(both), plain.mean_plan(both), rtol=0, atol=0)

    def grads(policy: PlanTPolicy, obs: dict) -> tuple[float, float]:
        policy.optimizer.zero_grad()
        policy.mean_plan(obs).pow(2).sum().backward()
        planner = sum(
            float(p.grad.abs().sum())
            for p in policy.actor.parameters()
            if p is not policy.actor.crash_speed_map and p.grad is not None
        )
        assert policy.actor.crash_speed_map is not None and policy.actor.crash_speed_map.grad is not None
        return planner, float(policy.actor.crash_speed_map.grad.abs().sum())

    planner, response = grads(isolated, crashed)
    assert planner == 0.0 and response > 0  # a post-crash row moves the response alone
    planner, response = grads(plain, crashed)
    assert planner > 0 and response > 0  # without isolation it moves the planner too
    planner, _ = grads(isolated, batch)
    assert planner > 0  # the other rows train the planner as before
    with pytest.raises(ValueError, match="isolate_crash_rows needs a PlanT with crash_response"):
        _ppo(bc_checkpoint, crash_response=False, isolate_crash_rows=True)


def test_a_held_lateral_draw_shifts_the_samples_alike_for_noise_hold_decisions(
    bc_checkpoint: Path,
) -> None:
    observation = _recorded_observations(1)[0]
    for hold in (1, 3):
        policy = _ppo(bc_checkpoint, crash_response=True, noise_hold=hold).policy
        obs = policy.obs_to_tensor(observation)[0]
        with torch.no_grad():
            mean = speed_lateral(policy.mean_plan(obs))
            draws = [speed_lateral(policy(obs)[0]) - mean for _ in range(4)]
        lateral_held = [torch.allclose(a[:, 1], b[:, 1]) for a, b in zip(draws, draws[1:], strict=False)]
        assert lateral_held == ([False] * 3 if hold == 1 else [True, True, False]), hold
        # the target speed's draw is new at every decision either way
        assert not any(torch.allclose(a[:, 0], b[:, 0]) for a, b in zip(draws, draws[1:], strict=False))
    with pytest.raises(ValueError, match="noise_hold must be >= 1"):
        _ppo(bc_checkpoint, noise_hold=0)
