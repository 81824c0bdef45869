"""The gymnasium env: API conformance, determinism, spaces, visibility, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import plantrl.envs  # noqa: F401  (registers the ids)
from plantrl.envs.actors import Actors, Kind, ObjectClass
from plantrl.envs.config import ConfigError
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenes import Scene, add_ego, add_fence, add_static, kmh, route_lanes, two_way_road
from plantrl.envs.scripted import route_plan


@pytest.mark.parametrize("env_id", sorted(plantrl.envs.ENV_IDS))
def test_registered_envs_pass_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id, config={**plantrl.envs.ENV_IDS[env_id], "observation": {"privileged": True}})
    check_env(env.unwrapped, skip_render_check=True)


def test_check_env_with_map_raster_and_render() -> None:
    env = PlanTDrivingEnv({"observation": {"map_raster": True}}, render_mode="rgb_array")
    check_env(env)
    obs, _ = env.reset(seed=0)
    raster = obs["map"]
    assert raster.shape == (128, 128) and raster.dtype == np.uint8
    assert {0, 1, 3} <= set(np.unique(raster).tolist())  # background, road and broken lines
    image = env.render()
    assert image is not None and image.shape == (400, 640, 3) and image.std() > 10


def _rollout(seed: int, steps: int = 30):
    env = PlanTDrivingEnv({"scene_kwargs": {"oncoming_density": 4.0}})
    obs, _ = env.reset(seed=seed)
    out = [obs]
    infos = []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(route_plan(env.world, 9.0).to_action())
        out.append(obs)
        infos.append(info)
        if term or trunc:
            break
    return out, infos


def test_reset_with_a_seed_is_deterministic_bit_for_bit() -> None:
    a, ia = _rollout(3)
    b, ib = _rollout(3)
    c, _ = _rollout(4)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for key in x:
            assert x[key].tobytes() == y[key].tobytes()
    assert ia == ib
    assert a[0]["objects"].tobytes() != c[0]["objects"].tobytes()


def test_observation_is_in_space_and_shows_tokens_by_class() -> None:
    env = PlanTDrivingEnv()
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert ObjectClass.VEHICLE in obs["object_class"].tolist()
    assert ObjectClass.STATIC not in obs["object_class"].tolist()  # the site is 110 m ahead: beyond range
    route = obs["route"]
    assert np.isclose(route[0, 0], 2.5, atol=0.05) and np.allclose(np.diff(route[:, 0]), 1.0, atol=0.05)
    assert obs["speed_limit"][0] == 0  # 50 km/h
    for _ in range(8):  # 16 m closer: the cones and the warning sign come into range
        obs, *_ = env.step(route_plan(env.world, 8.0).to_action())
    assert ObjectClass.STATIC in obs["object_class"].tolist()


def _token_scene(objects: list[tuple[Kind, float, float]], **obs_cfg) -> dict:
    net, fwd, _ = two_way_road([("straight", 400.0)], 1, kmh(50))
    table = LaneTable.from_network(net)
    route = route_lanes(net, fwd[0], fwd[-1], 0)

    def factory(rng: np.random.Generator) -> Scene:
        actors = Actors()
        add_ego(actors, table, route[0], 100.0)
        for kind, dx, dy in objects:
            if kind == Kind.FENCE:
                add_fence(actors, table, route[0], 100.0 + dx, 100.0 + dx + 20.0, lateral=dy)
            else:
                add_static(actors, table, kind, route[0], 100.0 + dx, lateral=dy)
        return Scene(net, actors, route, 0.0, None, 30.0)

    env = PlanTDrivingEnv({"observation": obs_cfg}, scene_factory=factory)
    obs, info = env.reset(seed=0)
    obs["_dropped"] = info["objects_dropped"]
    return obs


def test_fences_are_never_tokens_and_the_range_is_the_plant2_ellipse() -> None:
    obs = _token_scene(
        [
            (Kind.FENCE, 5.0, -3.0),
            (Kind.CONE, 90.0, 0.0),
            (Kind.CONE, -45.0, 0.0),
            (Kind.CONE, -55.0, 0.0),
            (Kind.PARKED_CAR, 20.0, -3.0),
        ]
    )
    xs = sorted(float(x) for x, c in zip(obs["objects"][:, 0], obs["object_class"], strict=True) if c)
    assert np.allclose(xs, [-45.0, 20.0, 90.0], atol=1e-3)  # the fence and the cone at -55 m are not
    assert ObjectClass.LAYOUT not in obs["object_class"].tolist()
    old = _token_scene([(Kind.CONE, 29.0, 0.0), (Kind.CONE, 31.0, 0.0)], object_range="circle30")
    assert int((old["object_class"] > 0).sum()) == 1


def test_overflow_keeps_the_nearest_and_counts_the_rest() -> None:
    obs = _token_scene([(Kind.CONE, float(d), 0.0) for d in range(5, 50, 5)], max_objects=4)
    assert obs["_dropped"] == 5
    assert np.allclose(sorted(obs["objects"][:, 0]), [5, 10, 15, 20], atol=1e-3)


def test_invalid_config_names_the_field() -> None:
    with pytest.raises(ConfigError, match=r"EnvConfig: unknown key\(s\) \['observaton'\]"):
        PlanTDrivingEnv({"observaton": {}})
    with pytest.raises(ConfigError, match=r"EnvConfig.observation.max_objects: expected an integer"):
        PlanTDrivingEnv({"observation": {"max_objects": "many"}})
    with pytest.raises(ConfigError, match=r"EnvConfig.world.despawn_s"):
        PlanTDrivingEnv({"world": {"despawn_s": -1.0}})
    with pytest.raises(ConfigError, match=r"EnvConfig.world.events.blocked_s"):
        PlanTDrivingEnv({"world": {"events": {"blocked_s": float("nan")}}})
    with pytest.raises(ConfigError, match="unknown scene"):
        PlanTDrivingEnv({"scene": "moon"})


def _snapshot(env: PlanTDrivingEnv):
    w = env.world
    assert w is not None
    return (w.t, w.actors.position.copy(), w.actors.speed.copy(), w.actors.heading.copy(), len(env.event_log))


@pytest.mark.parametrize(
    "action, message",
    [
        (np.zeros(55, np.float32), r"action must have shape \(56,\)"),
        (np.zeros((28, 2), np.float32), r"action must have shape \(56,\)"),
        (
            np.where(np.arange(56) == 3, np.nan, 0.0).astype(np.float32),
            r"action\[3\] \(path point 1\) is nan",
        ),
        (
            np.where(np.arange(56) == 50, np.inf, 0.0).astype(np.float32),
            r"action\[50\] \(waypoints point 5\)",
        ),
    ],
)
def test_bad_actions_raise_and_leave_the_world_unchanged(action: np.ndarray, message: str) -> None:
    env = PlanTDrivingEnv()
    env.reset(seed=1)
    before = _snapshot(env)
    with pytest.raises(ValueError, match=message):
        env.step(action)
    after = _snapshot(env)
    assert before[0] == after[0] and before[4] == after[4]
    for x, y in zip(before[1:4], after[1:4], strict=True):
        assert np.array_equal(x, y)


def test_step_before_reset_and_after_the_end_are_clear_errors() -> None:
    env = PlanTDrivingEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(56, np.float32))
    env = PlanTDrivingEnv({"duration_s": 0.5})
    env.reset(seed=0)
    env.step(route_plan(env.world, 5.0).to_action())
    _, _, _, trunc, _ = env.step(route_plan(env.world, 5.0).to_action())
    assert trunc
    with pytest.raises(RuntimeError, match="episode has ended"):
        env.step(route_plan(env.world, 5.0).to_action())


def test_a_collision_does_not_end_the_episode() -> None:
    env = PlanTDrivingEnv({"scene_kwargs": {"oncoming_density": 0.0, "parked": 0}})
    env.reset(seed=0)
    hits = 0
    for _ in range(100):
        _, _, term, trunc, info = env.step(route_plan(env.world, 10.0).to_action())
        hits += len(info["events"]["collisions"])
        if hits:
            assert not term and not trunc
            break
    assert hits >= 1  # the scripted driver drives straight into the construction site
