"""Scenario files: every family loads, builds and drives; malformed files fail with one
ScenarioError naming file, field and reason (fuzzed)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from plantrl.envs.actors import Kind
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.scenario import SCENARIO_DIR, ScenarioError, build, list_families, load, parse
from plantrl.envs.scripted import route_plan

FAMILIES = {family: path for family, path in list_families()}
VALID = {path.stem: yaml.safe_load(path.read_text()) for path in sorted(SCENARIO_DIR.glob("*.yaml"))}


def test_every_required_family_is_packaged() -> None:
    required = {
        "ConstructionObstacle",
        "Accident",
        "ParkedObstacle",
        "ParkingCutIn",
        "PedestrianCrossing",
        "SignalizedJunction",
        "StopSign",
        "EmergencyVehicleBehind",
        "OppositeVehicleTakingPriority",
        "InvadingTurn",
        "DenseTraffic",
        "LongRoute",
    }
    assert required <= set(FAMILIES)


def _snapshot(scene):
    a = scene.actors
    return a.position.tobytes() + a.heading.tobytes() + a.speed.tobytes() + a.kind.tobytes()


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_file_and_seed_fix_the_scene(family: str) -> None:
    spec = load(FAMILIES[family])
    a = build(spec, np.random.default_rng(7))
    b = build(spec, np.random.default_rng(7))
    c = build(spec, np.random.default_rng(8))
    assert _snapshot(a) == _snapshot(b)
    if spec.variables or spec.traffic:
        assert _snapshot(a) != _snapshot(c)


def _drive(family: str, seed: int, speed: float = 8.0):
    env = PlanTDrivingEnv({"scenario": family})
    env.reset(seed=seed)
    steps = []
    while True:
        _, _, term, trunc, info = env.step(route_plan(env.world, speed).to_action())
        steps.append(info["events"])
        if term or trunc:
            return env, steps


def _hits(steps, attr: str, value: str) -> int:
    return sum(1 for s in steps for c in s["collisions"] if c[attr] == value)


# What a plain lane-following plan (no bypass, no yielding, no stopping) must run into.
EXPECTED = {
    "ConstructionObstacle": lambda st: (
        _hits(st, "other_kind", "warning_sign") + _hits(st, "other_kind", "cone") > 0
    ),
    "Accident": lambda st: _hits(st, "other_class", "vehicle") + _hits(st, "other_kind", "warning_sign") > 0,
    "ParkedObstacle": lambda st: (
        _hits(st, "other_class", "vehicle") + _hits(st, "other_kind", "warning_sign") > 0
    ),
    "ParkingCutIn": lambda st: _hits(st, "other_kind", "parked_car") > 0,
    "PedestrianCrossing": lambda st: _hits(st, "other_class", "pedestrian") > 0,
    "SignalizedJunction": lambda st: sum(len(s["red_lights"]) for s in st) > 0,
    "StopSign": lambda st: sum(len(s["stop_signs"]) for s in st) > 0,
    "EmergencyVehicleBehind": lambda st: sum(len(s["failed_to_yield"]) for s in st) > 0,
    "InvadingTurn": lambda st: _hits(st, "other_kind", "car") > 0,
    "DenseTraffic": lambda st: st[-1]["progress_pct"] > 50,
    "LongRoute": lambda st: sum(len(s["collisions"]) for s in st) >= 2,
}


@pytest.mark.parametrize("family", sorted(EXPECTED))
def test_each_family_is_drivable_and_a_lane_follower_meets_its_hazard(family: str) -> None:
    env, steps = _drive(family, seed=0)
    assert len(steps) >= 20 and steps[-1]["t"] > 5.0
    assert EXPECTED[family](steps), f"{family}: the lane follower did not meet the hazard"


def test_a_drawn_speed_limit_reaches_every_lane_and_the_token(tmp_path: Path) -> None:
    d = copy.deepcopy(VALID["construction_obstacle"])
    d["speed_limit_kmh"] = {"choice": [50, 120]}
    f = tmp_path / "limits.yaml"
    f.write_text(_text(d))
    seen = set()
    spec = load(f)
    for seed in range(8):
        env = PlanTDrivingEnv(scene_factory=lambda rng: build(spec, rng))
        obs, _ = env.reset(seed=seed)
        limits = {round(float(v) * 3.6) for v in env.world.lanes.speed_limit}
        assert len(limits) == 1, limits  # one limit per episode, on every lane
        seen |= limits
        assert int(obs["speed_limit"][0]) == {50: 0, 120: 3}[limits.pop()]
    assert seen == {50, 120}
    d["speed_limit_kmh"] = {"uniform": [50, 150]}
    f.write_text(_text(d))
    with pytest.raises(ScenarioError, match="speed_limit_kmh: out of range"):
        load(f)


@pytest.mark.parametrize("road", ["pedestrian_crossing", "stop_sign"])
def test_only_background_traffic_sets_the_min_speed_reference(tmp_path: Path, road: str) -> None:
    """A traffic block's cars are the minimum-speed test's background unless the block has
    ``role: scenario`` (CARLA's scenario flows); then there is no reference speed."""
    d = copy.deepcopy(VALID[road])
    speeds = {}
    for role in ("background", "scenario"):
        d["traffic"]["role"] = role
        f = tmp_path / f"{role}.yaml"
        f.write_text(_text(d))
        spec = load(f)
        env = PlanTDrivingEnv(scene_factory=lambda rng, spec=spec: build(spec, rng))
        env.reset(seed=3)
        for _ in range(80):  # 20 s: the junction's spawners add cars
            env.step(route_plan(env.world, 0.0).to_action())
        cars = [t for t in env.world.actors.tag if t in ("traffic", "flow")]
        assert len(cars) > 0
        assert set(cars) == {"traffic" if role == "background" else "flow"}
        speeds[role] = env.world.background_speed()
    assert speeds["background"] is not None and speeds["background"] > 0.0
    assert speeds["scenario"] is None


def test_present_draws_whether_an_actor_is_built(tmp_path: Path) -> None:
    d = copy.deepcopy(VALID["construction_obstacle"])
    sign = next(a for a in d["actors"] if a["kind"] == "warning_sign")
    kinds = {}
    for present in (0, 1, {"choice": [0, 1]}):
        sign["present"] = present
        f = tmp_path / "present.yaml"
        f.write_text(_text(d))
        spec = load(f)
        kinds[str(present)] = [
            sum(k == Kind.WARNING_SIGN for k in build(spec, np.random.default_rng(seed)).actors.kind)
            for seed in range(12)
        ]
    assert kinds["0"] == [0] * 12 and kinds["1"] == [1] * 12
    assert set(kinds["{'choice': [0, 1]}"]) == {0, 1}
    sign["present"] = 2
    f.write_text(_text(d))
    with pytest.raises(ScenarioError, match=r"actors\[0\].present: out of range"):
        load(f)


def test_a_reference_can_scale_a_variable(tmp_path: Path) -> None:
    """``lim * 0.5 - 10``: the pedestrian's trigger follows the drawn limit."""
    d = copy.deepcopy(VALID["pedestrian_crossing"])
    d["vars"]["lim"] = {"choice": [50, 120]}
    d["speed_limit_kmh"] = "lim"
    d["actors"][0]["trigger_m"] = "lim * 0.5 - 10"
    f = tmp_path / "scaled.yaml"
    f.write_text(_text(d))
    spec = load(f)
    seen = set()
    for seed in range(8):
        trigger = build(spec, np.random.default_rng(seed)).rules.crossings[0].trigger_m
        assert trigger in (15.0, 50.0)  # 50 * 0.5 - 10 and 120 * 0.5 - 10
        seen.add(trigger)
    assert seen == {15.0, 50.0}
    d["actors"][0]["trigger_m"] = "lim * -1"
    f.write_text(_text(d))
    with pytest.raises(ScenarioError, match=r"trigger_m: out of range .* can take -120 .. -50"):
        load(f)


# ---------------------------------------------------------------------------- malformed files
def _text(d) -> str:
    return yaml.safe_dump(d, sort_keys=False)


@pytest.mark.parametrize(
    "mutate, path, reason",
    [
        (lambda d: d.update(colour="red"), "colour", "unknown key"),
        (lambda d: d["road"].update(lanes="two"), "road.lanes", "expected an integer"),
        (lambda d: d["road"].update(lanes=3), "road.lanes", "out of range"),
        (lambda d: d.update(duration_s=-4), "duration_s", "out of range"),
        (lambda d: d["actors"][0].update(lane="sidewalk"), "actors[0].lane", "unknown lane"),
        (lambda d: d["actors"][1].update(s="nowhere + 3"), "actors[1].s", "unknown variable"),
        (lambda d: d["actors"][1].update(s={"uniform": [5, 1]}), "actors[1].s.uniform", "low <= high"),
        (lambda d: d["actors"][0].update(kind="tree"), "actors[0].kind", "must be one of"),
        (lambda d: d.pop("road"), "road", "required key is missing"),
        (lambda d: d["road"].update(segments=[["loop", 3]]), "road.segments[0]", "expected [straight"),
        (lambda d: d["traffic"].update(role="ambient"), "traffic.role", "must be one of"),
    ],
)
def test_malformed_files_name_the_field_and_the_reason(
    tmp_path: Path, mutate, path: str, reason: str
) -> None:
    d = copy.deepcopy(VALID["construction_obstacle"])
    mutate(d)
    f = tmp_path / "bad.yaml"
    f.write_text(_text(d))
    with pytest.raises(ScenarioError) as err:
        build(load(f), np.random.default_rng(0))
    assert err.value.source == str(f) and err.value.path == path and reason in err.value.reason
    assert str(err.value).startswith(f"{f}: {path}: ")


def test_overlapping_spawn_and_off_road_positions_are_errors() -> None:
    d = copy.deepcopy(VALID["parked_obstacle"])
    d["actors"].append({"kind": "parked_car", "s": "site + 1", "lateral": -0.9, "tag": "twin"})
    with pytest.raises(ScenarioError, match="overlapping spawn"):
        build(parse(_text(d), "twin.yaml"), np.random.default_rng(0))
    d = copy.deepcopy(VALID["parked_obstacle"])
    d["actors"][1]["s"] = 900
    with pytest.raises(ScenarioError, match=r"actors\[1\].s: s = 900.0 m is off its lane sequence"):
        build(parse(_text(d), "far.yaml"), np.random.default_rng(0))


def test_unreadable_and_non_yaml_files(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="cannot read"):
        load(tmp_path / "missing.yaml")
    f = tmp_path / "garbage.yaml"
    f.write_text("road: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load(f)
    f.write_text("- just\n- a list\n")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load(f)


def _nodes(node, prefix=()):
    """Every (path, value) in a parsed YAML tree."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _nodes(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _nodes(v, (*prefix, i))


def _set(root, path, value) -> None:
    for p in path[:-1]:
        root = root[p]
    root[path[-1]] = value


def _required(path) -> set[str]:
    """Keys that must be present in the mapping at ``path``."""
    if path == ():
        return {"name", "family", "road"}
    if path == ("road",):
        return {"type"}
    if len(path) == 2 and path[0] == "actors":
        return {"kind", "s"}
    if len(path) == 2 and path[0] == "bypass":
        return {"from", "to"}
    if len(path) == 2 and path[0] == "zones":
        return {"from", "to", "timeout_s"}
    return set()


@st.composite
def malformed(draw):
    """A packaged file with one thing surely broken: an unknown key (outside ``vars``, whose
    keys are free names), a required key removed, a value replaced by a list of strings
    (valid nowhere), or a number pushed out of range or made non-finite."""
    name = draw(st.sampled_from(sorted(VALID)))
    d = copy.deepcopy(VALID[name])
    nodes = list(_nodes(d))
    how = draw(st.sampled_from(["unknown_key", "remove_required", "string_list", "bad_number"]))
    if how == "unknown_key":
        where, node = draw(
            st.sampled_from([(p, n) for p, n in nodes if isinstance(n, dict) and p != ("vars",)])
        )
        node["zz_" + draw(st.text("abcdefgh", min_size=1, max_size=6))] = draw(st.integers(0, 9))
    elif how == "remove_required":
        choices = [(p, k) for p, n in nodes if isinstance(n, dict) for k in sorted(_required(p) & set(n))]
        where, key = draw(st.sampled_from(choices))
        node = d
        for p in where:
            node = node[p]
        del node[key]
    elif how == "string_list":
        where, _ = draw(st.sampled_from([(p, n) for p, n in nodes if p]))
        _set(d, where, [draw(st.text("xyz", min_size=1, max_size=3))])
    else:
        numbers = [(p, n) for p, n in nodes if p and isinstance(n, int | float) and not isinstance(n, bool)]
        where, _ = draw(st.sampled_from(numbers))
        _set(d, where, draw(st.sampled_from([-1e9, 1e9, float("inf"), float("-inf"), float("nan")])))
    return name, how, _text(d)


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(malformed())
def test_fuzzed_malformed_files_raise_only_scenario_errors(case) -> None:
    name, how, text = case
    with pytest.raises(ScenarioError) as err:
        build(parse(text, f"fuzz/{name}.yaml"), np.random.default_rng(0))
    assert str(err.value).startswith(f"fuzz/{name}.yaml: "), how
