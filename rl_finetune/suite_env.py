"""One gymnasium env over a suite split, for PPO: each ``reset`` starts the next (scenario,
seed) route of the split, in an order shuffled by the env's own seed, so parallel envs see
different routes; a ``focus_share`` of the episodes instead start the next route of the
``focus`` scenarios (a second shuffled order), or, with ``focus_weights``, a route of a
scenario drawn by those weights, to give PPO more of the scenes where the IL fails.
Observations carry the privileged keys (for the critic only); episodes go on after a
collision (the base env never ends one there).

``CrashInjection`` gives a share of the training episodes one crash that no driver avoids
(``perturb.crash_ahead``), at a random time: the policy's own crashes are too rare for PPO
to learn what to do after one. ``PoseInjection`` starts a share of the episodes close
before the route's obstacle with the ego rotated, where every packaged start is aligned and
70 m or more before it. Train seeds only: the env refuses probe seeds, and the evaluation
during training runs its own envs without either."""

from __future__ import annotations

from collections import Counter
from typing import Any

import gymnasium as gym
import numpy as np

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.perturb import (
    CRASH_MIN_SPEED,
    Perturbation,
    Selector,
    crash_ahead,
    place_ego_before,
    rotate_ego,
)
from plantrl.envs.scenes import Scene
from plantrl.envs.suites import get_suite
from plantrl.rl_finetune.rewards import RewardConfig, RewardWrapper


class SuiteEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(
        self,
        suite: str = "short",
        split: str = "train",
        shuffle_seed: int = 0,
        focus: tuple[str, ...] = (),
        focus_share: float = 0.0,
        focus_weights: tuple[float, ...] = (),
    ) -> None:
        super().__init__()
        if split == "probe":
            raise ValueError("probe seeds are for the insight probes only, never for RL training")
        if not 0.0 <= focus_share <= 1.0:
            raise ValueError(f"SuiteEnv: focus_share must be in [0, 1], got {focus_share}")
        if focus_share > 0 and not focus:
            raise ValueError("SuiteEnv: focus_share > 0 needs focus, the scenarios to draw more of")
        self.pairs = get_suite(suite).pairs(split)
        known = sorted({scenario for scenario, _ in self.pairs})
        unknown = sorted(set(focus) - set(known))
        if unknown:
            raise ValueError(f"SuiteEnv: focus {unknown} not in {suite}/{split}; its scenarios: {known}")
        self.focus_pairs = [pair for pair in self.pairs if pair[0] in focus]
        self.focus_share = focus_share
        self._focus_p = focus_route_probabilities(self.focus_pairs, focus, focus_weights)
        self._envs: dict[str, PlanTDrivingEnv] = {}
        first = self._env(self.pairs[0][0])
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self._shuffle(shuffle_seed)
        self.current: PlanTDrivingEnv = first
        self.route: tuple[str, int] = self.pairs[0]

    def _shuffle(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self._order = rng.permutation(len(self.pairs))
        self._focus_order = rng.permutation(len(self.focus_pairs))
        self._next = self._next_focus = 0
        self._focus_rng = np.random.default_rng([seed, 1])  # apart from the orders' stream

    def _env(self, scenario: str) -> PlanTDrivingEnv:
        if scenario not in self._envs:
            self._envs[scenario] = PlanTDrivingEnv(
                {"scenario": scenario, "observation": {"privileged": True}}
            )
        return self._envs[scenario]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:  # a new seed reshuffles the route orders
            self._shuffle(seed)
        if self._focus_rng.random() < self.focus_share:  # drawn every episode, 0 or not
            if self._focus_p is None:
                index = self._focus_order[self._next_focus % len(self.focus_pairs)]
                self._next_focus += 1
            else:
                index = self._focus_rng.choice(len(self.focus_pairs), p=self._focus_p)
            self.route = self.focus_pairs[int(index)]
        else:
            self.route = self.pairs[int(self._order[self._next % len(self.pairs)])]
            self._next += 1
        self.current = self._env(self.route[0])
        obs, info = self.current.reset(seed=self.route[1], options=options)
        info["route"] = self.route
        return obs, info

    def step(self, action: np.ndarray):
        return self.current.step(action)


def focus_route_probabilities(
    pairs: list[tuple[str, int]], focus: tuple[str, ...], weights: tuple[float, ...]
) -> np.ndarray | None:
    """Each focus route's probability when its scenario is drawn by ``weights`` (one per
    ``focus`` scenario, >= 0, not all 0) and its route uniformly; None without weights."""
    if not weights:
        return None
    if len(weights) != len(focus) or any(not w >= 0 for w in weights) or not sum(weights) > 0:
        raise ValueError(
            f"SuiteEnv: focus_weights must be one weight >= 0 per focus scenario, not all 0; "
            f"got {weights} for {focus}"
        )
    share = dict(zip(focus, weights, strict=True))
    count = Counter(scenario for scenario, _ in pairs)
    p = np.array([share[s] / count[s] for s, _ in pairs])
    return p / p.sum()


INJECT_WINDOW_S = (3.0, 25.0)  # when in an episode the crash may come (episodes run 40 to 60 s)


class CrashInjection(gym.Wrapper):
    """With probability ``probability`` per episode, one unavoidable crash at a time drawn
    from ``window_s``, or the first decision after it at which the ego drives. The
    collision is taken out of ``info["events"]["collisions"]`` (the policy did not cause it,
    so it earns no collision penalty) and flagged in ``info["injected_crash"]``; what comes
    after it (the ``collided`` flag, post-crash driving) stays, for that is what to learn."""

    def __init__(
        self, env: gym.Env, probability: float, seed: int, window_s: tuple[float, float] = INJECT_WINDOW_S
    ) -> None:
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"CrashInjection: probability must be in [0, 1], got {probability}")
        if not 0.0 <= window_s[0] <= window_s[1]:
            raise ValueError(f"CrashInjection: window_s must be (from, to), 0 <= from <= to; got {window_s}")
        super().__init__(env)
        self.probability = probability
        self.window_s = window_s
        self.rng = np.random.default_rng(seed)
        self.at_t: float | None = None
        self.injected_id: int | None = None

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        # both numbers drawn every episode, so that one episode's draw does not shift the next's
        inject, at_t = self.rng.random() < self.probability, self.rng.uniform(*self.window_s)
        self.at_t = float(at_t) if inject else None
        self.injected_id = None
        return obs, info

    def step(self, action: np.ndarray):
        driving = self.env.unwrapped
        assert isinstance(driving, SuiteEnv)
        world = driving.current.world
        assert world is not None and world.ego is not None
        fired = False
        due = self.at_t is not None and self.injected_id is None and world.t >= self.at_t
        if due and float(world.actors.speed[world.ego]) > CRASH_MIN_SPEED:
            self.injected_id = crash_ahead(driving.current)
            fired = True
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.injected_id is not None:
            events = info["events"]
            events["collisions"] = [c for c in events["collisions"] if c["other_id"] != self.injected_id]
        info["injected_crash"] = fired
        return obs, reward, terminated, truncated, info


