"""``plantrl bench ppo``: PPO throughput with PlanT on our world against SB3's PPO with
``MlpPolicy`` on highway-env's ``highway-fast-v0``, measured in the same process one after
the other.

Both run whole PPO iterations (rollout + update) for about the same number of env steps:

- ours: ``RegularisedPPO`` with ``PlanTPolicy`` (a freshly initialised PlanT of the given
  preset; the weights do not change the cost), the fine-tuning defaults (``n_envs`` envs,
  ``SubprocVecEnv``), no closed-loop evaluation; one env step is one 0.25 s decision;
- reference: SB3 ``PPO("MlpPolicy", "highway-fast-v0")`` with SB3's defaults but the same
  ``n_steps``, one env; one env step is 1 s of driving there.

Reported: env steps (decisions) per second, simulated seconds per wall second, and the
ratio of decisions per second.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

import torch

from plantrl.policies import checkpoint
from plantrl.policies.plant import PlanT, model_preset
from plantrl.policies.sb3_policy import PlanTPolicy
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import RegularisedPPO, make_vec_env


def bench_plant_ppo(
    preset_name: str, decisions: int, n_envs: int, vec_env: str, threads: int, critic_token: str = "value"
) -> dict[str, Any]:
    torch.set_num_threads(threads)
    cfg = FinetuneConfig(
        n_envs=n_envs, vec_env=vec_env, torch_threads=threads, critic_token=critic_token, seeds=(0,)
    )
    n_steps = max(cfg.batch_size // n_envs, min(cfg.n_steps, decisions // n_envs))
    cfg = dataclasses.replace(cfg, n_steps=n_steps)
    with tempfile.TemporaryDirectory() as tmp:
        ckpt = checkpoint.save(Path(tmp) / "model.pt", PlanT(model_preset(preset_name)))
        venv = make_vec_env(cfg)
        try:
            model = RegularisedPPO(
                PlanTPolicy,
                venv,
                n_steps=cfg.n_steps,
                batch_size=cfg.batch_size,
                n_epochs=cfg.n_epochs,
                learning_rate=cfg.lr,
                policy_kwargs=cfg.policy_kwargs(ckpt),
                critic_warmup_iters=0,
                bc_coef=cfg.bc_coef,
                device="cpu",
            )
            start = time.perf_counter()
            model.learn(decisions)
            wall = time.perf_counter() - start
        finally:
            venv.close()
    steps = model.num_timesteps
    return {
        "model_preset": preset_name,
        "n_envs": n_envs,
        "vec_env": vec_env,
        "torch_threads": threads,
        "critic_token": critic_token,
        "n_steps": n_steps,
        "env_steps": steps,
        "seconds": wall,
        "env_steps_per_s": steps / wall,
        "sim_s_per_wall_s": steps * 0.25 / wall,
    }


def bench_highway_mlp(env_steps: int, n_steps: int) -> dict[str, Any]:
    import gymnasium as gym
    import highway_env
    from stable_baselines3 import PPO

    gym.register_envs(highway_env)
    env = gym.make("highway-fast-v0")
    model = PPO("MlpPolicy", env, n_steps=n_steps, batch_size=64, device="cpu")
    start = time.perf_counter()
    model.learn(env_steps)
    wall = time.perf_counter() - start
    steps = model.num_timesteps
    seconds_per_step = 1.0 / env.unwrapped.config["policy_frequency"]  # type: ignore[attr-defined]
    env.close()
    return {
        "env": "highway-fast-v0",
        "env_steps": steps,
        "seconds": wall,
        "env_steps_per_s": steps / wall,
        "sim_s_per_wall_s": steps * seconds_per_step / wall,
    }


def run(
    preset_name: str = "cpu",
    decisions: int = 2048,
    n_envs: int = 2,
    vec_env: str = "subproc",
    threads: int = 2,
    critic_token: str = "value",
) -> dict[str, Any]:
    ours = bench_plant_ppo(preset_name, decisions, n_envs, vec_env, threads, critic_token)
    reference = bench_highway_mlp(max(256, decisions // 4), n_steps=256)
    return {
        "plant_ppo": ours,
        "highway_mlp_ppo": reference,
        "decisions_per_s_ratio": ours["env_steps_per_s"] / reference["env_steps_per_s"],
    }
