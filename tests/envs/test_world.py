"""Hand-built worlds: IDM behind obstacles, contact, wrecks, the ego after a crash."""

from __future__ import annotations

import numpy as np

from plantrl.envs.actors import Actors, Behaviour, Kind
from plantrl.envs.contact import find_contacts
from plantrl.envs.controllers import Control
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import StepEvents
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenes import (
    Scene,
    add_car,
    add_ego,
    add_static,
    kmh,
    one_way_road,
    route_lanes,
    two_way_road,
)
from plantrl.envs.scripted import route_plan
from plantrl.envs.world import World, WorldConfig


def _road(lanes: int = 1, length: float = 400.0):
    net, nodes = one_way_road([("straight", length)], lanes, kmh(50))
    return net, LaneTable.from_network(net), route_lanes(net, nodes[0], nodes[-1], 0)


def test_idm_stops_behind_static_obstacle() -> None:
    net, table, route = _road()
    actors = Actors()
    car = add_car(actors, table, route[0], 10.0, speed=12.0, lane_change=False)
    cone = add_static(actors, table, Kind.CONE, route[0], 150.0)
    world = World(net, actors)
    for _ in range(int(40 / 0.05)):
        world.tick(None)
    gap = actors.position[cone, 0] - actors.position[car, 0]
    assert actors.speed[car] < 0.1
    assert 3.0 < gap < 15.0  # stopped a few metres short, as IDM's jam distance wants
    assert world.traffic_collisions == 0


def _ego_scene(obstacle_s: float = 60.0, lanes: int = 2, despawn_s: float = 100.0, lateral: float = 0.0):
    net, table, route = _road(lanes)

    def factory(rng: np.random.Generator) -> Scene:
        actors = Actors()
        add_ego(actors, table, route[0], 10.0, speed=10.0)
        add_static(actors, table, Kind.PARKED_CAR, route[0], obstacle_s, lateral=lateral, tag="target")
        return Scene(net, actors, route, 10.0, None, 60.0)

    env = PlanTDrivingEnv({"world": {"despawn_s": despawn_s}}, scene_factory=factory)
    env.reset(seed=0)
    return env


def _overlap(world: World, i: int, j: int) -> float:
    a = world.actors
    found = find_contacts(a.position, a.heading, a.length, a.width, (np.array([i]), np.array([j])))
    return float(found.depth[0]) if len(found) else 0.0


def test_collision_is_one_event_no_pass_through_and_ego_drives_on() -> None:
    # the parked car sticks 0.2 m into the ego's path from the left: the ego clips its corner
    env = _ego_scene(lateral=1.85)
    world = env.world
    assert world is not None
    ego, target = 0, 1
    collisions = []
    for _ in range(24):  # 6 s straight at the parked car
        _, _, term, trunc, info = env.step(route_plan(world, 10.0).to_action())
        collisions += info["events"]["collisions"]
        assert _overlap(world, ego, target) < 1e-6  # bodies never interpenetrate
        assert not (term or trunc)
    assert len(collisions) == 1
    hit = collisions[0]
    assert hit["other_class"] == "vehicle" and hit["other_kind"] == "parked_car"
    assert hit["impact_speed"] > 5.0 and not hit["ego_standing"]
    assert hit["other_speed"] == 0.0  # a parked car: the ego ran into a standing vehicle
    a = world.actors
    assert a.behaviour[target] == Behaviour.WRECK
    # full control after the crash, no forced braking: steer right, away from it, and pass
    for _ in range(30):
        _, _, _, _, info = env.step(route_plan(world, 8.0, lateral=-2.5).to_action())
        collisions += info["events"]["collisions"]
    assert a.position[ego, 0] > a.position[target, 0] + 10.0
    assert a.speed[ego] > 5.0
    assert len(collisions) == 1


def test_head_on_contact_stops_the_ego_but_not_its_controls() -> None:
    env = _ego_scene()
    world = env.world
    assert world is not None
    for _ in range(30):
        env.step(route_plan(world, 10.0).to_action())
    a = world.actors
    assert a.speed[0] < 1.0 and a.position[0, 0] < a.position[1, 0]  # pressed against it, not through
    heading = float(a.heading[0])
    for _ in range(40):
        env.step(route_plan(world, 3.0, lateral=-3.0).to_action())
    assert a.heading[0] < heading - 0.01  # the wheel still turns the car: it creeps round