# The obstacles a start may be placed before, the first present one of each scene: the works,
# the accident and the parked car (each family's warning sign, where drawn, comes first)
OBSTACLES = (Selector(tag="construction"), Selector(tag="accident"), Selector(tag="parked_obstacle"))
POSE_DISTANCE_M = (10.0, 40.0)  # front bumper to the obstacle's first part: inside its bypass zone
POSE_YAW_DEG = (-30.0, 30.0)  # either way, about twice what a bypass itself turns


def first_obstacle(scene: Scene) -> Selector | None:
    """The first of ``OBSTACLES`` the scene holds, or None."""
    return next((selector for selector in OBSTACLES if selector.rows(scene).size), None)


def near_obstacle(distance: float, yaw_deg: float) -> Perturbation:
    """The ego ``distance`` m before the scene's obstacle, turned by ``yaw_deg`` (+ left); a
    scene without one of ``OBSTACLES`` stays as it is."""
    turn = rotate_ego(yaw_deg)

    def fn(scene: Scene) -> None:
        selector = first_obstacle(scene)
        if selector is not None:
            place_ego_before(selector, distance).fn(scene)
            turn.fn(scene)

    return Perturbation(f"near_obstacle({distance:.1f} m, {yaw_deg:+.1f} deg)", fn)


class PoseInjection(gym.Wrapper):
    """With probability ``probability`` per episode, the route starts ``POSE_DISTANCE_M``
    before its obstacle with the ego rotated within ``POSE_YAW_DEG`` (``near_obstacle``), so
    that PPO drives the poses of the distance and rotation probes (insights 2 and 4) on train
    seeds, with the oncoming traffic as drawn. ``info["pose_injected"]`` says whether this
    episode's start was moved; routes without an obstacle, or whose obstacle stands too close
    to the start for the drawn distance, start as packaged."""

    def __init__(self, env: SuiteEnv, probability: float, seed: int) -> None:
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"PoseInjection: probability must be in [0, 1], got {probability}")
        super().__init__(env)
        self.probability = probability
        self.rng = np.random.default_rng(seed)
        self.moved = False

    def _pose(self, distance: float, yaw_deg: float) -> Perturbation:
        pose = near_obstacle(distance, yaw_deg)

        def fn(scene: Scene) -> None:
            try:
                pose.fn(scene)
            except ValueError:  # the pose lies off this route (its obstacle is near the start)
                return  # place_ego_before checks before it moves anything: the start is as built
            self.moved = first_obstacle(scene) is not None

        return Perturbation(pose.name, fn)

    def reset(self, **kwargs: Any):
        # all three numbers drawn every episode, so that one episode's draw does not shift the next's
        inject = self.rng.random() < self.probability
        distance, yaw = self.rng.uniform(*POSE_DISTANCE_M), self.rng.uniform(*POSE_YAW_DEG)
        options = dict(kwargs.pop("options", None) or {})
        self.moved = False
        if inject:
            options["perturbation"] = self._pose(float(distance), float(yaw))
        obs, info = self.env.reset(options=options, **kwargs)
        info["pose_injected"] = self.moved
        return obs, info


def make_env(
    suite: str,
    split: str,
    shuffle_seed: int,
    reward: RewardConfig | None = None,
    gamma: float = 0.99,
    crash_injection: float = 0.0,
    pose_injection: float = 0.0,
    focus: tuple[str, ...] = (),
    focus_share: float = 0.0,
    focus_weights: tuple[float, ...] = (),
) -> gym.Env:
    """The suite env with the fine-tuning reward; ``gamma``: PPO's, for the reward's shaping;
    ``crash_injection``: the share of episodes with an injected crash (``CrashInjection``);
    ``pose_injection``: the share that start close before the obstacle, rotated (``PoseInjection``);
    ``focus``, ``focus_share``, ``focus_weights``: the scenarios that share of the episodes is
    drawn from, and by what weights (``SuiteEnv``)."""
    suite_env = SuiteEnv(suite, split, shuffle_seed, focus, focus_share, focus_weights)
    env: gym.Env = suite_env
    if pose_injection > 0:
        # its own stream, apart from the crash injection's (a seed offset by a prime)
        env = PoseInjection(suite_env, pose_injection, seed=shuffle_seed + 7919)
    if crash_injection > 0:
        env = CrashInjection(env, crash_injection, seed=shuffle_seed)
    return RewardWrapper(env, reward, gamma)
