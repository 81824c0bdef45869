"""Driver names: ``ppo-nomap:`` is the fine-tuned model with its crash map at identity."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.policies import checkpoint
from plantrl.policies.drivers import make_driver
from plantrl.policies.plant import PlanT, model_preset


def test_nomap_drives_as_the_model_until_a_crash_and_without_its_map_after(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = PlanT(dataclasses.replace(model_preset("tiny"), crash_response=True))
    with torch.no_grad():
        model.crash_speed_map.copy_(torch.tensor([-1.0, 3.0]))  # a learned map: slower gain, +3 m/s
    path = checkpoint.save(tmp_path / "model.pt", model)
    env = PlanTDrivingEnv({"scenario": "parked_obstacle"})
    obs, _ = env.reset(seed=300_000)
    rl, nomap = make_driver(f"ppo:{path}"), make_driver(f"ppo-nomap:{path}")
    assert np.array_equal(rl.act(env, obs), nomap.act(env, obs))  # no collision: the map is idle
    crashed = {**obs, "collided": np.ones_like(obs["collided"])}
    assert not np.allclose(rl.act(env, crashed), nomap.act(env, crashed))
    assert nomap.model.crash_speed_map.abs().sum() == 0


def test_nomap_refuses_a_model_without_a_crash_map(tiny_plant_run: Path) -> None:
    with pytest.raises(ValueError, match="no crash map"):
        make_driver(f"ppo-nomap:{tiny_plant_run}")