def test_wreck_is_removed_after_despawn_s() -> None:
    env = _ego_scene(despawn_s=3.0)
    world = env.world
    assert world is not None
    t_hit = None
    for _ in range(40):
        _, _, _, _, info = env.step(route_plan(world, 10.0).to_action())
        if info["events"]["collisions"] and t_hit is None:
            t_hit = info["events"]["collisions"][0]["t"]
        if t_hit is not None and not world.actors.alive[1]:
            break
    assert t_hit is not None
    assert not world.actors.alive[1]
    assert 3.0 <= world.t - t_hit <= 3.0 + 0.25 + 1e-9


def test_collision_while_ego_stands_is_flagged() -> None:
    net, table, route = _road(lanes=2)
    actors = Actors()
    # the ego stands crosswise, its centre 3.2 m from the right lane's centre line: beyond the
    # 3 m within which the car in that lane sees it (on_lane with margin 1), yet its nose
    # sticks 0.25 m into that lane, so the car clips it
    ego = add_ego(actors, table, route[0], 60.0, lateral=-0.8, yaw=np.pi / 2)
    other_lane = (route[0][0], route[0][1], 1)
    add_car(actors, table, other_lane, 10.0, speed=8.0, lane_change=False)
    world = World(net, actors, _route(table, route), WorldConfig())
    events = StepEvents()
    for _ in range(200):
        world.tick(Control(0.0, 0.0, 1.0), events)
    assert len(events.collisions) == 1
    assert events.collisions[0].ego_standing
    assert events.collisions[0].ego_speed < 0.1
    assert events.collisions[0].other_speed > 5.0  # the car that hit it drove
    assert actors.speed[ego] < 0.5  # pushed a little at most


def _route(table: LaneTable, lanes):
    from plantrl.envs.route import Route

    return Route.from_lanes(table, [table.position_of[lane] for lane in lanes])


def _invading_car_meets_a_standing_ego(offset: float, checks_path: bool) -> tuple[World, int, int]:
    """An oncoming car cutting ``offset`` m over toward the centre line meets an ego that
    stands in the middle of a 90-degree bend, 0.4 m left of its lane's centre."""
    net, fwd, onc = two_way_road([("straight", 60.0), ("arc", 45.0, -90.0), ("straight", 120.0)])
    table = LaneTable.from_network(net)
    ego_route = route_lanes(net, fwd[0], fwd[-1], 0)
    ego = add_ego(actors := Actors(), table, ego_route[1], 35.0, lateral=0.4)
    car = add_car(actors, table, route_lanes(net, onc[0], onc[-1], 0)[0], 60.0, speed=8.3, lane_change=False)
    actors.lat_offset[car], actors.checks_path[car] = offset, checks_path
    world = World(net, actors, _route(table, ego_route), WorldConfig())
    for _ in range(int(30 / 0.05)):
        world.tick(Control(0.0, 0.0, 1.0))
    return world, ego, car


def test_an_invading_car_stops_for_an_ego_in_its_swept_path_as_carlas_basic_agent_does() -> None:
    # 2 m over: its body overlaps the ego's by 0.45 m; it sees the ego round the bend and
    # stops at IDM's jam distance instead of running into it
    world, ego, car = _invading_car_meets_a_standing_ego(2.0, checks_path=True)
    a = world.actors
    assert a.behaviour[car] == Behaviour.IDM and world.traffic_collisions == 0
    assert a.speed[car] < 0.1
    assert 8.0 < float(np.linalg.norm(a.position[car] - a.position[ego])) < 16.0
    # the same car driving by highway-env's lane-bound IDM alone does not see the ego
    world, _, car = _invading_car_meets_a_standing_ego(2.0, checks_path=False)
    assert world.actors.behaviour[car] == Behaviour.WRECK
    # 1 m over leaves 0.55 m between the bodies: the ego is not in its path and it drives by
    world, ego, car = _invading_car_meets_a_standing_ego(1.0, checks_path=True)
    a = world.actors
    assert a.behaviour[car] == Behaviour.IDM and a.speed[car] > 7.5
    assert float(np.linalg.norm(a.position[car] - a.position[ego])) > 60.0
