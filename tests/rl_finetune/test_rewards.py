"""Reward terms on hand-built event sequences (progress is cumulative, as the env emits it)."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.actors import Kind, ObjectClass
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import Collision, StepEvents
from plantrl.envs.world import World
from plantrl.policies.drivers import make_driver
from plantrl.rl_finetune.rewards import (
    DEFAULT_WEIGHTS,
    TERMS,
    RewardConfig,
    RewardShaper,
    RewardWrapper,
    braking_demand,
    raw_terms,
    static_gap,
)


def _collision(other_class: str, impact: float, standing: bool = False) -> Collision:
    return Collision(
        t=1.0,
        other_id=7,
        other_class=other_class,
        other_kind="car",
        impact_speed=impact,
        ego_speed=0.0 if standing else impact,
        other_speed=0.0,
        ego_standing=standing,
        x=0.0,
        y=0.0,
    )


def _run(cfg: RewardConfig, steps: list[StepEvents], speeds: list[float] | None = None) -> list[dict]:
    shaper = RewardShaper(cfg)
    speeds = speeds or [10.0] * len(steps)
    return [shaper.step(e.to_dict(), v) for e, v in zip(steps, speeds, strict=True)]


def test_progress_pays_per_metre_gained_not_per_metre_so_far() -> None:
    steps = [StepEvents(progress_m=3.5), StepEvents(progress_m=7.0), StepEvents(progress_m=7.0)]
    terms = _run(RewardConfig(), steps)
    w = DEFAULT_WEIGHTS["progress"]
    assert [t["progress"] for t in terms] == pytest.approx([3.5 * w, 3.5 * w, 0.0])
    assert all(v == 0 for t in terms for k, v in t.items() if k != "progress")
    shaper = RewardShaper()
    shaper.step(steps[1].to_dict(), 10.0)
    shaper.reset()  # a new episode starts from 0 again
    assert shaper.step(steps[0].to_dict(), 10.0)["progress"] == pytest.approx(3.5 * w)


def test_collisions_are_penalised_by_class_and_scaled_with_impact_speed() -> None:
    events = StepEvents(
        collisions=[
            _collision("vehicle", 5.0),
            _collision("emergency", 0.0),  # an emergency vehicle is a vehicle
            _collision("layout", 10.0),  # a fence is static
            _collision("pedestrian", 2.5),
            _collision("vehicle", 9.0, standing=True),  # hit while standing: not the ego's doing
        ]
    )
    raw = raw_terms(events.to_dict(), 0.0)
    assert raw["collision_vehicle"] == pytest.approx((1 + 5 / 5) + 1.0)
    assert raw["collision_static"] == pytest.approx(1 + 10 / 5)
    assert raw["collision_pedestrian"] == pytest.approx(1 + 2.5 / 5)
    (w,) = _run(RewardConfig(), [events])
    assert w["collision_pedestrian"] < 0 and w["collision_vehicle"] < 0 and w["collision_static"] < 0


def test_driving_on_after_a_crash_costs_more_than_it_earns_and_stopping_costs_nothing() -> None:
    episode = [
        StepEvents(progress_m=3.0, collisions=[_collision("vehicle", 4.0)], post_crash_driving_m=2.0),
        StepEvents(progress_m=6.0, post_crash_driving_m=3.0),  # still rolling on
        StepEvents(progress_m=6.0, post_crash_driving_m=0.0),  # stopped
    ]
    per_step = _run(RewardConfig(), episode)
    assert per_step[1]["post_crash"] == pytest.approx(-0.1 * 3.0)
    assert sum(per_step[1].values()) < 0  # rolling on after the crash does not pay
    assert sum(per_step[2].values()) == 0


def test_rule_route_and_comfort_terms_count_their_events() -> None:
    ev = StepEvents(
        red_lights=[{"t": 1, "line": 0}],
        stop_signs=[{"t": 1, "line": 1}, {"t": 2, "line": 2}],
        failed_to_yield=[{"t": 2, "emergency_id": 7}],
        scenario_timeouts=[{"t": 2, "zone": "a"}, {"t": 2, "zone": "b"}, {"t": 2, "zone": "c"}],
        off_route_m=4.0,
    )
    raw = raw_terms(ev.to_dict(), 0.0, speed_change=-2.0)
    assert (raw["red_light"], raw["stop_sign"], raw["off_route"], raw["comfort"]) == (1, 2, 4.0, 2.0)
    assert (raw["failed_to_yield"], raw["scenario_timeout"]) == (1, 3)
    assert set(raw) == set(TERMS)
    off = _run(RewardConfig(), [ev, ev], speeds=[10.0, 8.0])
    assert off[0]["failed_to_yield"] < 0 and off[0]["scenario_timeout"] == pytest.approx(
        3 * off[0]["failed_to_yield"]
    )
    assert off[1]["comfort"] == 0  # comfort is off by default
    on = _run(RewardConfig.with_weights(comfort=-0.5), [ev, ev], speeds=[10.0, 8.0])
    assert on[0]["comfort"] == 0 and on[1]["comfort"] == -1.0  # |8 - 10| x -0.5


def test_unknown_or_non_finite_weights_raise() -> None:
    with pytest.raises(ValueError, match="unknown reward terms \\['colision'\\]"):
        RewardConfig.with_weights(colision=-1.0)
    with pytest.raises(ValueError, match="must be finite"):
        RewardConfig.with_weights(progress=float(np.nan))


def test_the_braking_shaping_pays_for_braking_after_a_crash_and_sums_to_nothing_by_the_stop() -> None:
    crash = [_collision("vehicle", 4.0)]
    speeds = [10.0, 8.0, 8.0, 5.0, 7.0, 3.0, 0.05]
    unstopped = [False, True, True, True, True, True, False]  # crash at step 1, stopped at step 6
    episode = [
        StepEvents(ego_speed=v, crashed_unstopped=u, collisions=crash if i == 1 else [])
        for i, (v, u) in enumerate(zip(speeds, unstopped, strict=True))
    ]
    gamma = 0.99
    shaper = RewardShaper(RewardConfig(), gamma)
    raw = [
        shaper.step(e.to_dict(), 10.0)["post_crash_braking"] / DEFAULT_WEIGHTS["post_crash_braking"]
        for e in episode
    ]
    assert raw[0] == 0  # no crash yet
    assert raw[1] == pytest.approx(-gamma * 8.0)  # the deposit at the crash
    assert raw[3] > 0 > raw[4]  # braking earns, speeding up costs
    assert raw[6] == pytest.approx(3.0)  # the stop refunds what is left
    # a potential difference: discounted, it sums to 0 from before the crash to the stop
    assert sum(gamma**t * r for t, r in enumerate(raw)) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="gamma"):
        RewardShaper(RewardConfig(), 0.0)


def test_the_static_margin_charges_progress_made_inside_the_margin_only() -> None:
    raw = raw_terms(StepEvents().to_dict(), 4.0, margin_shortfall=0.5)
    assert raw["static_margin"] == pytest.approx(2.0)  # 4 m of progress, 0.5 m inside: m^2
    assert raw_terms(StepEvents().to_dict(), 4.0, margin_shortfall=-0.3)["static_margin"] == 0  # outside
    assert raw_terms(StepEvents().to_dict(), 0.0, margin_shortfall=1.5)["static_margin"] == 0  # waiting
    cfg = RewardConfig.with_weights(static_margin=-0.1)
    steps = [StepEvents(progress_m=2.0), StepEvents(progress_m=5.0)]
    shaper = RewardShaper(cfg)
    terms = [shaper.step(e.to_dict(), 8.0, static_gap_m=g) for e, g in zip(steps, [1.0, 0.2], strict=True)]
    assert [t["static_margin"] for t in terms] == pytest.approx([-0.1 * 2.0 * 0.5, -0.1 * 3.0 * 1.3])
    assert RewardShaper().step(steps[0].to_dict(), 8.0, static_gap_m=0.0)["static_margin"] == 0  # off
    with pytest.raises(ValueError, match="margin_m"):
        RewardConfig(margin_m=0.0)


def _ego_and_one(kind: Kind) -> tuple[World, int]:
    """construction_obstacle's world at reset with only the ego and its first actor of ``kind``
    left alive."""
    env = PlanTDrivingEnv({"scenario": "construction_obstacle"})
    env.reset(seed=0)
    assert env.world is not None
    a = env.world.actors
    row = int(np.flatnonzero(a.kind == kind)[0])
    a.alive[:] = False
    a.alive[[env.world.ego, row]] = True
    return env.world, row


def test_the_static_gap_is_to_the_works_and_not_to_parked_cars_or_fences() -> None:
    w, cone = _ego_and_one(Kind.CONE)
    a, e = w.actors, w.ego
    # the ego set down 0.8 m beside the cone's side, parallel to it
    a.heading[e] = a.heading[cone]
    side = np.array([-np.sin(a.heading[cone]), np.cos(a.heading[cone])])
    a.position[e] = a.position[cone] + side * (a.width[cone] / 2 + 0.8 + a.width[e] / 2)
    assert static_gap(w, 1.5) == pytest.approx(0.8, abs=0.05)
    a.position[e] += side * 20.0  # 20 m farther: out of reach
    assert static_gap(w, 1.5) == np.inf
    a.position[e] -= side * 20.0
    # a parked car and a fence where the cone was are not charged
    a.kind[cone], a.cls[cone], a.alive[cone] = Kind.PARKED_CAR, ObjectClass.VEHICLE, True
    assert static_gap(w, 1.5) == np.inf
    a.kind[cone], a.cls[cone] = Kind.FENCE, ObjectClass.LAYOUT
    assert static_gap(w, 1.5) == np.inf


def test_the_wrapper_reads_the_gap_from_the_live_world_only_when_the_term_is_on() -> None:
    def margin_cost(cfg: RewardConfig) -> float:
        env = RewardWrapper(PlanTDrivingEnv({"scenario": "construction_obstacle"}), cfg)
        driver = make_driver("expert")  # passes the works about 1.6 m off
        obs, _ = env.reset(seed=0)
        driver.reset(env.unwrapped)
        total, done = 0.0, False
        while not done:
            obs, _, terminated, truncated, info = env.step(driver.act(env.unwrapped, obs))
            total += info["reward_terms"]["static_margin"]
            done = terminated or truncated
        return total

    weights = RewardConfig.with_weights(static_margin=-0.1).weights
    assert margin_cost(RewardConfig(weights, margin_m=3.0)) < -0.5
    assert margin_cost(RewardConfig(weights, margin_m=1.0)) == 0
    assert margin_cost(RewardConfig(margin_m=3.0)) == 0.0  # the term off


def test_the_braking_demand_is_of_cars_heading_at_the_ego_with_it_in_their_path() -> None:
    w, car = _ego_and_one(Kind.CAR)
    a, e = w.actors, w.ego
    forward = np.array([np.cos(a.heading[e]), np.sin(a.heading[e])])
    left = np.array([-forward[1], forward[0]])

    def set_car(ahead: float, aside: float, turn: float, speed: float) -> float:
        gap_centres = a.length[e] / 2 + ahead + a.length[car] / 2
        a.position[car] = a.position[e] + forward * gap_centres + left * aside
        a.heading[car], a.speed[car] = a.heading[e] + turn, speed
        return braking_demand(w)

    a.speed[e] = 5.0
    # oncoming in the ego's lane, 20 m between the bumpers, closing at 10 + 5 m/s
    assert set_car(20.0, 0.0, np.pi, 10.0) == pytest.approx(15.0**2 / 40.0, rel=1e-6)
    assert set_car(20.0, 3.5, np.pi, 10.0) == 0.0  # in the next lane: the ego is not in its path
    assert set_car(20.0, 1.5, np.pi, 10.0) > 0.0  # the ego's box half in its path
    assert set_car(90.0, 0.0, np.pi, 10.0) == 0.0  # beyond the horizon
    assert set_car(20.0, 0.0, np.pi / 2, 10.0) == 0.0  # crossing, but the ego is not ahead of it
    assert set_car(-(a.length[e] + a.length[car] + 20.0), 0.0, 0.0, 10.0) == 0.0  # behind, same way
    assert set_car(20.0, 0.0, np.pi, 0.0) == 0.0  # standing cars brake for nothing
    a.kind[car] = Kind.PARKED_CAR
    assert set_car(20.0, 0.0, np.pi, 10.0) == 0.0


def test_forced_braking_charges_the_braking_beyond_the_tolerated() -> None:
    cfg = RewardConfig.with_weights(forced_braking=-0.1)
    shaper = RewardShaper(RewardConfig(cfg.weights, tolerated_braking=2.0))
    terms = [
        shaper.step(StepEvents().to_dict(), 8.0, braking_demand_ms2=d)["forced_braking"] for d in (1.0, 5.0)
    ]
    assert terms == pytest.approx([0.0, -0.1 * 3.0])
    assert RewardShaper().step(StepEvents().to_dict(), 8.0, braking_demand_ms2=9.0)["forced_braking"] == 0
    with pytest.raises(ValueError, match="tolerated_braking"):
        RewardConfig(tolerated_braking=-1.0)
