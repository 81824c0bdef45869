"""``RayVecEnv``: stable-baselines3's ``VecEnv`` with its sub-envs in Ray actors, so one PPO
run can take its rollouts from a cluster while its learner sits elsewhere
(``FinetuneConfig.vec_env = "ray"``; the ``[ray]`` extra).

Each actor holds several envs (``envs_per_actor``): one Ray call costs about 1.6 ms against
a 3.3 ms env step, so an actor per env would spend a third of its time on calls. Inside an
actor every command does what SB3's ``SubprocVecEnv`` worker does for each of its envs (the
same auto-reset, ``terminal_observation``, ``TimeLimit.truncated`` and seeding), so for the
same seeds both return the same rollouts (``tests/rl_finetune/test_ray_vec_env.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from plantrl.parallel import connect_ray

ENVS_PER_ACTOR = 4


class EnvGroup:
    """The body of one Ray actor: a few envs, each driven as ``SubprocVecEnv._worker`` does."""

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]]) -> None:
        self.envs = [fn() for fn in env_fns]
        # the info of each env's latest reset, sent with every step as SB3's worker does
        self.reset_infos: list[dict] = [{} for _ in self.envs]

    def spaces(self) -> tuple[gym.Space, gym.Space]:
        return self.envs[0].observation_space, self.envs[0].action_space

    def reset(self, seeds: Sequence[int | None], options: Sequence[dict]) -> list[tuple[Any, dict]]:
        out = []
        for k, (env, seed, option) in enumerate(zip(self.envs, seeds, options, strict=True)):
            maybe_options = {"options": option} if option else {}
            observation, self.reset_infos[k] = env.reset(seed=seed, **maybe_options)
            out.append((observation, self.reset_infos[k]))
        return out

    def step(self, actions: Sequence[np.ndarray]) -> list[tuple[Any, SupportsFloat, bool, dict, dict]]:
        out = []
        for k, (env, action) in enumerate(zip(self.envs, actions, strict=True)):
            observation, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if done:  # keep the last observation, then start the next episode
                info["terminal_observation"] = observation
                observation, self.reset_infos[k] = env.reset()
            out.append((observation, reward, done, info, self.reset_infos[k]))
        return out

    def render(self) -> list[Any]:
        return [env.render() for env in self.envs]

    def get_attr(self, name: str, local: Sequence[int]) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(name) for i in local]

    def has_attr(self, name: str) -> bool:
        try:
            for env in self.envs:
                env.get_wrapper_attr(name)
        except AttributeError:
            return False
        return True

    def set_attr(self, name: str, value: Any, local: Sequence[int]) -> None:
        for i in local:
            setattr(self.envs[i], name, value)

    def env_method(self, name: str, args: tuple, kwargs: dict, local: Sequence[int]) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in local]

    def is_wrapped(self, wrapper_class: type[gym.Wrapper], local: Sequence[int]) -> list[bool]:
        return [is_wrapped(self.envs[i], wrapper_class) for i in local]

    def close(self) -> None:
        for env in self.envs:
            env.close()


class RayVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``ceil(n / envs_per_actor)`` Ray actors of one CPU each, on the
    Ray instance ``plantrl.parallel.connect_ray`` gives (``RAY_ADDRESS``, or a local one)."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], envs_per_actor: int = ENVS_PER_ACTOR) -> None:
        if envs_per_actor < 1:
            raise ValueError(f"envs_per_actor must be >= 1, got {envs_per_actor}")
        n = len(env_fns)
        self._groups = [list(range(i, min(i + envs_per_actor, n))) for i in range(0, n, envs_per_actor)]
        ray = connect_ray(len(self._groups))
        self._ray = ray
        # an actor holds its CPU for its whole life: more actors than CPUs would wait for ever
        cpus = ray.cluster_resources().get("CPU", 0)
        if len(self._groups) > cpus:
            raise ValueError(
                f"RayVecEnv: {n} envs at {envs_per_actor} per actor need {len(self._groups)} CPUs, "
                f"the Ray cluster has {cpus:g}; put more envs in each actor or add nodes"
            )
        actor = ray.remote(num_cpus=1)(EnvGroup)
        self._actors = [actor.remote([env_fns[i] for i in group]) for group in self._groups]
        # where each env lives: (actor, index inside it)
        self._where = [(a, k) for a, group in enumerate(self._groups) for k in range(len(group))]
        self._pending: list[Any] = []
        self.closed = False
        observation_space, action_space = ray.get(self._actors[0].spaces.remote())
        super().__init__(len(env_fns), observation_space, action_space)

    # ------------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        self._pending = [
            actor.step.remote([actions[i] for i in group])
            for actor, group in zip(self._actors, self._groups, strict=True)
        ]

    def step_wait(self) -> VecEnvStepReturn:
        results = [r for part in self._ray.get(self._pending) for r in part]
        self._pending = []
        obs, rews, dones, infos, self.reset_infos = zip(*results, strict=True)  # type: ignore[assignment]
        return _stack_obs(obs, self.observation_space), np.stack(rews), np.stack(dones), infos  # type: ignore[return-value]

    def reset(self) -> VecEnvObs:
        refs = [
            actor.reset.remote([self._seeds[i] for i in group], [self._options[i] for i in group])
            for actor, group in zip(self._actors, self._groups, strict=True)
        ]
        results = [r for part in self._ray.get(refs) for r in part]
        obs, self.reset_infos = zip(*results, strict=True)  # type: ignore[assignment]
        self._reset_seeds()  # seeds and options are used once, as SB3's VecEnvs do
        self._reset_options()
        return _stack_obs(obs, self.observation_space)

    def close(self) -> None:
        if self.closed:
            return
        if self._pending:
            self._ray.get(self._pending)
        self._ray.get([actor.close.remote() for actor in self._actors])
        for actor in self._actors:
            self._ray.kill(actor)
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [img for part in self._ray.get([a.render.remote() for a in self._actors]) for img in part]

    # ------------------------------------------------------------------ attributes and methods
    def _by_actor(self, indices: VecEnvIndices) -> list[tuple[int, list[int]]]:
        """(actor, its local indices) for the wanted envs, in the order asked."""
        out: list[tuple[int, list[int]]] = []
        for i in self._get_indices(indices):
            a, k = self._where[i]
            if out and out[-1][0] == a:
                out[-1][1].append(k)
            else:
                out.append((a, [k]))
        return out

    def _gather(self, method: str, indices: VecEnvIndices, *args: Any) -> list[Any]:
        refs = [getattr(self._actors[a], method).remote(*args, local) for a, local in self._by_actor(indices)]
        return [x for part in self._ray.get(refs) for x in part]

    def has_attr(self, attr_name: str) -> bool:
        return all(self._ray.get([a.has_attr.remote(attr_name) for a in self._actors]))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._gather("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ray.get(
            [self._actors[a].set_attr.remote(attr_name, value, local) for a, local in self._by_actor(indices)]
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        return self._gather("env_method", indices, method_name, method_args, method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._gather("is_wrapped", indices, wrapper_class)


def _stack_obs(obs: Sequence[Any], space: gym.Space) -> VecEnvObs:
    """One array per key with the env index first, as SB3's VecEnvs return them."""
    if isinstance(space, gym.spaces.Dict):
        return {key: np.stack([o[key] for o in obs]) for key in space.spaces}
    if isinstance(space, gym.spaces.Tuple):
        return tuple(np.stack([o[i] for o in obs]) for i in range(len(space.spaces)))
    return np.stack(obs)
