"""The fine-tuning reward: named terms computed from the env's per-decision events.

Each term has a raw value per decision (with a unit) and a weight; the reward is the sum of
weight x raw. Terms (raw value):

- ``progress``: route progress this decision, metres (the events carry the progress so
  far; the shaper takes the difference);
- ``collision_vehicle`` / ``collision_pedestrian`` / ``collision_static``: for each new
  collision of that class while the ego moves, ``1 + impact_speed / IMPACT_SCALE`` (a 5 m/s
  impact costs twice a touch); emergency vehicles are vehicles, layout (fences) is static;
- ``post_crash``: metres driven this decision after a collision before the ego has stopped
  (the shortcut the paper found: PlanT keeps driving after a crash);
- ``post_crash_speeding`` (off by default): while the ego has not stopped since a crash, how far its speed at
  the end of the decision is above a braking envelope, m/s: the speed at the impact less
  ``ENVELOPE_DECEL`` (4 m/s^2) for every second since, floored at 0. Why: ``post_crash``
  alone gives small changes of speed no signal, since driving a little slower after a crash
  only defers metres until the ego stops; and PPO's per-decision noise almost never brakes
  for long enough to stop. Above the envelope, every decision of braking pays at once, and
  holding a slow speed stops paying as the envelope falls, so the best reply is to stop;
- ``red_light``, ``stop_sign``: infractions counted this decision;
- ``off_route``: metres driven off the route this decision;
- ``comfort`` (off by default): change of the plan's target speed since the last decision,
  m/s.

Weights are negative for penalties. An unknown term name raises.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from plantrl.envs.plan import Plan
from plantrl.eval.metrics import collision_class

IMPACT_SCALE = 5.0  # m/s
ENVELOPE_DECEL = 4.0  # m/s^2: half of full braking (8 m/s^2), so a stop meets it with room to spare
TERMS = (
    "progress",
    "collision_vehicle",
    "collision_pedestrian",
    "collision_static",
    "post_crash",
    "post_crash_speeding",
    "red_light",
    "stop_sign",
    "off_route",
    "comfort",
)
# Scaled so a 250 m route earns 2.5: returns stay near 1, where a fresh value head can
# follow them within the critic warm-up. A 5 m/s vehicle impact costs as much as 200 m of
# progress; a metre driven on after a crash ten times what a metre of progress earns. Braking
# post_crash_speeding at -0.1 (as measured) costs 0.4 per decision for driving on at 10 m/s a
# second after the crash, and 1.0 from 2.5 s on.
DEFAULT_WEIGHTS = {
    "progress": 0.01,
    "collision_vehicle": -1.0,
    "collision_pedestrian": -2.0,
    "collision_static": -0.6,
    "post_crash": -0.1,
    "post_crash_speeding": 0.0,  # off: see docs/ppo.md, "Seeing the crash"
    "red_light": -0.5,
    "stop_sign": -0.3,
    "off_route": -0.02,
    "comfort": 0.0,
}


@dataclass(frozen=True)
class RewardConfig:
    weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))

    def __post_init__(self) -> None:
        unknown = sorted(set(self.weights) - set(TERMS))
        if unknown:
            raise ValueError(f"RewardConfig.weights: unknown reward terms {unknown}; known: {list(TERMS)}")
        for name, w in self.weights.items():
            if not np.isfinite(w):
                raise ValueError(f"RewardConfig.weights[{name!r}] must be finite, got {w}")

    @classmethod
    def with_weights(cls, **weights: float) -> RewardConfig:
        """The defaults with some weights replaced (unknown names raise)."""
        return cls({**DEFAULT_WEIGHTS, **weights})


def raw_terms(
    events: dict[str, Any], progress_gain: float, speed_change: float = 0.0, envelope: float | None = None
) -> dict[str, float]:
    """Raw value of every term for one decision's ``info["events"]``; ``progress_gain`` is
    this decision's route progress (the events hold the total so far); ``envelope`` the
    post-crash speed envelope at the decision's end, m/s (None: no crash to stop from)."""
    raw = dict.fromkeys(TERMS, 0.0)
    raw["progress"] = float(progress_gain)
    for c in events["collisions"]:
        if not c["ego_standing"]:
            raw[f"collision_{collision_class(c['other_class'])}"] += 1.0 + c["impact_speed"] / IMPACT_SCALE
    raw["post_crash"] = float(events["post_crash_driving_m"])
    if envelope is not None and events["crashed_unstopped"]:
        raw["post_crash_speeding"] = max(0.0, float(events["ego_speed"]) - envelope)
    raw["red_light"] = float(len(events["red_lights"]))
    raw["stop_sign"] = float(len(events["stop_signs"]))
    raw["off_route"] = float(events["off_route_m"])
    raw["comfort"] = abs(speed_change)
    return raw


class RewardShaper:
    """Weighted terms decision by decision over one episode (it remembers the progress and
    target speed of the decision before, and the time and speed of the last crash not yet
    followed by a stop)."""

    def __init__(self, cfg: RewardConfig | None = None) -> None:
        self.cfg = cfg or RewardConfig()
        self.reset()

    def reset(self) -> None:
        self._progress = 0.0
        self._speed: float | None = None
        self._crash: tuple[float, float] | None = None  # (t, ego speed) of the crash to stop from

    def step(self, events: dict[str, Any], target_speed: float) -> dict[str, float]:
        gain = float(events["progress_m"]) - self._progress
        self._progress = float(events["progress_m"])
        change = 0.0 if self._speed is None else target_speed - self._speed
        self._speed = target_speed
        moving_hits = [c for c in events["collisions"] if not c["ego_standing"]]
        if moving_hits:  # a new crash restarts the envelope from its impact
            self._crash = (float(moving_hits[-1]["t"]), float(moving_hits[-1]["ego_speed"]))
        envelope = None
        if self._crash is not None:
            t0, v0 = self._crash
            envelope = max(0.0, v0 - ENVELOPE_DECEL * (float(events["t"]) - t0))
        if not events["crashed_unstopped"]:
            self._crash = None
        raw = raw_terms(events, gain, change, envelope)
        return {name: self.cfg.weights.get(name, 0.0) * value for name, value in raw.items()}


class RewardWrapper(gym.Wrapper):
    """Replaces the env's zero reward by the weighted terms; ``info["reward_terms"]`` holds
    each term's weighted value (the trainer logs them as ``reward/<name>``)."""

    def __init__(self, env: gym.Env, cfg: RewardConfig | None = None) -> None:
        super().__init__(env)
        self.shaper = RewardShaper(cfg)

    def reset(self, **kwargs: Any):
        self.shaper.reset()
        return self.env.reset(**kwargs)

    def step(self, action: np.ndarray):
        obs, _, terminated, truncated, info = self.env.step(action)
        terms = self.shaper.step(info["events"], Plan.from_action(action).target_speed)
        info["reward_terms"] = terms
        return obs, float(sum(terms.values())), terminated, truncated, info
