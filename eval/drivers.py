"""Drivers that ``plantrl evaluate`` can run: a name becomes an object with ``reset(env)``
and ``act(env, obs) -> action``. Learned drivers (``bc:RUN``, ``ppo:RUN``) come with the
network and PPO stages."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.il_pretrain.expert import LANE_FOLLOWER, Expert, ExpertConfig


class Driver(Protocol):
    name: str

    def reset(self, env: PlanTDrivingEnv) -> None: ...

    def act(self, env: PlanTDrivingEnv, obs: dict[str, Any]) -> np.ndarray: ...


class PrivilegedDriver:
    """The expert or the lane follower: both read the world directly."""

    def __init__(self, name: str, cfg: ExpertConfig) -> None:
        self.name = name
        self.expert = Expert(cfg)

    def reset(self, env: PlanTDrivingEnv) -> None:
        self.expert.reset()

    def act(self, env: PlanTDrivingEnv, obs: dict[str, Any]) -> np.ndarray:
        assert env.world is not None
        return self.expert.plan(env.world).to_action()


def make_driver(spec: str) -> Driver:
    if spec == "expert":
        return PrivilegedDriver("expert", ExpertConfig())
    if spec == "lane-follower":
        return PrivilegedDriver("lane-follower", LANE_FOLLOWER)
    if spec.startswith(("bc:", "ppo:")):
        raise ValueError(f"driver {spec!r}: learned drivers arrive with the BC and PPO stages")
    raise ValueError(f"unknown driver {spec!r}; known: expert, lane-follower")
