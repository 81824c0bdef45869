"""Drivers that ``plantrl evaluate`` can run: a name becomes an object with ``reset(env)``
and ``act(env, obs) -> action``: ``expert``, ``lane-follower``, ``bc:RUN`` (a BC run folder
or a PlanT checkpoint file); ``ppo:RUN`` comes with the PPO stage."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.plan import Plan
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


class PlanTDriver:
    """A PlanT checkpoint driving from the observation tokens alone."""

    def __init__(self, name: str, checkpoint_path: Path) -> None:
        import torch

        from plantrl.policies import checkpoint

        self.name = name
        torch.set_num_threads(1)  # batch 1 gains nothing from more; evaluation runs in parallel workers
        self.model, self.meta = checkpoint.load(checkpoint_path)
        self.model.eval()
        self._torch = torch

    def reset(self, env: PlanTDrivingEnv) -> None:
        return None

    def act(self, env: PlanTDrivingEnv, obs: dict[str, Any]) -> np.ndarray:
        torch = self._torch
        batch = {
            k: torch.as_tensor(np.asarray(obs[k]))[None]
            for k in ("objects", "object_class", "route", "speed_limit", "map")
            if k in obs
        }
        with torch.no_grad():
            out = self.model(batch)
        plan = Plan(out["path"][0].double().numpy(), out["waypoints"][0].double().numpy())
        return plan.to_action()


def make_driver(spec: str) -> Driver:
    if spec == "expert":
        return PrivilegedDriver("expert", ExpertConfig())
    if spec == "lane-follower":
        return PrivilegedDriver("lane-follower", LANE_FOLLOWER)
    if spec.startswith("bc:"):
        path = Path(spec[3:])
        return PlanTDriver(spec, path / "model.pt" if path.is_dir() else path)
    if spec.startswith("ppo:"):
        raise ValueError(f"driver {spec!r}: PPO checkpoints arrive with the PPO stage")
    raise ValueError(f"unknown driver {spec!r}; known: expert, lane-follower, bc:RUN")
