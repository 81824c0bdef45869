"""World speed benchmark (``plantrl bench world``): highway-env against our world.

Measured in one process, one core:
(a) highway-env's own ``highway-v0`` (50 vehicles) at ``simulation_frequency=20``: simulation
    steps/s of ``Road.act(); Road.step(1/20)``, the loop its ``env.step`` runs per frame
    (observation and reward excluded, which flatters highway-env);
(b) the same scene in our world (``scene_highway_v0``, its ego driven by IDM like highway-env's
    lane-keeping controlled vehicle): ``World.tick`` steps/s;
(c) a 40-actor two-way road with parked cars, cones, oncoming traffic and the rule-bearing
    actors (light, pedestrian, cut-in car, emergency vehicle; the ego stands): ``World.tick``;
(d) full ``env.step`` decisions/s on scene (c): tokens, controllers and 5 ticks each.
Memory: what one env allocates (world, actors, lane table, caches), from ``tracemalloc``.
(a)-(c) run fresh 40 s episodes (highway-v0's duration), so every simulator is timed on the
same stretch of simulated time; building scenes is not timed.
"""

from __future__ import annotations

import gc
import time
import tracemalloc
from typing import Any

import numpy as np

from plantrl.envs.actors import Kind
from plantrl.envs.controllers import Control
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.lanes import LaneTable
from plantrl.envs.rule_actors import add_crossing, add_cut_in, add_emergency, add_stop_line
from plantrl.envs.scenes import Scene, add_static, locate, scene_highway_v0, scene_two_way
from plantrl.envs.scripted import route_plan
from plantrl.envs.world import World


def scene40(rng: np.random.Generator) -> Scene:
    """Scene (c): a 400 m two-way road with oncoming traffic, parked cars and a construction
    site, plus the rule-bearing actors (a traffic light, a pedestrian crossing, a car that
    cuts in, an emergency vehicle from behind), topped up with parked cars to exactly 40
    actors (the ego included)."""
    scene = scene_two_way(rng, length=400.0, oncoming_density=4.0, parked=6, duration_s=60.0)
    table = LaneTable.from_network(scene.network)
    actors, spec, route = scene.actors, scene.rules, scene.route_lanes
    light_lane, light_s = locate(table, route, 250.0)
    add_stop_line(actors, table, spec, light_lane, s=light_s, kind="light")
    ped_lane, ped_s = locate(table, route, 200.0)
    add_crossing(actors, table, spec, ped_lane, ped_s, cross_m=11.0, trigger_m=30.0)
    cut_lane, cut_s = locate(table, route, 60.0)
    add_cut_in(actors, table, spec, cut_lane, cut_s, trigger_m=20.0)
    add_emergency(actors, table, route[0], 1.0, speed=12.0, target_speed=20.0)
    s = 30.0
    while len(actors) < 40:
        lane, s_local = locate(table, route, s)
        add_static(actors, table, Kind.PARKED_CAR, lane, s_local, lateral=-3.2, tag="parked")
        s += 9.0
    if len(actors) > 40:
        raise RuntimeError(f"scene (c) drew {len(actors)} actors, more than 40")
    return scene


EPISODE_TICKS = 800  # 40 s at 20 Hz: highway-v0's episode duration


def _timed_episodes(make: Any, tick: Any, min_seconds: float, episode_ticks: int = EPISODE_TICKS) -> float:
    """Ticks per second over fresh 40 s episodes; building a scene is not timed, so every
    simulator is measured on the same stretch of simulated time."""
    ticks, elapsed = 0, 0.0
    while elapsed < min_seconds:
        state = make()
        start = time.perf_counter()
        for _ in range(episode_ticks):
            tick(state)
        elapsed += time.perf_counter() - start
        ticks += episode_ticks
    return ticks / elapsed


def highway_env_steps_per_s(seconds: float, seed: int = 0, episode_ticks: int = EPISODE_TICKS) -> float:
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers highway-v0)

    env = gym.make(
        "highway-v0", config={"simulation_frequency": 20, "policy_frequency": 20, "vehicles_count": 50}
    )
    dt = 1 / 20
    episode = [seed]

    def make() -> Any:
        env.reset(seed=episode[0])
        episode[0] += 1
        return env.unwrapped.road  # type: ignore[attr-defined]

    def tick(road: Any) -> None:  # what highway-env's env.step runs per simulation frame
        road.act()
        road.step(dt)

    rate = _timed_episodes(make, tick, seconds, episode_ticks)
    env.close()
    return rate


def world_steps_per_s(
    scene_fn: Any, seconds: float, seed: int = 0, episode_ticks: int = EPISODE_TICKS
) -> float:
    control = Control(0.0, 0.0, 1.0)  # an ego that stands: traffic does the work
    episode = [seed]

    def make() -> World:
        env = PlanTDrivingEnv()
        env.load_scene(scene_fn(np.random.default_rng(episode[0])))
        episode[0] += 1
        assert env.world is not None
        return env.world

    return _timed_episodes(make, lambda world: world.tick(control), seconds, episode_ticks)


def decisions_per_s(seconds: float, seed: int = 0, episode_ticks: int = EPISODE_TICKS) -> float:
    """Full ``env.step`` decisions/s on scene (c) with the scripted route-following plan
    (tokens, plan execution and 5 ticks per decision; plan making included)."""
    decisions, elapsed = 0, 0.0
    episode = seed
    while elapsed < seconds:
        env = PlanTDrivingEnv(scene_factory=scene40)
        env.reset(seed=episode)
        episode += 1
        start = time.perf_counter()
        for _ in range(max(episode_ticks // 5, 1)):
            world = env.world
            assert world is not None
            _, _, term, trunc, _ = env.step(route_plan(world, 8.0).to_action())
            decisions += 1
            if term or trunc:
                break
        elapsed += time.perf_counter() - start
    return decisions / elapsed


def env_memory_bytes(seed: int = 0) -> int:
    gc.collect()
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    env = PlanTDrivingEnv(scene_factory=scene40)
    env.reset(seed=seed)
    for _ in range(4):
        assert env.world is not None
        env.step(route_plan(env.world, 8.0).to_action())
    after = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    del env
    return after - before


def run(seconds: float = 3.0, seed: int = 0, episode_ticks: int = EPISODE_TICKS) -> dict[str, Any]:
    hw = highway_env_steps_per_s(seconds, seed, episode_ticks)
    ours = world_steps_per_s(
        lambda rng: scene_highway_v0(rng, ego_as_traffic=True), seconds, seed, episode_ticks
    )
    n40 = len(scene40(np.random.default_rng(seed)).actors)
    s40 = world_steps_per_s(scene40, seconds, seed, episode_ticks)
    dps = decisions_per_s(seconds, seed, episode_ticks)
    return {
        "highway_env_steps_per_s": round(hw, 1),
        "plantrl_steps_per_s": round(ours, 1),
        "ratio": round(ours / hw, 1),
        "scene40_actors": n40,
        "scene40_steps_per_s": round(s40, 1),
        "scene40_decisions_per_s": round(dps, 1),
        "env_memory_mb": round(env_memory_bytes(seed) / 2**20, 2),
        "seconds_per_measurement": seconds,
        "episode_ticks": episode_ticks,
    }
