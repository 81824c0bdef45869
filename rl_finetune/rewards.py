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
- ``post_crash_braking``: potential-based shaping (Ng et al., 1999) for the same goal,
  ``gamma x phi(next) - phi(now)`` with ``phi = -ego speed`` (m/s) while the ego has not
  stopped since a crash and 0 otherwise. Why: metres after a crash are only deferred by
  driving a little slower, not saved, so ``post_crash`` gives PPO's small steps no gradient
  until a sample happens to stop the car. The shaping pays for braking at once and takes it
  back for speeding up; it starts with a deposit of ``gamma x speed`` at the crash that a
  stop refunds. Being a potential difference, it leaves the best policy as it was;
- ``red_light``, ``stop_sign``, ``failed_to_yield`` (an emergency vehicle kept behind the
  ego too long), ``scenario_timeout`` (a scenario zone not cleared in time): infractions
  counted this decision. The last two matter where the ego can avoid a collision by
  crawling: without them that costs only progress, while the benchmark cuts the route's
  score by the same factor as a red light's (0.7);
- ``off_route``: metres driven off the route this decision;
- ``comfort`` (off by default): change of the plan's target speed since the last decision,
  m/s;
- ``static_margin`` (off by default): this decision's route progress (m) times how far (m)
  the ego's box is inside ``RewardConfig.margin_m`` of the nearest static token (a cone or a
  warning sign: the works), m^2. Why: collisions charge only a touch, so a path that passes
  the works 0.1 m off costs nothing, where the expert keeps about 1.5 m (insight 3, "small
  margins"). Charged per metre of progress, so that crawling past does not pay and waiting
  beside the works costs nothing. Parked cars are not charged, as the expert itself passes
  accidents and rows of parked cars closer than 1.5 m; nor fences, which are not tokens, so
  PlanT could not see what it is charged for.
- ``forced_braking`` (off by default): how much harder than ``RewardConfig.tolerated_braking``
  (m/s^2) the ego, at the decision's end, makes a driving car brake to stop short of it: the
  largest ``closing_speed^2 / (2 x gap)`` over the cars that head toward the ego (more than
  60 degrees off its heading: oncoming and crossing traffic) with the ego's box in their path
  (``braking_demand``). Why: the cars brake for an ego in their way, so pulling out in front
  of them rarely ends in a collision and costs nothing, where the expert waits for a gap
  (insight 4: PlanT reads its own rotation as "the road is clear"). Cars behind the ego in its
  direction are not counted: slowing for a braking ego ahead is their job.

Weights are negative for penalties. An unknown term name raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from plantrl.envs.actors import Kind, ObjectClass
from plantrl.envs.geometry import box_corners, box_gap
from plantrl.envs.plan import Plan
from plantrl.envs.scoring import collision_class
from plantrl.envs.world import World

IMPACT_SCALE = 5.0  # m/s
TERMS = (
    "progress",
    "collision_vehicle",
    "collision_pedestrian",
    "collision_static",
    "post_crash",
    "post_crash_braking",
    "red_light",
    "stop_sign",
    "failed_to_yield",
    "scenario_timeout",
    "off_route",
    "comfort",
    "static_margin",
    "forced_braking",
)
# Scaled so a 250 m route earns 2.5: returns stay near 1, where a fresh value head can
# follow them within the critic warm-up. A 5 m/s vehicle impact costs as much as 400 m of
# progress; a metre driven on after a crash ten times what a metre of progress earns. Braking
# by 2 m/s after a crash (about what one decision of braking does) earns 0.2. Half these
# collision weights left more collisions in each of three seeds (docs/ppo.md, "Alternatives
# measured").
DEFAULT_WEIGHTS = {
    "progress": 0.01,
    "collision_vehicle": -2.0,
    "collision_pedestrian": -4.0,
    "collision_static": -1.2,
    "post_crash": -0.1,
    "post_crash_braking": 0.1,
    "red_light": -0.5,
    "stop_sign": -0.3,
    "failed_to_yield": -0.5,  # the benchmark's factor for it is a red light's
    "scenario_timeout": -0.5,
    "off_route": -0.02,
    "comfort": 0.0,
    "static_margin": 0.0,
    "forced_braking": 0.0,
}


@dataclass(frozen=True)
class RewardConfig:
    weights: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    # the gap ``static_margin`` asks for, m: about what the expert keeps from the works
    # (the clearance probe's reading, docs/probes.md)
    margin_m: float = 1.5
    # the braking ``forced_braking`` lets the ego ask of oncoming and crossing cars, m/s^2:
    # ordinary braking, well inside IDM's comfortable 5 m/s^2
    tolerated_braking: float = 2.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.margin_m) and self.margin_m > 0):
            raise ValueError(f"RewardConfig.margin_m must be positive (metres), got {self.margin_m}")
        if not (np.isfinite(self.tolerated_braking) and self.tolerated_braking >= 0):
            raise ValueError(
                f"RewardConfig.tolerated_braking must be >= 0 (m/s^2), got {self.tolerated_braking}"
            )
        unknown = sorted(set(self.weights) - set(TERMS))
        if unknown:
            raise ValueError(f"RewardConfig.weights: unknown reward terms {unknown}; known: {list(TERMS)}")
        for name, w in self.weights.items():
            if not np.isfinite(w):
                raise ValueError(f"RewardConfig.weights[{name!r}] must be finite, got {w}")
        # a term left out weighs 0, spelt out so that configs from before a term existed
        # compare equal to today's (a run folder resumes only with the same config)
        object.__setattr__(self, "weights", {name: self.weights.get(name, 0.0) for name in TERMS})

    @classmethod
    def with_weights(cls, **weights: float) -> RewardConfig:
        """The defaults with some weights replaced (unknown names raise)."""
        return cls({**DEFAULT_WEIGHTS, **weights})


