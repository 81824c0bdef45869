"""Perturbations: named, composable, applied to scenes from files and to live envs."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.actors import Kind, ObjectClass
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.perturb import (
    SWEEPS,
    Selector,
    add_actor,
    apply_to_env,
    move,
    place_ego_before,
    remove,
    rotate_ego,
    set_speed_limit,
    set_trigger,
    shift_ego,
)
from plantrl.envs.scenario import build, load

SIGN = Selector(kind="warning_sign")


def _scene(name: str = "construction_obstacle", seed: int = 0):
    return build(load(name), np.random.default_rng(seed))


def test_move_and_remove_by_selector_leave_the_original_alone() -> None:
    scene = _scene()
    before = scene.actors.position.copy()
    moved = move(Selector(tag="construction"), dlateral=4.0)(scene)
    rows = Selector(tag="construction").rows(scene)
    assert np.allclose(moved.actors.position[rows, 1] - before[rows, 1], 4.0)  # straight road along x
    assert np.array_equal(scene.actors.position, before)  # a perturbation copies
    gone = remove(Selector(kind="cone"))(scene)
    assert not gone.actors.alive[gone.actors.kind == Kind.CONE].any()
    assert gone.actors.alive[gone.actors.kind == Kind.WARNING_SIGN].all()
    one = remove(Selector(kind="cone", index=0))(scene)
    assert (~one.actors.alive).sum() == 1
    with pytest.raises(ValueError, match="no actor matches"):
        remove(Selector(tag="nothing"))(scene)
    with pytest.raises(ValueError, match="unknown kind"):
        Selector(kind="tree")


def test_ego_shift_rotate_and_place_before() -> None:
    scene = _scene()
    out = (shift_ego(ds=5.0, dlateral=0.5) + rotate_ego(20))(scene)
    assert np.allclose(out.actors.position[0] - scene.actors.position[0], [5.0, 0.5])
    assert np.isclose(out.actors.heading[0] - scene.actors.heading[0], np.radians(20))
    placed = place_ego_before(SIGN, 12.0)(scene)
    sign = SIGN.rows(placed)[0]
    front = placed.actors.position[0, 0] + placed.actors.length[0] / 2
    assert np.isclose(placed.actors.position[sign, 0] - front, 12.0)
    env = PlanTDrivingEnv(scene_factory=lambda rng: placed)
    obs, _ = env.reset(seed=0)
    statics = obs["objects"][obs["object_class"] == ObjectClass.STATIC]
    assert np.isclose(statics[:, 0].min(), 12.0 + placed.actors.length[0] / 2, atol=1e-6)


def test_speed_limit_and_trigger_changes_reach_the_planner_and_the_rules() -> None:
    scene = _scene("pedestrian_crossing")
    for kmh, index in ((50, 0), (100, 2), (120, 3)):
        env = PlanTDrivingEnv(scene_factory=lambda rng, k=kmh: set_speed_limit(k)(scene))
        obs, _ = env.reset(seed=0)
        assert obs["speed_limit"][0] == index
    ped = Selector(cls="pedestrian")
    far = set_trigger(ped, 80.0)(scene)
    assert far.rules.crossings[0].trigger_m == 80.0
    with pytest.raises(ValueError, match="has no trigger"):
        set_trigger(SIGN, 5.0)(_scene())


def test_add_actor_and_composition_names() -> None:
    scene = _scene()
    p = add_actor("cone", s=30.0, lateral=0.5) + remove(Selector(kind="warning_sign"))
    out = p(scene)
    assert len(out.actors) == len(scene.actors) + 1
    assert p.name == "add(cone, s=30, lat=0.5) + remove(kind=warning_sign)"


def test_perturbing_a_live_env_changes_the_next_observation_only_as_asked() -> None:
    env = PlanTDrivingEnv({"scenario": "construction_obstacle"})
    env.reset(seed=1)
    from plantrl.envs.scripted import route_plan

    for _ in range(8):
        env.step(route_plan(env.world, 8.0).to_action())
    t = env.world.t
    obs = apply_to_env(env, remove(Selector(kind="cone")))
    assert env.world.t == t
    assert not any(env.world.actors.kind[env.world.actors.alive] == Kind.CONE)
    assert ObjectClass.STATIC in obs["object_class"].tolist()  # the warning sign is still there
    env.step(route_plan(env.world, 8.0).to_action())  # and the episode goes on


def test_the_paper_sweeps_build_on_their_scenarios() -> None:
    for name, (scenario, points) in SWEEPS.items():
        scene = _scene(scenario, seed=3)
        for label, p in points:
            out = p(scene)
            env = PlanTDrivingEnv(scene_factory=lambda rng, s=out: s)
            obs, _ = env.reset(seed=0)
            assert env.observation_space.contains(obs), (name, label)
