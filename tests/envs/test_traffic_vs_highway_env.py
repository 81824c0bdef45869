"""Differential test: our vectorised IDM/MOBIL against highway-env's own vehicles."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle

from plantrl.envs.actors import Actors, Behaviour, Kind
from plantrl.envs.world import World

SECONDS = 20.0
DT = 0.05


def _highway_env_road(seed: int, lane_change: bool, vehicles: int) -> Road:
    net = RoadNetwork.straight_road_network(4, speed_limit=30, length=5000)
    road = Road(network=net, np_random=np.random.RandomState(seed), neighbour_vehicles_connected_lanes=True)
    for _ in range(vehicles):
        v = IDMVehicle.create_random(road, spacing=0.8)
        v.randomize_behavior()
        v.enable_lane_change = lane_change
        road.vehicles.append(v)
    return road


def _mirror(road: Road) -> World:
    actors = Actors()
    for v in road.vehicles:
        actors.append(
            Kind.CAR,
            v.position.copy(),
            v.heading,
            v.speed,
            behaviour=Behaviour.IDM,
            length=v.LENGTH,
            width=v.WIDTH,
            target_speed=v.target_speed,
            delta=v.DELTA,
            timer=v.timer,
            lane_change=v.enable_lane_change,
        )
    world = World(road.network, actors)
    for k, v in enumerate(road.vehicles):
        world.actors.target_lane[k] = world.lanes.position_of[v.target_lane_index]
    return world


def _run(seed: int, lane_change: bool, vehicles: int = 24):
    road = _highway_env_road(seed, lane_change, vehicles)
    world = _mirror(road)
    max_err = 0.0
    ours, theirs = set(), set()
    prev_h = [v.target_lane_index for v in road.vehicles]
    prev_o = world.actors.target_lane.copy()
    for step in range(int(SECONDS / DT)):
        road.act()
        road.step(DT)
        world.tick(None)
        positions = np.array([v.position for v in road.vehicles])
        max_err = max(max_err, float(np.abs(positions - world.actors.position).max()))
        tick = step // 20  # 1 s decision ticks (LANE_CHANGE_DELAY)
        for k, v in enumerate(road.vehicles):
            if v.target_lane_index != prev_h[k]:
                theirs.add((k, tick, v.target_lane_index))
            prev_h[k] = v.target_lane_index
            if world.actors.target_lane[k] != prev_o[k]:
                ours.add((k, tick, world.lanes.index[world.actors.target_lane[k]]))
        prev_o = world.actors.target_lane.copy()
    assert not any(v.crashed for v in road.vehicles), "the reference scene must be crash-free"
    return max_err, ours, theirs


def test_idm_positions_match_highway_env() -> None:
    max_err, ours, theirs = _run(seed=1, lane_change=False)
    assert not ours and not theirs
    assert max_err <= 0.01


@pytest.mark.parametrize("seed", [0, 3])
def test_mobil_lane_changes_match_highway_env(seed: int) -> None:
    _, ours, theirs = _run(seed=seed, lane_change=True)
    assert len(theirs) >= 5, "the scene must exercise MOBIL"
    matched = len(ours & theirs)
    assert matched >= 0.95 * len(theirs)
    assert len(ours) <= len(theirs) / 0.95  # and we do not invent extra lane changes