def crash_potential(events: dict[str, Any]) -> float:
    """``phi`` of ``post_crash_braking`` at the end of a decision: minus the ego's speed while
    it has not stopped since a crash, else 0."""
    return -float(events["ego_speed"]) if events["crashed_unstopped"] else 0.0


def static_gap(world: World, within: float) -> float:
    """The gap (m) between the ego's box and the nearest static token's (cones, warning
    signs). ``within`` bounds the search: tokens whose boxes cannot come within it of the
    ego's are skipped, and ``inf`` comes back where none is left."""
    a, e = world.actors, world.ego
    assert e is not None
    rows = np.flatnonzero(a.alive & a.solid & (a.cls == ObjectClass.STATIC))
    # a cheap bound first: centres farther apart than within + both half-diagonals
    reach = within + 0.5 * (np.hypot(a.length[rows], a.width[rows]) + np.hypot(a.length[e], a.width[e]))
    rows = rows[np.linalg.norm(a.position[rows] - a.position[e], axis=1) < reach]
    ego = a.box(e)
    return min((box_gap(ego, a.box(int(r))) for r in rows), default=math.inf)


def braking_demand(world: World, horizon: float = 60.0) -> float:
    """The deceleration (m/s^2) that the car the ego presses hardest needs to stop short of
    the ego's box: ``closing_speed^2 / (2 x gap)``, over the driving cars (not parked, above
    0.5 m/s) that head more than 60 degrees off the ego's heading, with the ego's box ahead of
    them within ``horizon`` m and across their width (plus 0.3 m each side). 0 where none."""
    a, e = world.actors, world.ego
    assert e is not None
    cars = np.flatnonzero(a.alive & np.isin(a.kind, (Kind.CAR, Kind.EMERGENCY_CAR)) & (a.speed > 0.5))
    cars = cars[np.cos(a.heading[cars] - a.heading[e]) < 0.5]  # cos needs no wrapping
    if cars.size == 0:
        return 0.0
    forward = np.stack([np.cos(a.heading[cars]), np.sin(a.heading[cars])], axis=1)  # (n, 2)
    left = np.stack([-forward[:, 1], forward[:, 0]], axis=1)
    rel = box_corners(*a.box(e))[None] - a.position[cars][:, None]  # (n, 4, 2): ego corners
    along = np.einsum("nkd,nd->nk", rel, forward)
    across = np.einsum("nkd,nd->nk", rel, left)
    gap = along.min(axis=1) - a.length[cars] / 2
    half = a.width[cars] / 2 + 0.3
    in_path = (gap > 0) & (gap < horizon) & (across.max(axis=1) > -half) & (across.min(axis=1) < half)
    ego_velocity = a.speed[e] * np.array([np.cos(a.heading[e]), np.sin(a.heading[e])])
    closing = a.speed[cars] - forward @ ego_velocity
    demand = np.where(in_path & (closing > 0), closing**2 / (2 * np.maximum(gap, 0.5)), 0.0)
    return float(demand.max())


