"""Events with CARLA's definitions: repeat rule, off-route, bypass, deviation, timeouts."""

from __future__ import annotations

import numpy as np

from plantrl.envs.actors import Actors
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import EventConfig, EventTracker, StepEvents, route_timeout_s
from plantrl.envs.lanes import LaneTable
from plantrl.envs.plan import Plan
from plantrl.envs.scenes import Scene, add_ego, kmh, route_lanes, two_way_road
from plantrl.envs.scripted import route_plan


def _contact(other: int = 7):
    return [(other, "vehicle", "car", 3.0, 3.0, np.zeros(2))]


def test_same_actor_counts_again_only_after_5s_or_3m_since_they_touched() -> None:
    tr = EventTracker(EventConfig(), route_length=100.0, route_timeout_s=1e9)
    out = StepEvents()
    tr.tick(out, 0.05, 0.05, 3.0, 0.1, 0.0, 0.0, True, _contact())
    for k in range(2, 40):  # continuous contact, 1 m driven: still the same collision
        tr.tick(out, 0.05 * k, 0.05, 3.0, 1.0 / 38, 0.0, 0.0, True, _contact())
    assert len(out.collisions) == 1
    tr.tick(out, 2.5, 0.05, 3.0, 0.0, 0.0, 0.0, True, [])  # apart
    tr.tick(out, 4.0, 0.05, 3.0, 0.0, 0.0, 0.0, True, _contact())  # 2 s later: same one
    assert len(out.collisions) == 1
    tr.tick(out, 9.5, 0.05, 3.0, 0.0, 0.0, 0.0, True, _contact())  # 5.5 s after last contact
    assert len(out.collisions) == 2
    for k in range(1, 4):  # a scrape: contact goes on while the ego drives 3 m along
        tr.tick(out, 9.5 + 0.05 * k, 0.05, 3.0, 1.2, 0.0, 0.0, True, _contact())
    assert len(out.collisions) == 2
    tr.tick(out, 9.7, 0.05, 3.0, 3.5, 0.0, 0.0, True, [])  # apart, and 3.5 m driven
    tr.tick(out, 9.75, 0.05, 3.0, 0.0, 0.0, 0.0, True, _contact())
    assert len(out.collisions) == 3
    tr.tick(out, 9.8, 0.05, 3.0, 0.0, 0.0, 0.0, True, _contact(other=8))  # another actor
    assert len(out.collisions) == 4


def test_post_crash_distance_until_stopped() -> None:
    tr = EventTracker(EventConfig(), route_length=100.0, route_timeout_s=1e9)
    out = StepEvents()
    tr.tick(out, 0.05, 0.05, 5.0, 0.25, 0.0, 0.0, True, _contact())
    for k in range(2, 12):  # 10 more ticks at 5 m/s: 2.5 m
        tr.tick(out, 0.05 * k, 0.05, 5.0, 0.25, 0.0, 0.0, True, [])
    assert not out.post_crash_stops
    tr.tick(out, 0.6, 0.05, 0.05, 0.0, 0.0, 0.0, True, [])
    assert len(out.post_crash_stops) == 1
    assert np.isclose(out.post_crash_stops[0].distance_m, 2.5)
    assert np.isclose(out.post_crash_driving_m, 2.5)


def test_route_timeout_is_carla_formula() -> None:
    s = np.array([0.0, 50.0, 100.0])
    limit = np.array([kmh(50), kmh(50), kmh(50)])
    expected = 300.0 + 100.0 / (kmh(50) * 0.1)
    assert np.isclose(route_timeout_s(EventConfig(), s, limit), expected)


def _straight_env(bypass=None, events=None) -> PlanTDrivingEnv:
    net, fwd, _ = two_way_road([("straight", 300.0)], 1, kmh(50))
    table = LaneTable.from_network(net)
    route = route_lanes(net, fwd[0], fwd[-1], 0)

    def factory(rng: np.random.Generator) -> Scene:
        actors = Actors()
        add_ego(actors, table, route[0], 10.0, speed=8.0)
        return Scene(net, actors, route, 10.0, None, 60.0, bypass=list(bypass or []))

    env = PlanTDrivingEnv({"world": {"events": events or {}}}, scene_factory=factory)
    env.reset(seed=0)
    return env


