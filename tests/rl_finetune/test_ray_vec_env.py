"""``RayVecEnv`` against stable-baselines3's own ``SubprocVecEnv`` (the checks of SB3's
``tests/test_vec_envs.py``: seeded resets, auto-reset with ``terminal_observation``, the
attribute and method calls, wrappers), and a tiny fine-tuning run on it."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import SubprocVecEnv

from plantrl.rl_finetune.finetune import finetune
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ray_vec_env import RayVecEnv


class WalkEnv(gym.Env):
    """A seeded random walk with a Dict observation that ends after 3 to 6 steps, truncated
    or terminated depending on the draw."""

    observation_space = spaces.Dict(
        {"position": spaces.Box(-np.inf, np.inf, (2,), np.float32), "step": spaces.Discrete(10)}
    )
    action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def __init__(self, index: int) -> None:
        self.index = index
        self.label = f"env {index}"
        self.pos = np.zeros(2, np.float32)
        self.t, self.length = 0, 3

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.pos = self.np_random.normal(size=2).astype(np.float32)
        self.t, self.length = 0, int(self.np_random.integers(3, 7))
        if options and "offset" in options:
            self.pos += np.float32(options["offset"])
        return self._obs(), {"start": self.pos.copy()}

    def step(self, action):
        self.pos = (self.pos + action + self.np_random.normal(scale=0.1, size=2)).astype(np.float32)
        self.t += 1
        end = self.t >= self.length
        terminated = end and self.length % 2 == 0
        return self._obs(), float(-np.abs(self.pos).sum()), terminated, end and not terminated, {"t": self.t}

    def _obs(self):
        return {"position": self.pos.copy(), "step": self.t}

    def double(self, x: float) -> float:
        return 2 * x + self.index


@pytest.fixture(autouse=True)
def _envs_by_value(ray_address: str) -> None:
    """Ray's workers cannot import this test module: send ``WalkEnv`` by value."""
    import ray

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _fns(n: int):
    return [lambda i=i: Monitor(WalkEnv(i)) for i in range(n)]


def _rollout(venv, steps: int = 25) -> list:
    venv.seed(7)
    venv.set_options([{}, {"offset": 3.0}, {}])
    out = [("reset", venv.reset(), list(venv.reset_infos))]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        actions = rng.uniform(-1, 1, size=(venv.num_envs, 2)).astype(np.float32)
        obs, rewards, dones, infos = venv.step(actions)
        out.append(("step", obs, rewards, dones, infos, list(venv.reset_infos)))
    return out


def _assert_same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            if key == "episode":  # Monitor's record: its "t" is wall time
                assert (a[key]["r"], a[key]["l"]) == (b[key]["r"], b[key]["l"])
            else:
                _assert_same(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    else:
        assert a == b


@pytest.mark.parametrize("envs_per_actor", [2, 3])  # two actors, one
def test_the_same_rollouts_as_subproc(ray_address: str, envs_per_actor: int) -> None:
    ray_env = RayVecEnv(_fns(3), envs_per_actor=envs_per_actor)
    subproc = SubprocVecEnv(_fns(3), start_method="spawn")
    try:
        ours, theirs = _rollout(ray_env), _rollout(subproc)
    finally:
        ray_env.close()
        subproc.close()
    _assert_same(ours, theirs)
    # the rollout crossed episode ends: auto-reset kept the last observation
    ends = [info for step in ours[1:] for info in step[4] if "terminal_observation" in info]
    assert ends and all("episode" in info for info in ends)  # Monitor's episode record too
    truncated = [info["TimeLimit.truncated"] for info in ends]
    assert True in truncated and False in truncated
    assert ours[0][2][1]["start"][0] > 1.0  # the options reached env 1 only


def test_attributes_methods_and_wrappers(ray_address: str) -> None:
    venv = RayVecEnv(_fns(3), envs_per_actor=2)
    try:
        assert venv.num_envs == 3 and isinstance(venv.observation_space, spaces.Dict)
        assert venv.get_attr("label") == ["env 0", "env 1", "env 2"]
        assert venv.get_attr("label", indices=[2, 0]) == ["env 2", "env 0"]
        venv.set_attr("label", "x", indices=1)
        assert venv.get_attr("label") == ["env 0", "x", "env 2"]
        assert venv.env_method("double", 5.0) == [10.0, 11.0, 12.0]
        assert venv.env_method("double", x=1.0, indices=[1, 2]) == [3.0, 4.0]
        assert venv.env_is_wrapped(Monitor) == [True, True, True]
        assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False, False]
        assert venv.has_attr("label") and not venv.has_attr("no_such_attribute")
    finally:
        venv.close()
    venv.close()  # closing twice is allowed, as for SB3's VecEnvs
    with pytest.raises(ValueError, match="envs_per_actor"):
        RayVecEnv(_fns(1), envs_per_actor=0)
    with pytest.raises(ValueError, match="need 3 CPUs, the Ray cluster has 2"):
        RayVecEnv(_fns(3), envs_per_actor=1)  # the test instance has 2 CPUs


@pytest.mark.slow
def test_a_tiny_finetune_on_ray_envs_gives_the_subproc_model(
    ray_address: str, tiny_plant_run: Path, tmp_path: Path
) -> None:
    digests = {}
    for vec_env in ("subproc", "ray"):
        cfg = FinetuneConfig(
            total_decisions=64,
            n_envs=2,
            vec_env=vec_env,
            n_steps=16,
            batch_size=16,
            n_epochs=1,
            eval_every=0,
            critic_warmup_iters=1,
            torch_threads=1,
            seeds=(3,),
        )
        finetune(tiny_plant_run, tmp_path / vec_env, cfg, progress_bar=False)
        digests[vec_env] = hashlib.sha256((tmp_path / vec_env / "model.pt").read_bytes()).hexdigest()
    assert digests["ray"] == digests["subproc"]