def raw_terms(
    events: dict[str, Any],
    progress_gain: float,
    speed_change: float = 0.0,
    braking: float = 0.0,
    margin_shortfall: float = 0.0,
    forced_deceleration: float = 0.0,
) -> dict[str, float]:
    """Raw value of every term for one decision's ``info["events"]``; ``progress_gain`` is
    this decision's route progress (the events hold the total so far), ``braking`` the
    shaping's potential difference, ``margin_shortfall`` how far (m) the ego is inside the
    margin of the nearest static token at the decision's end, ``forced_deceleration`` how
    much harder (m/s^2) than tolerated it makes a car brake then."""
    raw = dict.fromkeys(TERMS, 0.0)
    raw["progress"] = float(progress_gain)
    for c in events["collisions"]:
        if not c["ego_standing"]:
            raw[f"collision_{collision_class(c['other_class'])}"] += 1.0 + c["impact_speed"] / IMPACT_SCALE
    raw["post_crash"] = float(events["post_crash_driving_m"])
    raw["post_crash_braking"] = float(braking)
    raw["red_light"] = float(len(events["red_lights"]))
    raw["stop_sign"] = float(len(events["stop_signs"]))
    raw["failed_to_yield"] = float(len(events["failed_to_yield"]))
    raw["scenario_timeout"] = float(len(events["scenario_timeouts"]))
    raw["off_route"] = float(events["off_route_m"])
    raw["comfort"] = abs(speed_change)
    raw["static_margin"] = max(float(progress_gain), 0.0) * max(float(margin_shortfall), 0.0)
    raw["forced_braking"] = max(float(forced_deceleration), 0.0)
    return raw


class RewardShaper:
    """Weighted terms decision by decision over one episode (it remembers the progress, the
    target speed and the crash potential of the decision before). ``gamma`` is the shaping's
    discount: it must be the RL algorithm's own for the best policy to stay as it was."""

    def __init__(self, cfg: RewardConfig | None = None, gamma: float = 0.99) -> None:
        if not 0 < gamma <= 1:
            raise ValueError(f"RewardShaper: gamma must be in (0, 1], got {gamma}")
        self.cfg = cfg or RewardConfig()
        self.gamma = gamma
        self.reset()

    def reset(self) -> None:
        self._progress = 0.0
        self._speed: float | None = None
        self._potential = 0.0  # an episode starts with no crash

    def step(
        self,
        events: dict[str, Any],
        target_speed: float,
        static_gap_m: float = math.inf,
        braking_demand_ms2: float = 0.0,
    ) -> dict[str, float]:
        """The weighted terms of one decision; ``static_gap_m``: the ego's gap to the
        nearest static token at its end (``static_gap``; only ``static_margin`` reads it);
        ``braking_demand_ms2``: the braking it asks of a car then (``braking_demand``; only
        ``forced_braking`` reads it)."""
        gain = float(events["progress_m"]) - self._progress
        self._progress = float(events["progress_m"])
        change = 0.0 if self._speed is None else target_speed - self._speed
        self._speed = target_speed
        potential = crash_potential(events)
        braking = self.gamma * potential - self._potential
        self._potential = potential
        forced = braking_demand_ms2 - self.cfg.tolerated_braking
        raw = raw_terms(events, gain, change, braking, self.cfg.margin_m - static_gap_m, forced)
        return {name: self.cfg.weights.get(name, 0.0) * value for name, value in raw.items()}


def driving_world(env: gym.Env) -> World:
    """The live world under ``env``'s wrappers: a driving env's own, or the current route's
    of a suite env (which holds one driving env per scenario in ``current``)."""
    inner = env.unwrapped
    world = getattr(getattr(inner, "current", inner), "world", None)
    if world is None:
        raise RuntimeError(f"{type(inner).__name__} holds no live world: reset() it first")
    return world


class RewardWrapper(gym.Wrapper):
    """Replaces the env's zero reward by the weighted terms; ``info["reward_terms"]`` holds
    each term's weighted value (the trainer logs them as ``reward/<name>``)."""

    def __init__(self, env: gym.Env, cfg: RewardConfig | None = None, gamma: float = 0.99) -> None:
        super().__init__(env)
        self.shaper = RewardShaper(cfg, gamma)

    def reset(self, **kwargs: Any):
        self.shaper.reset()
        return self.env.reset(**kwargs)

    def step(self, action: np.ndarray):
        obs, _, terminated, truncated, info = self.env.step(action)
        # each costs geometry per object, so only a term that is on reads the world
        weights = self.shaper.cfg.weights
        gap, demand = math.inf, 0.0
        if weights["static_margin"]:
            gap = static_gap(driving_world(self.env), self.shaper.cfg.margin_m)
        if weights["forced_braking"]:
            demand = braking_demand(driving_world(self.env))
        terms = self.shaper.step(info["events"], Plan.from_action(action).target_speed, gap, demand)
        info["reward_terms"] = terms
        return obs, float(sum(terms.values())), terminated, truncated, info