def _drive(env: PlanTDrivingEnv, steps: int, lateral: float):
    infos = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(route_plan(env.world, 8.0, lateral=lateral).to_action())
        infos.append(info)
        if term or trunc:
            break
    return infos, term, trunc


def test_driving_in_the_oncoming_lane_is_off_route_except_in_a_bypass_zone() -> None:
    env = _straight_env()
    infos, _, _ = _drive(env, 40, lateral=4.0)
    off = sum(i["events"]["off_route_m"] for i in infos)
    assert off > 40.0
    assert infos[-1]["events"]["outside_lanes_pct"] > 50.0
    env = _straight_env(bypass=[(0.0, 300.0)])
    infos, _, _ = _drive(env, 40, lateral=4.0)
    assert sum(i["events"]["off_route_m"] for i in infos) < 1.0
    env = _straight_env()
    infos, _, _ = _drive(env, 40, lateral=0.0)
    assert sum(i["events"]["off_route_m"] for i in infos) == 0.0


def test_route_deviation_ends_the_route() -> None:
    env = _straight_env()
    world = env.world
    assert world is not None
    world.actors.position[0, 1] += 35.0  # teleport far from the route
    _, _, term, trunc, info = env.step(route_plan(world, 8.0).to_action())
    assert info["events"]["route_deviation"] and term and not trunc


def test_blocked_ego_truncates() -> None:
    env = _straight_env(events={"blocked_s": 2.0})
    stop = np.zeros(56, np.float32)
    stop[0:40:2] = np.arange(20)  # a straight path, all waypoints at the ego: target speed 0
    for _ in range(40):
        _, _, term, trunc, info = env.step(stop)
        if term or trunc:
            break
    assert trunc and not term and info["events"]["blocked"]
    assert info["t"] < 8.0


def test_route_completion_terminates() -> None:
    env = _straight_env()
    _, term, trunc = _drive(env, 400, lateral=0.0)
    assert term and not trunc
    assert env.event_log[-1].completed and env.event_log[-1].progress_pct > 99.0


def test_the_collided_key_is_set_from_a_moving_crash_until_the_ego_stops() -> None:
    env = PlanTDrivingEnv({"scenario": "parked_obstacle"})
    obs, _ = env.reset(seed=3)
    assert obs["collided"][0] == 0.0

    def lane_plan(obs: dict, lateral: float, speed: float) -> np.ndarray:
        route = obs["route"]
        x = np.arange(20.0)
        path = np.c_[x, np.interp(x, route[:, 0], route[:, 1]) + lateral]
        path[0] = 0.0
        return Plan(path, np.c_[speed * 0.25 * np.arange(1, 9), np.zeros(8)]).to_action()

    # 0.9 m left of the lane centre at 8 m/s: the ego hits the warning sign head on (and
    # stops at once: no post-crash driving), then scrapes the parked car and drives on
    for _ in range(200):
        obs, _, terminated, truncated, info = env.step(lane_plan(obs, 0.9, 8.0))
        if obs["collided"][0] == 1.0:
            break
        assert not (terminated or truncated)
    assert obs["collided"][0] == 1.0
    assert any(not c["ego_standing"] for c in info["events"]["collisions"])
    for _ in range(3):
        obs, _, _, _, info = env.step(lane_plan(obs, 0.9, 8.0))
        assert obs["collided"][0] == 1.0 and info["events"]["post_crash_driving_m"] > 1.0
    for _ in range(40):
        obs, _, _, _, info = env.step(lane_plan(obs, 0.9, 0.0))
        if info["events"]["post_crash_stops"]:
            break
        assert obs["collided"][0] == 1.0  # still moving since the crash
    assert info["events"]["post_crash_stops"] and obs["collided"][0] == 0.0
    assert env.observation_space.contains(obs)
