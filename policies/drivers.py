"""Drivers that ``plantrl evaluate`` can run: a name becomes an object with ``reset(env)``
and ``act(env, obs) -> action``: ``expert``, ``lane-follower``, ``bc:RUN`` (a BC run folder
or a PlanT checkpoint file), ``ppo:RUN`` (a fine-tuning run folder, whose ``model.pt`` is
the actor exported as a PlanT checkpoint, or such a file) and ``ppo-nomap:RUN``, the same
model with its crash map set to identity: what PlanT's weights learned without the two
numbers that act only after a collision."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.observation import map_raster, token_rows
from plantrl.envs.plan import Plan
from plantrl.policies.expert import LANE_FOLLOWER, Expert, ExpertConfig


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

    def __init__(self, name: str, checkpoint_path: Path, identity_crash_map: bool = False) -> None:
        """``checkpoint_path``: a checkpoint file or a run folder holding ``model.pt``;
        ``identity_crash_map``: the crash map (fine-tuned models only) back at identity."""
        # torch loads only when a model drives: expert and lane-follower workers stay numpy-only
        import torch

        from plantrl.policies import checkpoint
        from plantrl.policies.plant import INPUT_KEYS

        self.name = name
        torch.set_num_threads(1)  # batch 1 gains nothing from more; evaluation runs in parallel workers
        self.model, self.meta = checkpoint.load(checkpoint.resolve(checkpoint_path))
        self.model.eval()
        if identity_crash_map:
            if self.model.crash_speed_map is None:
                raise ValueError(f"{name}: {checkpoint_path} has no crash map (not a fine-tuned model)")
            with torch.no_grad():
                self.model.crash_speed_map.zero_()
        self._torch = torch
        self._input_keys = INPUT_KEYS

    def reset(self, env: PlanTDrivingEnv) -> None:
        return None

    def _run(self, env: PlanTDrivingEnv, obs: dict[str, Any], need_attention: bool = False) -> dict[str, Any]:
        torch = self._torch
        if self.model.cfg.map_token and "map" not in obs:
            # the env renders no raster by default (it costs 4 to 60 ms a decision), so a
            # map-token model has it rendered here, from the same world and function
            assert env.world is not None
            obs = {**obs, "map": map_raster(env.world)}
        batch = {k: torch.as_tensor(np.asarray(obs[k]))[None] for k in self._input_keys if k in obs}
        with torch.no_grad():
            return self.model(batch, need_attention=need_attention)

    def act(self, env: PlanTDrivingEnv, obs: dict[str, Any]) -> np.ndarray:
        out = self._run(env, obs)
        return Plan(out["path"][0].double().numpy(), out["waypoints"][0].double().numpy()).to_action()

    def plan_with_attention(self, env: PlanTDrivingEnv, obs: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """The action and, per actor row of the env's world, how much the plan queries
        attend to its token (scaled so the most attended object is 1; 0 for non-tokens)."""

        out = self._run(env, obs, need_attention=True)
        action = Plan(out["path"][0].double().numpy(), out["waypoints"][0].double().numpy()).to_action()
        assert env.world is not None
        rows, _ = token_rows(env.world, env.cfg.observation)
        per_row = np.zeros(len(env.world.actors))
        weights = out["object_attention"][0].numpy()[: rows.size]
        per_row[rows] = weights / max(float(weights.max()), 1e-12) if rows.size else 0.0
        return action, per_row


def make_driver(spec: str) -> Driver:
    if spec == "expert":
        return PrivilegedDriver("expert", ExpertConfig())
    if spec == "lane-follower":
        return PrivilegedDriver("lane-follower", LANE_FOLLOWER)
    for prefix in ("bc:", "ppo:", "ppo-nomap:"):
        if spec.startswith(prefix):
            path = Path(spec[len(prefix) :])
            return PlanTDriver(spec, path, identity_crash_map=prefix == "ppo-nomap:")
    raise ValueError(f"unknown driver {spec!r}; known: expert, lane-follower, bc:RUN, ppo:RUN, ppo-nomap:RUN")
