"""Rule-bearing actors on hand-built worlds: lights, stop signs, pedestrians, cut-ins,
emergency vehicles, scenario zones, and junction right of way."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.actors import Actors, Behaviour, ObjectClass
from plantrl.envs.controllers import Control
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.lanes import LaneTable
from plantrl.envs.rule_actors import add_crossing, add_cut_in, add_emergency, add_stop_line, add_zone
from plantrl.envs.rules import LightCycle, RuleSpec
from plantrl.envs.scenes import Scene, add_car, add_ego, kmh, one_way_road, route_lanes, two_way_road
from plantrl.envs.scripted import route_plan

RED_FIRST = LightCycle(green_s=10.0, yellow_s=3.0, all_red_s=2.0, groups=2)  # group 1: red until t=15


def _env(
    build,
    *,
    length: float = 400.0,
    two_way: bool = False,
    ego_s: float = 10.0,
    ego_speed: float = 0.0,
    duration: float = 60.0,
) -> PlanTDrivingEnv:
    """An env on a straight road; ``build(actors, table, route, spec, net)`` adds the rest."""
    if two_way:
        net, fwd, _ = two_way_road([("straight", length)], 1, kmh(50))
    else:
        net, fwd = one_way_road([("straight", length)], 1, kmh(50))
    table = LaneTable.from_network(net)
    route = route_lanes(net, fwd[0], fwd[-1], 0)

    def factory(rng: np.random.Generator) -> Scene:
        actors = Actors()
        add_ego(actors, table, route[0], ego_s, speed=ego_speed)
        spec = RuleSpec(cycle=RED_FIRST)
        build(actors, table, route, spec, net)
        return Scene(net, actors, route, ego_s, None, duration, rules=spec)

    env = PlanTDrivingEnv(scene_factory=factory)
    env.reset(seed=0)
    return env


STAND = Control(0.0, 0.0, 1.0)


def _tick(env: PlanTDrivingEnv, seconds: float) -> None:
    assert env.world is not None
    for _ in range(round(seconds / 0.05)):
        env.world.tick(STAND)


def test_red_light_stops_traffic_and_green_releases_it() -> None:
    def build(actors, table, route, spec, net):
        add_stop_line(actors, table, spec, route[0], s=200.0, kind="light", group=1)
        add_car(actors, table, route[0], 100.0, speed=10.0, lane_change=False)

    env = _env(build)
    world = env.world
    assert world is not None
    car = int(np.flatnonzero(world.actors.behaviour == Behaviour.IDM)[0])
    _tick(env, 14.0)  # red until t = 15
    assert world.actors.speed[car] < 0.2
    front = world.actors.position[car, 0] + world.actors.length[car] / 2
    assert 200.0 - 6.0 < front < 200.0  # waiting just before the line
    _tick(env, 8.0)  # green from t = 15
    assert world.actors.position[car, 0] > 210.0


def test_stop_sign_counts_as_obeyed_only_after_a_full_stop_in_its_zone() -> None:
    def build(actors, table, route, spec, net):
        add_stop_line(actors, table, spec, route[0], s=60.0, kind="stop")

    def run(stop_at: float | None):
        env = _env(build)
        world = env.world
        assert world is not None
        stopped, events, shown_before, shown_after = False, [], None, None
        for _ in range(120):
            obs = env.observe()
            token = ObjectClass.STOP_SIGN in obs["object_class"].tolist()
            front = world.actors.position[0, 0] + 2.45
            if stop_at is not None and not stopped and front >= stop_at:
                plan_speed = 0.0
                if shown_before is None:  # braking for the line: the sign is still a token
                    shown_before = token
                if world.actors.speed[0] < 0.05:
                    stopped = True
            else:
                plan_speed = 6.0
            if stopped and shown_after is None:
                shown_after = token
            _, _, term, trunc, info = env.step(route_plan(world, plan_speed).to_action())
            events += info["events"]["stop_signs"]
            if world.actors.position[0, 0] > 80.0 or term or trunc:
                break
        return events, shown_before, shown_after

    events, _, _ = run(stop_at=None)  # rolls through
    assert len(events) == 1
    events, before, after = run(stop_at=57.0)  # stops with its front 3 m before the line
    assert events == [] and before is True and after is False
    events, _, _ = run(stop_at=45.0)  # stops 15 m before the line: too early, still a violation
    assert len(events) == 1


def test_ego_running_a_red_light_is_an_event_and_the_light_is_a_token_while_red() -> None:
    def build(actors, table, route, spec, net):
        add_stop_line(actors, table, spec, route[0], s=50.0, kind="light", group=1)

    env = _env(build, ego_speed=8.0)
    world = env.world
    assert world is not None
    obs = env.observe()
    assert ObjectClass.TRAFFIC_LIGHT in obs["object_class"].tolist()
    red = []
    for _ in range(40):
        _, _, _, _, info = env.step(route_plan(world, 8.0).to_action())
        red += info["events"]["red_lights"]
    assert len(red) == 1 and red[0]["t"] < 15.0
    obs = env.observe()
    assert ObjectClass.TRAFFIC_LIGHT not in obs["object_class"].tolist()  # behind the ego now


def test_pedestrian_starts_at_its_trigger_and_traffic_yields() -> None:
    def build(actors, table, route, spec, net):
        add_crossing(actors, table, spec, route[0], s=100.0, cross_m=11.0, speed=1.2, trigger_m=30.0)
        oncoming = ("o0", "o1", 0)
        add_car(actors, table, oncoming, 270.0, speed=10.0, lane_change=False)  # 130 m before the crossing

    env = _env(build, two_way=True, ego_s=40.0)
    world = env.world
    assert world is not None
    a = world.actors
    ped = int(np.flatnonzero(a.cls == ObjectClass.PEDESTRIAN)[0])
    car = int(np.flatnonzero(a.behaviour == Behaviour.IDM)[0])
    started_at = None
    min_gap = np.inf
    for _ in range(140):
        obs = env.observe()
        visible = ObjectClass.PEDESTRIAN in obs["object_class"].tolist()
        assert visible == (a.speed[ped] > 0)  # a pedestrian is a token only while moving
        plan_speed = 5.0 if started_at is None else 0.0
        _, _, _, _, info = env.step(route_plan(world, plan_speed).to_action())
        if started_at is None and a.speed[ped] > 0:
            started_at = float(world.route_s)
        min_gap = min(min_gap, float(np.hypot(*(a.position[car] - a.position[ped]))))
        assert not info["events"]["collisions"]
    assert started_at is not None
    crossing_s = 100.0 - 40.0  # route arc length of the crossing (the route starts at the ego)
    assert crossing_s - 30.0 <= started_at <= crossing_s - 30.0 + 1.5
    assert min_gap > 2.0 and world.traffic_collisions == 0  # the car waited for the pedestrian
    assert a.position[car, 0] < 90.0  # and then drove on past the crossing


def test_parked_car_pulls_out_at_its_trigger_distance() -> None:
    def build(actors, table, route, spec, net):
        add_cut_in(actors, table, spec, route[0], s=120.0, trigger_m=25.0, speed=6.0)

    env = _env(build, two_way=True, ego_s=20.0, ego_speed=6.0)
    world = env.world
    assert world is not None
    a = world.actors
    car = a.tag.index("cut_in")
    distance_at_start = None
    for _ in range(80):
        env.step(route_plan(world, 6.0).to_action())
        if distance_at_start is None and a.behaviour[car] != Behaviour.STILL:
            distance_at_start = float(a.position[car, 0] - a.position[0, 0])
        if a.position[0, 0] > 100.0:
            break
    assert distance_at_start is not None
    assert 25.0 - 2.0 <= distance_at_start <= 25.0 + 0.5
    _tick(env, 6.0)
    lane = world.lanes.position_of[("f0", "f1", 0)]
    assert abs(world._r[car, lane]) < 0.5 and a.speed[car] > 3.0  # in the ego's lane, driving


@pytest.mark.parametrize("yielding", [False, True])
def test_emergency_vehicle_behind_a_non_yielding_ego_is_an_event(yielding: bool) -> None:
    def build(actors, table, route, spec, net):
        add_emergency(actors, table, route[0], 20.0, speed=18.0, target_speed=22.0)

    env = _env(build, two_way=True, ego_s=120.0, ego_speed=5.0, length=600.0)
    world = env.world
    assert world is not None
    failed = []
    for _ in range(120):
        lateral = -1.6 if yielding else 0.0
        speed = 2.0 if yielding else 5.0
        _, _, _, _, info = env.step(route_plan(world, speed, lateral=lateral).to_action())
        failed += info["events"]["failed_to_yield"]
        assert not info["events"]["collisions"]
    ev = int(np.flatnonzero(world.actors.cls == ObjectClass.EMERGENCY)[0])
    if yielding:
        assert failed == [] and world.actors.position[ev, 0] > world.actors.position[0, 0]
    else:
        assert len(failed) == 1 and world.actors.position[ev, 0] < world.actors.position[0, 0]


def test_scenario_zone_timeout() -> None:
    def build(actors, table, route, spec, net):
        add_zone(spec, 5.0, 60.0, timeout_s=4.0, name="site")

    env = _env(build, ego_speed=5.0)
    world = env.world
    assert world is not None
    timeouts = []
    for _ in range(40):  # reaches the zone, then stops inside it
        speed = 5.0 if world.route_s < 20.0 else 0.0
        _, _, _, _, info = env.step(route_plan(world, speed).to_action())
        timeouts += info["events"]["scenario_timeouts"]
    assert len(timeouts) == 1 and timeouts[0]["zone"] == "site"


@pytest.mark.slow
@pytest.mark.parametrize("control", ["lights", "stop"])
def test_sixty_seconds_of_junction_traffic_without_traffic_collisions(control: str) -> None:
    passed = 0
    for seed in range(20):
        env = PlanTDrivingEnv({"scene": "junction", "scene_kwargs": {"control": control}})
        env.reset(seed=seed)
        world = env.world
        assert world is not None
        for _ in range(1200):
            world.tick(STAND)
        assert world.traffic_collisions == 0, f"seed {seed}"
        passed += int((~world.actors.alive).sum())
    assert passed >= 100  # traffic does flow through the junction (cars that left the map)
