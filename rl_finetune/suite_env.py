"""One gymnasium env over a suite split, for PPO: each ``reset`` starts the next (scenario,
seed) route of the split, in an order shuffled by the env's own seed, so parallel envs see
different routes. Observations carry the privileged keys (for the critic only); episodes go
on after a collision (the base env never ends one there)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.suites import get_suite
from plantrl.rl_finetune.rewards import RewardConfig, RewardWrapper


class SuiteEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, suite: str = "short", split: str = "train", shuffle_seed: int = 0) -> None:
        super().__init__()
        if split == "probe":
            raise ValueError("probe seeds are for the insight probes only, never for RL training")
        self.pairs = get_suite(suite).pairs(split)
        self._envs: dict[str, PlanTDrivingEnv] = {}
        first = self._env(self.pairs[0][0])
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self._order = np.random.default_rng(shuffle_seed).permutation(len(self.pairs))
        self._next = 0
        self.current: PlanTDrivingEnv = first
        self.route: tuple[str, int] = self.pairs[0]

    def _env(self, scenario: str) -> PlanTDrivingEnv:
        if scenario not in self._envs:
            self._envs[scenario] = PlanTDrivingEnv(
                {"scenario": scenario, "observation": {"privileged": True}}
            )
        return self._envs[scenario]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:  # a new seed reshuffles the route order
            self._order = np.random.default_rng(seed).permutation(len(self.pairs))
            self._next = 0
        self.route = self.pairs[int(self._order[self._next % len(self.pairs)])]
        self._next += 1
        self.current = self._env(self.route[0])
        obs, info = self.current.reset(seed=self.route[1], options=options)
        info["route"] = self.route
        return obs, info

    def step(self, action: np.ndarray):
        return self.current.step(action)


def make_env(
    suite: str, split: str, shuffle_seed: int, reward: RewardConfig | None = None, gamma: float = 0.99
) -> gym.Env:
    """The suite env with the fine-tuning reward; ``gamma``: PPO's, for the reward's shaping."""
    return RewardWrapper(SuiteEnv(suite, split, shuffle_seed), reward, gamma)
