"""World speed benchmark (``plantrl bench world``): highway-env against our world.

Measured in one process, one core:
(a) highway-env's own ``highway-v0`` (50 vehicles) at ``simulation_frequency=20``: simulation
    steps/s of ``Road.act(); Road.step(1/20)``, the loop its ``env.step`` runs per frame;
(b) the same scene in our world (``scene_highway_v0``): ``World.tick`` steps/s;
(c) a 40-actor two-way road with parked cars, cones and oncoming traffic: ``World.tick``;
(d) full ``env.step`` decisions/s on scene (c): tokens, controllers and 5 ticks each.
Memory: the deep size of one env (world, actors, lane table) from ``tracemalloc``.
"""

from __future__ import annotations

import gc
import time
import tracemalloc
from typing import Any

import numpy as np

from plantrl.envs.actors import Kind
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenes import Scene, add_static, locate, scene_highway_v0, scene_two_way
from plantrl.envs.scripted import route_plan



def scene40(rng: np.random.Generator) -> Scene:
    """Scene (c): a 400 m two-way road, oncoming traffic, parked cars and a construction
    site, topped up with parked cars to exactly 40 actors (the ego included)."""
    scene = scene_two_way(rng, length=400.0, oncoming_density=4.0, parked=8, duration_s=60.0)
    table = LaneTable.from_network(scene.network)
    s = 30.0
    while len(scene.actors) < 40:
        lane, s_local = locate(table, scene.route_lanes, s)
        add_static(scene.actors, table, Kind.PARKED_CAR, lane, s_local, lateral=-3.2, tag="parked")
        s += 9.0
    if len(scene.actors) > 40:
        raise RuntimeError(f"scene (c) drew {len(scene.actors)} actors, more than 40")
    return scene


def _rate(fn: Any, min_seconds: float) -> float:
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds:
            return n / elapsed


def highway_env_steps_per_s(seconds: float, seed: int = 0) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers highway-v0)

    env = gym.make("highway-v0", config={"simulation_frequency": 20, "policy_frequency": 20,
                                         "vehicles_count": 50})
    env.reset(seed=seed)
    road = env.unwrapped.road  # type: ignore[attr-defined]
    dt = 1 / 20

    def step() -> None:
        road.act()
        road.step(dt)

    rate = _rate(step, seconds)
    env.close()
    return rate


def world_steps_per_s(scene: Scene, seconds: float) -> float:
    from plantrl.envs.controllers import Control

    env = PlanTDrivingEnv()
    env.load_scene(scene)
    world = env.world
    assert world is not None
    control = Control(0.0, 0.3, 0.0)
    return _rate(lambda: world.tick(control), seconds)


def decisions_per_s(seconds: float, seed: int = 0) -> float:
    env = PlanTDrivingEnv(scene_factory=scene40)
    env.reset(seed=seed)
    state = {"env": env}

    def decide() -> None:
        e = state["env"]
        world = e.world
        _, _, term, trunc, _ = e.step(route_plan(world, 8.0).to_action())
        if term or trunc:
            e.reset(seed=seed)

    return _rate(decide, seconds)


def env_memory_bytes(seed: int = 0) -> int:
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    env = PlanTDrivingEnv(scene_factory=scene40)
    env.reset(seed=seed)
    for _ in range(4):
        env.step(route_plan(env.world, 8.0).to_action())  # type: ignore[arg-type]
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    del env
    return after - before


def run(seconds: float = 3.0, seed: int = 0) -> dict[str, Any]:
    hw = highway_env_steps_per_s(seconds, seed)
    ours = world_steps_per_s(scene_highway_v0(np.random.default_rng(seed)), seconds)
    s40_scene = scene40(np.random.default_rng(seed))
    n40 = len(s40_scene.actors)
    s40 = world_steps_per_s(s40_scene, seconds)
    dps = decisions_per_s(seconds, seed)
    return {
        "highway_env_steps_per_s": round(hw, 1),
        "plantrl_steps_per_s": round(ours, 1),
        "ratio": round(ours / hw, 1),
        "scene40_actors": n40,
        "scene40_steps_per_s": round(s40, 1),
        "scene40_decisions_per_s": round(dps, 1),
        "env_memory_mb": round(env_memory_bytes(seed) / 2**20, 2),
        "seconds_per_measurement": seconds,
    }


