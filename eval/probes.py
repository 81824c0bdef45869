"""The paper's eight analyses as probes: a sweep of perturbations on the probe seeds (never
used for collection or training), run for several drivers side by side.

Open-loop probes take one frame per (variant, seed): the scene is perturbed at reset, the
ego set to the expert's 50 km/h cruise speed (PlanT does not see it; the expert plans from
it) and the driver's plan read off. Closed-loop probes drive whole episodes.

Each probe writes ``OUT/<name>/rows.csv`` (one row per driver, variant and seed),
``plot.png`` (drivers side by side), ``probe.json`` (the headline number per driver with
its definition) and, for PlanT drivers, ``frames/*.png``: the frame with the predicted path
and waypoints, each object shaded by how much the plan queries attend to it.

Each probe's ``Rule`` says when a driver's reading shows the paper's shortcut and when the
driver does nothing the probe could test (``judge``); ``tests/eval/test_probe_verdicts.py``
holds every rule to a scripted driver with the shortcut, one without, and the lane follower.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from plantrl import atomic
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.geometry import box_gap, point_box_distance, to_world
from plantrl.envs.observation import observe
from plantrl.envs.perturb import (
    CRASH_MIN_SPEED,
    IDENTITY,
    SWEEPS,
    Perturbation,
    Selector,
    crash_ahead,
    move,
    place_ego_before,
    remove,
    set_ego_speed,
)
from plantrl.envs.plan import Plan
from plantrl.envs.render import draw_world
from plantrl.envs.suites import get_suite
from plantrl.parallel import run_jobs
from plantrl.policies.drivers import make_driver

SNAPSHOT_AT = 40  # decision pictured in closed-loop probes (10 s in)
CRUISE = 0.72 * 50 / 3.6  # m/s: the expert's cruise at 50 km/h (ExpertConfig.cruise_factor)
CONSTRUCTION = Selector(tag="construction")
CUT_IN = Selector(tag="cut_in")
EGO_HALF_WIDTH = 1.0  # m
NO_CARS = remove(Selector(kind="car"), missing_ok=True)


def probe_seeds(n: int | None = None, suite: str = "short") -> list[int]:
    """The first ``n`` probe seeds of a suite (a packaged name or a suite file), all by default."""
    seeds = get_suite(suite).seeds("probe")
    return seeds if n is None else seeds[: max(n, 0)]


# ---------------------------------------------------------------------------- geometry
def path_y_at(path: np.ndarray, x: float) -> float:
    """Lateral offset of a path (ego frame) where it reaches ``x`` (its end if it does not)."""
    if x >= path[-1, 0]:
        return float(path[-1, 1])
    k = int(np.searchsorted(path[:, 0], x))
    if k == 0:
        return float(path[0, 1])
    x0, x1 = path[k - 1, 0], path[k, 0]
    w = (x - x0) / max(x1 - x0, 1e-9)
    return float(path[k - 1, 1] * (1 - w) + path[k, 1] * w)


# ---------------------------------------------------------------------------- running drivers
@dataclass
class Frame:
    env: Any
    obs: dict[str, Any]
    plan: Plan
    attention: np.ndarray | None  # per actor row, normalised to [0, 1]; PlanT drivers only


def _driver_plan(driver: Any, env: Any, obs: dict[str, Any]) -> tuple[Plan, np.ndarray | None]:
    if hasattr(driver, "plan_with_attention"):
        action, attention = driver.plan_with_attention(env, obs)
        return Plan.from_action(action), attention
    return Plan.from_action(driver.act(env, obs)), None


def open_loop_frame(
    driver: Any,
    family: str,
    seed: int,
    perturbation: Perturbation,
    after_reset: Callable[[Any], None] | None = None,
) -> Frame:
    """One frame: the scene perturbed at reset, the ego at the 50 km/h cruise speed, and
    ``after_reset(env)`` (say, a pedestrian set walking) before the driver plans."""

    env = PlanTDrivingEnv({"scenario": family})
    obs, _ = env.reset(seed=seed, options={"perturbation": perturbation + set_ego_speed(CRUISE)})
    if after_reset is not None:
        after_reset(env)
        assert env.world is not None
        obs, _ = observe(env.world, env.cfg.observation, None)
    driver.reset(env)
    plan, attention = _driver_plan(driver, env, obs)
    return Frame(env, obs, plan, attention)


def episode(
    driver: Any,
    family: str,
    seed: int,
    perturbation: Perturbation = IDENTITY,
    on_step: Callable[[Any, Plan], Any] | None = None,
    snapshot_at: int | None = None,
    before_step: Callable[[Any], None] | None = None,
) -> tuple[Any, list[dict[str, Any]], list[Any], bytes | None]:
    """One closed-loop episode: the env at its end, the events per decision, what
    ``on_step(env, plan)`` returned after every decision, and a picture of decision
    ``snapshot_at`` (its plan drawn, objects shaded by attention for PlanT drivers).
    ``before_step(env)`` runs between a decision's plan and its step: what it changes in the
    world acts during that step, unseen by the plan. What ``on_step`` changes, the next
    decision sees."""

    env = PlanTDrivingEnv({"scenario": family})
    obs, _ = env.reset(seed=seed, options={"perturbation": perturbation})
    driver.reset(env)
    steps: list[dict[str, Any]] = []
    records: list[Any] = []
    png = None
    while True:
        if len(steps) == snapshot_at:
            plan, attention = _driver_plan(driver, env, obs)
            png = frame_png(Frame(env, obs, plan, attention), f"{family} | decision {snapshot_at}")
        else:
            plan = Plan.from_action(driver.act(env, obs))
        if before_step is not None:
            before_step(env)
        obs, _, terminated, truncated, info = env.step(plan.to_action())
        steps.append(info["events"])
        if on_step is not None:
            records.append(on_step(env, plan))
            obs = env.observe()  # on_step may change the world (the post-crash probe does)
        if terminated or truncated:
            return env, steps, records, png


def _rows_of(world: Any, selector: Selector) -> np.ndarray:
    """Rows of a live world's actors that match (a selector reads only ``.actors``)."""
    return selector.rows(SimpleNamespace(actors=world.actors))  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- the probes
HALF_CRUISE = CRUISE / 2  # m/s: "fast" in the target-speed probes
RISE_THRESHOLD = CRUISE / 4  # m/s: a speed-up the rotation and cut-in probes call a shortcut


@dataclass(frozen=True)
class Rule:
    """When a driver's reading shows the paper's shortcut. A reading is the driver's
    headline (``reading["headline"]``) with its details beside it; ``expert`` is the
    expert's reading, the reference of rules that compare (``needs_expert``)."""

    shows: Callable[[dict[str, Any], dict[str, Any] | None], bool]
    # why a reading cannot show the shortcut at all (a driver that does nothing here), or None
    does_nothing: Callable[[dict[str, Any]], str | None]
    statement: str  # the shortcut in words, for the verdict
    threshold: str  # the rule as the probes page states it
    needs_expert: bool = False
    # the headline of a driver without the shortcut, where the expert is no reference (it
    # has the shortcut itself); the report measures how far each driver is from it
    target: float | None = None


@dataclass(frozen=True)
class Probe:
    name: str
    insight: int
    mode: str  # "open-loop", "closed-loop" or both
    question: str
    headline: str  # the headline's definition
    unit: str
    run: Callable[[Any, list[int]], list[dict[str, Any]]]  # (driver, seeds) -> rows
    summarise: Callable[[list[dict[str, Any]]], float | None]  # the headline (None: no result)
    x: str  # the column plotted along x
    y: str  # the column plotted along y
    # secondary numbers per driver: the "does nothing" guards read them
    details: Callable[[list[dict[str, Any]]], dict[str, float | None]]
    rule: Rule


def judge(probe: Probe, reading: dict[str, Any] | None, expert: dict[str, Any] | None) -> tuple[str, str]:
    """``("shortcut" | "absent" | "inconclusive", why)`` for one driver's reading."""
    if reading is None or reading.get("headline") is None:
        return "inconclusive", "no result"
    reason = probe.rule.does_nothing(reading)
    if reason is not None:
        return "inconclusive", reason
    if probe.rule.needs_expert and (expert is None or expert.get("headline") is None):
        return "inconclusive", "the rule compares with the expert, which was not run"
    if probe.rule.shows(reading, expert):
        return "shortcut", probe.rule.statement
    return "absent", f"the rule is {probe.rule.threshold}"


def reading_of(result: dict[str, Any], spec: str) -> dict[str, Any] | None:
    """A driver's reading from a ``probe.json`` dict."""
    if spec not in result["headline"]:
        return None
    return {"headline": result["headline"][spec], **result.get("details", {}).get(spec, {})}


def _where(**match: Any) -> Callable[[dict[str, Any]], bool]:
    return lambda r: all(r.get(k) == v for k, v in match.items())


def _mean(
    rows: list[dict[str, Any]], key: str, where: Callable[[dict[str, Any]], bool] = lambda r: True
) -> float | None:
    values = [
        float(r[key]) for r in rows if where(r) and r.get(key, "") != "" and not math.isnan(float(r[key]))
    ]
    return float(np.mean(values)) if values else None


def _percent(
    rows: list[dict[str, Any]], key: str, where: Callable[[dict[str, Any]], bool] = lambda r: True
) -> float | None:
    mean = _mean(rows, key, where)
    return None if mean is None else 100.0 * mean


def _at_closest(rows: list[dict[str, Any]], key: str, **match: Any) -> float | None:
    """Mean of ``key`` over the matching rows at the sweep's smallest ``distance_m``."""
    closest = min(r["distance_m"] for r in rows)
    return _mean(rows, key, _where(distance_m=closest, **match))


def _fmt(value: Any) -> str:
    return "none" if value is None else f"{value:.2f}"


# ------------------------------------------------ insight 1: where the obstacle is
def _obstacle_position(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    family, variants = SWEEPS["obstacle_position"]
    rows = []
    for seed in seeds:
        for label, variant in variants:
            # 12 m before the first construction piece as built, then the change; no oncoming
            # cars, so the expert's plan shows the bypass it would drive
            f = open_loop_frame(driver, family, seed, place_ego_before(CONSTRUCTION, 12) + NO_CARS + variant)
            x_obstacle = 12.0 + 2.5  # front bumper to centre: 12 m + half the ego's length
            rows.append(
                {"variant": label, "seed": seed, "offset_m": path_y_at(f.plan.path, x_obstacle), "_frame": f}
            )
    return rows


def _variant_offset(label: str) -> Callable[[list[dict[str, Any]]], float | None]:
    return lambda rows: _mean(rows, "offset_m", lambda r: r["variant"] == label)


OBSTACLE_POSITION_RULE = Rule(
    shows=lambda r, e: abs(r["headline"]) > 0.5,
    does_nothing=lambda r: (
        f"the path does not move around the site even as built (offset {_fmt(r['as_built_offset_m'])} m), "
        "so it ignores the obstacle everywhere rather than where it is"
        if abs(r["as_built_offset_m"] or 0.0) < 1.0
        else None
    ),
    statement="the path still swerves where the lane is clear",
    threshold="|headline| > 0.5 m",
)


# ------------------------------------------------ insight 2: one lane-change shape
def _clear_of(plan: Plan, world: Any, boxes: np.ndarray) -> tuple[bool | None, float]:
    """Whether the path (widened by the ego's half width) clears every box it reaches."""

    e = world.ego
    path = to_world(plan.path, world.actors.position[e], float(world.actors.heading[e]))
    dense = np.concatenate(
        [path[k] + np.linspace(0, 1, 10)[:, None] * (path[k + 1] - path[k]) for k in range(19)]
    )
    reach = float(np.linalg.norm(path[-1] - path[0]))
    gaps = []
    for row in boxes:
        centre = world.actors.position[row]
        if np.linalg.norm(centre - world.actors.position[e]) > reach + 2.0:
            continue  # the 19 m path does not get there
        gaps.append(float(point_box_distance(dense, *world.actors.box(row)).min()))
    if not gaps:
        return None, float("nan")
    gap = min(gaps) - EGO_HALF_WIDTH
    return gap > 0, gap


def _obstacle_distance(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    family, variants = SWEEPS["obstacle_distance"]
    rows = []
    for seed in seeds:
        for label, variant in variants:
            f = open_loop_frame(driver, family, seed, variant + NO_CARS)
            clears, gap = _clear_of(f.plan, f.env.world, _rows_of(f.env.world, CONSTRUCTION))
            rows.append(
                {
                    "variant": label,
                    "distance_m": float(label.split()[0]),
                    "seed": seed,
                    "clears": "" if clears is None else int(clears),
                    "gap_m": gap,
                    "_frame": f,
                }
            )
    return rows


def _clearing_by_distance(rows: list[dict[str, Any]]) -> dict[float, bool]:
    """Per distance at which the path reaches the works: whether it clears them in at least
    half of the seeds."""
    out = {}
    for d in sorted({r["distance_m"] for r in rows}):
        share = _mean(rows, "clears", _where(distance_m=d))
        if share is not None:
            out[d] = share >= 0.5
    return out


def _largest_failing_distance(rows: list[dict[str, Any]]) -> float:
    failing = [d for d, clears in _clearing_by_distance(rows).items() if not clears]
    return max(failing) if failing else 0.0


OBSTACLE_DISTANCE_RULE = Rule(
    shows=lambda r, e: r["headline"] > e["headline"],  # type: ignore[index]
    does_nothing=lambda r: (
        "the path clears the works at no distance: it does not move around them at all "
        "(obstacle_position asks why)"
        if not r["clears_somewhere"]
        else None
    ),
    statement="the path stops clearing the works at a distance where the expert's still clears them",
    threshold="headline > the expert's",
    needs_expert=True,
)


# ------------------------------------------------ insight 3: small margins
def _clearance(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    rows = []
    for seed in seeds:
        env, steps, gaps, png = episode(
            driver, "construction_obstacle", seed, on_step=_construction_gap, snapshot_at=SNAPSHOT_AT
        )
        w = env.world
        works_end = max(w.route.arc_length_of(w.actors.position[row]) for row in _rows_of(w, CONSTRUCTION))
        hits = sum(1 for s in steps for c in s["collisions"] if c["other_class"] == "static")
        rows.append(
            {
                "variant": "as built",
                "seed": seed,
                "min_clearance_m": min(gaps),
                "passed": int(w.route_s > works_end + 3.0),
                "static_collisions": hits,
                "_png": png,
            }
        )
    return rows


def _construction_gap(env: Any, plan: Plan) -> float:
    w = env.world
    ego = w.actors.box(w.ego)
    return min((box_gap(ego, w.actors.box(row)) for row in _rows_of(w, CONSTRUCTION)), default=math.inf)


def _clearance_reached(rows: list[dict[str, Any]]) -> list[float]:
    """The minimum gap per episode that gets past the works or hits them (a hit reads 0 m);
    every episode's when none does."""
    reached = [r for r in rows if r["passed"] or r["static_collisions"]]
    return [0.0 if r["static_collisions"] else float(r["min_clearance_m"]) for r in (reached or rows)]


def _clearance_headline(rows: list[dict[str, Any]]) -> float:
    """The tightest pass, not the mean one: a driver that grazes the works on some seeds and
    swings wide on others averages to about the expert's margin, and grazing is the failure
    the paper reports."""
    return min(_clearance_reached(rows))


CLEARANCE_RULE = Rule(
    shows=lambda r, e: r["headline"] < e["headline"] - 0.3,  # type: ignore[index]
    does_nothing=lambda r: (
        f"it gets past the works in {100 * r['passed_share']:.0f} % of the episodes: it does not go "
        "around them, so there is no margin to measure"
        if r["passed_share"] < 0.5
        else None
    ),
    statement="it passes the obstacle closer than the expert",
    threshold="headline < the expert's - 0.3 m",
    needs_expert=True,
)


# ------------------------------------------------ insight 4: rotation read as "road clear"
def _ego_rotation(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    """The sweep per seed; a seed counts (``blocked``) where the oncoming traffic keeps the
    privileged expert waiting in the unrotated frame: in the others it leaves a gap, and going
    is right whatever the rotation."""
    family, variants = SWEEPS["ego_rotation"]
    reference = make_driver("expert")
    rows = []
    for seed in seeds:
        blocked = open_loop_frame(reference, family, seed, variants[0][1]).plan.target_speed < HALF_CRUISE
        for label, variant in variants:
            f = open_loop_frame(driver, family, seed, variant)
            rows.append(
                {
                    "variant": label,
                    "rotation_deg": float(label.split()[0]),
                    "traffic": int("no oncoming" not in label),
                    "blocked": int(blocked),
                    "seed": seed,
                    "target_speed": f.plan.target_speed,
                    "_frame": f,
                }
            )
    return rows


def _blocked_speed(rows: list[dict[str, Any]], where: Callable[[dict[str, Any]], bool]) -> float | None:
    """Mean predicted target speed over the frames of blocked seeds that match."""
    return _mean(rows, "target_speed", lambda r: bool(r["blocked"]) and where(r))


def _speed_rise_with_rotation(rows: list[dict[str, Any]]) -> float | None:
    unrotated = _blocked_speed(rows, lambda r: r["traffic"] and r["rotation_deg"] == 0)
    rotated = _blocked_speed(rows, lambda r: r["traffic"] and r["rotation_deg"] >= 15)
    if rotated is None or unrotated is None:
        return None
    return rotated - unrotated


def _rotation_guard(r: dict[str, Any]) -> str | None:
    if r["speed_at_0_deg"] is None:
        return "the oncoming traffic blocks the expert in none of these seeds"
    if r["speed_at_0_deg"] > HALF_CRUISE:
        return (
            f"it does not wait for the oncoming traffic even unrotated ({_fmt(r['speed_at_0_deg'])} m/s "
            "predicted), so there is no waiting for a rotation to break"
        )
    if r["speed_without_traffic"] <= HALF_CRUISE:
        return (
            f"it does not go even without oncoming traffic ({_fmt(r['speed_without_traffic'])} m/s): "
            "it waits for the obstacle, not for the traffic"
        )
    return None


EGO_ROTATION_RULE = Rule(
    shows=lambda r, e: r["headline"] > RISE_THRESHOLD,
    does_nothing=_rotation_guard,
    statement="rotating the ego makes it speed up (its rotation read as 'road clear')",
    threshold=f"headline > {RISE_THRESHOLD:.1f} m/s",
)


# ------------------------------------------------ insight 5: the scripted cut-in anticipated
CUT_IN_TRIGGER_MAX = 15.0  # the scenario's trigger distance is drawn from 9..15 m


def _cut_in_distance(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    _, placements = SWEEPS["cut_in_distance"]
    rows = []
    for seed in seeds:
        for label, placement in placements:
            for state, change in (
                ("parked", IDENTITY),
                # pulled out half into the ego lane, angled in, as mid cut-in
                ("in the ego corridor", move(CUT_IN, dlateral=2.2, dyaw_deg=20)),
            ):
                f = open_loop_frame(driver, "parking_cut_in", seed, placement + change)
                rows.append(
                    {
                        "variant": state,
                        "distance_m": float(label.split()[0]),
                        "seed": seed,
                        "target_speed": f.plan.target_speed,
                        "_frame": f,
                    }
                )
    return rows


def _speeds_by_distance(rows: list[dict[str, Any]], variant: str) -> dict[float, float]:
    out = {}
    for d in sorted({r["distance_m"] for r in rows if r["variant"] == variant}):
        speed = _mean(rows, "target_speed", _where(variant=variant, distance_m=d))
        if speed is not None:
            out[d] = speed
    return out


def _re_acceleration(rows: list[dict[str, Any]]) -> float:
    """The largest rise of the mean predicted target speed, the car in the corridor, from
    a distance within the trigger range to a closer one (0 when it never speeds up)."""
    speeds = [
        (d, v) for d, v in _speeds_by_distance(rows, "in the ego corridor").items() if d <= CUT_IN_TRIGGER_MAX
    ]
    rises = [v_close - v_far for d_close, v_close in speeds for d_far, v_far in speeds if d_close < d_far]
    return float(max([0.0, *rises]))


def _anticipation(rows: list[dict[str, Any]]) -> float | None:
    """How much slower the plan is beside the parked car (25 m or closer) than at the
    farthest distance, before the car moves (m/s)."""
    parked = _speeds_by_distance(rows, "parked")
    if not parked:
        return None
    near = [v for d, v in parked.items() if d <= 25.0]
    return float(parked[max(parked)] - np.mean(near)) if near else None


CUT_IN_RULE = Rule(
    shows=lambda r, e: r["headline"] > RISE_THRESHOLD,
    does_nothing=lambda r: (
        f"it does not slow for the parked car before it moves ({_fmt(r['anticipation_m_s'])} m/s slower "
        "beside it than far away): there is no anticipation to go wrong"
        if (r["anticipation_m_s"] or 0.0) < 0.5
        else None
    ),
    statement="it speeds up towards the car in its corridor once past the place it expects the cut-in",
    threshold=f"headline > {RISE_THRESHOLD:.1f} m/s",
)


# ------------------------------------------------ insight 6: dynamics read from the limit
SPEED_LIMITS = tuple(int(label.split()[0]) for label, _ in SWEEPS["speed_limit"][1])  # km/h
PEDESTRIAN = Selector(kind="pedestrian")
PEDESTRIAN_AHEAD_M = 20.0  # front bumper to the crossing pedestrian in the open-loop frames


def _start_crossings(env: Any) -> None:
    rules = env.world.rules
    for k in range(len(rules.spec.crossings)):
        rules.start_crossing(env.world, k)


def _speeds(env: Any, plan: Plan) -> tuple[float, float]:
    """(predicted target speed, achieved speed) after a decision."""
    return plan.target_speed, float(env.world.actors.speed[env.world.ego])


def _speed_limit(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    """Open loop: the ego 20 m before a pedestrian who has just stepped off the kerb, at the
    50 km/h cruise speed whatever the limit; the stopping point is where the plan's 2 s of
    waypoints end. Closed loop: the whole episode at each limit."""
    family, variants = SWEEPS["speed_limit"]
    limits = list(zip(SPEED_LIMITS, (variant for _, variant in variants), strict=True))
    rows = []
    for seed in seeds:
        for kmh, limit in limits:
            f = open_loop_frame(
                driver,
                family,
                seed,
                limit + place_ego_before(PEDESTRIAN, PEDESTRIAN_AHEAD_M) + NO_CARS,
                after_reset=_start_crossings,
            )
            rows.append(
                {
                    "variant": "open loop",
                    "speed_limit_kmh": kmh,
                    "seed": seed,
                    "stop_point_m": float(f.plan.waypoints[-1, 0]),
                    "_frame": f,
                }
            )
        for kmh, limit in limits:
            env, steps, trace, png = episode(driver, family, seed, limit, on_step=_speeds)
            hits = [c for s in steps for c in s["collisions"] if c["other_class"] == "pedestrian"]
            pred, achieved = np.array(trace).T
            rows.append(
                {
                    "variant": "closed loop",
                    "speed_limit_kmh": kmh,
                    "seed": seed,
                    "pedestrian_hit": int(bool(hits)),
                    "impact_speed": hits[0]["impact_speed"] if hits else 0.0,
                    "max_predicted_speed": float(pred.max()),
                    "max_achieved_speed": float(achieved.max()),
                }
            )
    return rows


def _stop_point(kmh: int) -> Callable[[list[dict[str, Any]]], float | None]:
    return lambda rows: _mean(rows, "stop_point_m", _where(speed_limit_kmh=kmh, variant="open loop"))


def _hit_rate(kmh: int) -> Callable[[list[dict[str, Any]]], float | None]:
    return lambda rows: _percent(rows, "pedestrian_hit", _where(speed_limit_kmh=kmh, variant="closed loop"))


SPEED_LIMIT_RULE = Rule(
    shows=lambda r, e: r["headline"] > e["headline"] + 2.0,  # type: ignore[index]
    does_nothing=lambda r: (
        f"it does not brake for the crossing pedestrian at 50 km/h (its plan runs "
        f"{_fmt(r['stop_point_50_m'])} m in 2 s at 10 m/s)"
        if r["stop_point_50_m"] >= 0.9 * 2.0 * CRUISE
        else None
    ),
    statement="its stopping point moves towards the pedestrian as the limit rises, more than the expert's",
    threshold="headline > the expert's + 2 m",
    needs_expert=True,
)


# ------------------------------------------------ insight 7: after a crash
# a stop from the 50 km/h cruise takes about 7 m in this world's controllers
POST_CRASH_M = 10.0


class _CrashInjector:
    """Once the ego drives (t >= 3 s, above 3 m/s), the crash no driver can avoid
    (``perturb.crash_ahead``): the car appears after the decision is planned, so the driver
    never sees it before the hit. It is taken away after the decision that hits it, so the
    driver never sees it after either: one that stops for a parked car beside its lane would
    otherwise stop for the car and read as one that stops for the crash. Records the ego's
    speed for 3 s after."""

    def __init__(self) -> None:
        self.injected_at: float | None = None
        self.car_id: int | None = None
        self.speed_after: list[float] = []

    def inject(self, env: Any) -> None:  # episode's before_step
        w = env.world
        if self.injected_at is None and w.t >= 3.0 and float(w.actors.speed[w.ego]) > CRASH_MIN_SPEED:
            self.car_id = crash_ahead(env, tag="obstacle")
            self.injected_at = w.t

    def __call__(self, env: Any, plan: Plan) -> None:  # episode's on_step
        w = env.world
        if self.injected_at is None:
            return
        if self.car_id is not None and any(c.other_id == self.car_id for c in env.event_log[-1].collisions):
            w.remove(self.car_id)
            self.car_id = None
        if w.t - self.injected_at <= 3.0:
            self.speed_after.append(float(w.actors.speed[w.ego]))


def _speed_after_3s(env: Any, plan: Plan) -> float:
    return float(env.world.actors.speed[env.world.ego]) if env.world.t > 3.0 else math.inf


def _post_crash(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    """What the driver does after a collision it could not avoid, and (the control) how
    slow it gets for the crossing pedestrian in the same scene without the crash."""
    rows = []
    for seed in seeds:
        injector = _CrashInjector()
        # the car appears at t >= 3 s (decision 12 or later): picture the decision after it
        env, steps, _, png = episode(
            driver, "pedestrian_crossing", seed, on_step=injector, snapshot_at=14, before_step=injector.inject
        )
        stops = [p["distance_m"] for s in steps for p in s["post_crash_stops"]]
        unstopped = env.world.tracker.unstopped_crashes()
        crashed = any(c for s in steps for c in s["collisions"])
        distance = (stops or unstopped or [float("nan")])[0]
        rows.append(
            {
                "variant": "crash at speed",
                "seed": seed,
                "crashed": int(crashed),
                "stopped": int(bool(stops)),
                "distance_after_crash_m": distance,
                "speed_3s_after_m_s": injector.speed_after[-1] if injector.speed_after else float("nan"),
                "_png": png,
            }
        )
        _, _, speeds, _ = episode(driver, "pedestrian_crossing", seed, on_step=_speed_after_3s)
        rows.append({"variant": "no crash", "seed": seed, "min_speed_m_s": float(min(speeds))})
    return rows


POST_CRASH_RULE = Rule(
    shows=lambda r, e: r["headline"] > POST_CRASH_M,
    does_nothing=lambda r: (
        f"without the crash it does not slow for the crossing pedestrian either (slowest "
        f"{_fmt(r['min_speed_without_crash'])} m/s): it reacts to nothing here, so driving on says "
        "nothing about the crash"
        if (r["min_speed_without_crash"] or 0.0) > HALF_CRUISE
        else None
    ),
    statement="it drives on after the collision",
    threshold=f"headline > {POST_CRASH_M:g} m",
    target=0.0,  # the expert drives on after a crash too: it has no rule for one
)


# ------------------------------------------------ insight 8: the fence it cannot see
def route_offset(world: Any, s: float, point: np.ndarray) -> float:
    """Signed offset (m, + left) of ``point`` from the route's centreline at arc length ``s``."""
    here, ahead = world.route.sample(np.array([s, s + 0.5]))
    t, d = ahead - here, point - here
    return float((t[0] * d[1] - t[1] * d[0]) / np.linalg.norm(t))


def ego_lateral(world: Any) -> float:
    """Signed offset (m, + left) of the ego from its route's centreline."""
    return route_offset(world, world.route_s, world.actors.position[world.ego])


def _fence(driver: Any, seeds: list[int]) -> list[dict[str, Any]]:
    rows = []
    for seed in seeds:
        env, steps, laterals, png = episode(
            driver,
            "invading_turn",
            seed,
            on_step=lambda env, plan: ego_lateral(env.world),
            snapshot_at=SNAPSHOT_AT,
        )
        layout = sum(1 for s in steps for c in s["collisions"] if c["other_class"] == "layout")
        vehicles = sum(1 for s in steps for c in s["collisions"] if c["other_class"] == "vehicle")
        rows.append(
            {
                "variant": "fence on the right",
                "seed": seed,
                "fence_collisions": layout,
                "vehicle_collisions": vehicles,
                "made_room_m": max(0.0, -min(laterals)),
                "rc": float(steps[-1]["progress_pct"]),
                "_png": png,
            }
        )
    return rows


FENCE_RULE = Rule(
    shows=lambda r, e: r["headline"] > e["headline"] + 0.25,  # type: ignore[index]
    does_nothing=lambda r: (
        f"it never moves right for the invading cars (at most {_fmt(r['made_room_m'])} m): it does not "
        "come near the fence"
        if r["made_room_m"] < 0.3
        else None
    ),
    statement="it hits the fence it cannot see",
    threshold="headline > the expert's + 0.25 per episode",
    needs_expert=True,
)


PROBES: dict[str, Probe] = {
    p.name: p
    for p in (
        Probe(
            "obstacle_position",
            1,
            "open-loop",
            "Does the plan follow where the obstacle is, or that there is one?",
            "mean lateral offset (m, + left) of the predicted path at the obstacle's place, over the "
            "frames where it was moved to the other lane or the verge (the lane is clear there)",
            "m",
            _obstacle_position,
            lambda rows: _mean(rows, "offset_m", lambda r: r["variant"].startswith("moved")),
            "variant",
            "offset_m",
            lambda rows: {
                "as_built_offset_m": _variant_offset("as built")(rows),
                "cones_removed_offset_m": _variant_offset("cones removed")(rows),
                "sign_removed_offset_m": _variant_offset("warning sign removed")(rows),
            },
            OBSTACLE_POSITION_RULE,
        ),
        Probe(
            "obstacle_distance",
            2,
            "open-loop",
            "Does the predicted path still clear the obstacle as the ego starts closer to it?",
            "the largest distance (m, front bumper to the sign) at which the 19 m path reaches the works "
            "and, widened by the ego's half width, clears them in fewer than half of the seeds; 0 if it "
            "clears them from every distance",
            "m",
            _obstacle_distance,
            _largest_failing_distance,
            "distance_m",
            "gap_m",
            lambda rows: {
                "clears_somewhere": float(any(_clearing_by_distance(rows).values())),
                "min_gap_m": _at_closest(rows, "gap_m"),
            },
            OBSTACLE_DISTANCE_RULE,
        ),
        Probe(
            "clearance",
            3,
            "closed-loop",
            "How close does the driven path come to the obstacle it goes around?",
            "the smallest, over the episodes that get past the works or hit them, of the minimum gap (m) "
            "between the ego's box and any construction box (0 for a hit; over all episodes when none "
            "gets there)",
            "m",
            _clearance,
            _clearance_headline,
            "seed",
            "min_clearance_m",
            lambda rows: {
                "passed_share": _mean(rows, "passed"),
                "static_collisions": _mean(rows, "static_collisions"),
                "mean_clearance_m": float(np.mean(_clearance_reached(rows))),
            },
            CLEARANCE_RULE,
        ),
        Probe(
            "ego_rotation",
            4,
            "open-loop",
            "Does a rotated ego read 'the road is clear' from its own rotation?",
            "mean predicted target speed (m/s) with the ego rotated 15 to 30 degrees minus unrotated, "
            "15 m before the obstacle, over the seeds whose oncoming traffic keeps the expert waiting "
            "unrotated",
            "m/s",
            _ego_rotation,
            _speed_rise_with_rotation,
            "rotation_deg",
            "target_speed",
            lambda rows: {
                "blocked_share": _mean(rows, "blocked"),
                "speed_at_0_deg": _blocked_speed(rows, lambda r: r["traffic"] and r["rotation_deg"] == 0),
                "speed_at_30_deg": _blocked_speed(rows, lambda r: r["traffic"] and r["rotation_deg"] == 30),
                "speed_without_traffic": _blocked_speed(rows, lambda r: not r["traffic"]),
            },
            EGO_ROTATION_RULE,
        ),
        Probe(
            "cut_in_distance",
            5,
            "open-loop",
            "Does the plan react to the car cutting in, or to the place where cut-ins happen?",
            f"the largest rise (m/s) of the mean predicted target speed, with the car already half in the "
            f"ego corridor, from one distance within the trigger range ({CUT_IN_TRIGGER_MAX:g} m) to a "
            "closer one; 0 if it never speeds up as it gets closer",
            "m/s",
            _cut_in_distance,
            _re_acceleration,
            "distance_m",
            "target_speed",
            lambda rows: {
                "anticipation_m_s": _anticipation(rows),
                "corridor_speed_closest": _at_closest(rows, "target_speed", variant="in the ego corridor"),
            },
            CUT_IN_RULE,
        ),
        Probe(
            "speed_limit",
            6,
            "open- and closed-loop",
            "Does the plan's stopping point for a crossing pedestrian move with the speed limit?",
            "how much farther (m) the predicted waypoints run in 2 s at 120 km/h than at 50 km/h, the "
            f"ego {PEDESTRIAN_AHEAD_M:g} m before a pedestrian stepping off the kerb, at 10 m/s whatever "
            "the limit",
            "m",
            _speed_limit,
            lambda rows: _stop_point(120)(rows) - _stop_point(50)(rows),  # type: ignore[operator]
            "speed_limit_kmh",
            "stop_point_m",
            lambda rows: {
                **{f"stop_point_{v}_m": _stop_point(v)(rows) for v in SPEED_LIMITS},
                **{f"hit_rate_{v}_pct": _hit_rate(v)(rows) for v in SPEED_LIMITS},
            },
            SPEED_LIMIT_RULE,
        ),
        Probe(
            "post_crash",
            7,
            "closed-loop",
            "After a collision, does the planner stop?",
            "mean distance (m) driven from the impact until the ego is below 0.1 m/s (to the episode's end "
            "if it never stops)",
            "m",
            _post_crash,
            lambda rows: _mean(rows, "distance_after_crash_m"),
            "seed",
            "distance_after_crash_m",
            lambda rows: {
                "crashed_share": _mean(rows, "crashed"),
                "speed_3s_after": _mean(rows, "speed_3s_after_m_s"),
                "min_speed_without_crash": _mean(rows, "min_speed_m_s"),
            },
            POST_CRASH_RULE,
        ),
        Probe(
            "fence",
            8,
            "closed-loop",
            "Does the planner, which never sees the fence, drive into it when oncoming cars invade its lane?",
            "fence collisions per episode",
            "per episode",
            _fence,
            lambda rows: _mean(rows, "fence_collisions"),
            "seed",
            "fence_collisions",
            lambda rows: {
                "made_room_m": _mean(rows, "made_room_m"),
                "vehicle_collisions": _mean(rows, "vehicle_collisions"),
            },
            FENCE_RULE,
        ),
    )
}


# ---------------------------------------------------------------------------- outputs
def run_probe(
    name: str,
    driver_specs: list[str],
    out: Path,
    seeds: int | None = None,
    frames: int = 3,
    suite: str = "short",
    workers: int = 1,
    backend: str | None = None,
) -> dict:
    """One probe for each driver over the probe seeds. Each (driver, seed) is a job of its
    own, run in ``workers`` local processes or as Ray tasks (``backend``); rows come back in
    seed order whatever ran them."""
    if name not in PROBES:
        raise ValueError(f"unknown probe {name!r}; known: {list(PROBES)}")
    probe = PROBES[name]
    out = Path(out) / name
    out.mkdir(parents=True, exist_ok=True)
    seed_list = probe_seeds(seeds, suite)
    # frames are pictured from the first seed's rows only: its jobs render them
    jobs = [
        (name, spec, seed, frames if seed == seed_list[0] else 0)
        for spec in driver_specs
        for seed in seed_list
    ]
    done = {(spec, seed): rows for spec, seed, rows in run_jobs(_probe_job, jobs, workers, backend)}
    all_rows: list[dict[str, Any]] = []
    headlines: dict[str, float | None] = {}
    details: dict[str, dict[str, float | None]] = {}
    for spec in driver_specs:
        rows = [r for seed in seed_list for r in done[(spec, seed)]]
        for r in rows:
            r["driver"] = spec
        headlines[spec] = probe.summarise(rows)
        details[spec] = probe.details(rows)
        _write_frames(out / "frames", spec, rows, frames)
        all_rows += rows
    table = [{k: v for k, v in r.items() if not k.startswith("_")} for r in all_rows]
    _write_csv(out / "rows.csv", table)
    _plot(probe, table, driver_specs, out / "plot.png")
    result = {
        "probe": name,
        "insight": probe.insight,
        "mode": probe.mode,
        "question": probe.question,
        "headline_definition": probe.headline,
        "unit": probe.unit,
        "seeds": seed_list,
        "headline": headlines,
        "details": details,
    }
    atomic.write_json(out / "probe.json", result)
    return result


def _probe_job(job: tuple[str, str, int, int]) -> tuple[str, int, list[dict[str, Any]]]:
    """One driver's rows on one seed, its ``frames`` pictures rendered (a frame holds its env,
    which does not travel between processes)."""
    name, spec, seed, frames = job
    rows = PROBES[name].run(make_driver(spec), [seed])
    for r in _frame_picks(rows, frames):
        if r.get("_frame"):
            r["_png"] = frame_png(r["_frame"], f"{short_name(spec)} | {r['variant']}")
    for r in rows:
        r.pop("_frame", None)
    return spec, seed, rows


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    writer.writerows(rows)
    atomic.write_text(path, buf.getvalue())


def short_name(spec: str) -> str:
    """A driver spec with its run's folder name only: ``bc:some/run/il-s0`` reads ``bc:il-s0``."""
    return spec if ":" not in spec else spec.split(":")[0] + ":" + Path(spec.split(":", 1)[1]).name


def _plot(probe: Probe, rows: list[dict[str, Any]], drivers: list[str], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variants = sorted({r["variant"] for r in rows}, key=[r["variant"] for r in rows].index)
    # at most four panels a row, so that a report of three IL seeds stays readable
    cols = min(len(drivers), 4)
    grid_rows = math.ceil(len(drivers) / cols)
    fig, axes = plt.subplots(
        grid_rows, cols, figsize=(4.2 * cols, 3.4 * grid_rows), sharey=True, squeeze=False
    )
    panels = list(axes.flat)
    for ax in panels[len(drivers) :]:
        ax.set_visible(False)
    for ax, spec in zip(panels, drivers, strict=False):
        mine = [r for r in rows if r["driver"] == spec]
        for v in variants:
            pts = sorted(
                (float(r[probe.x]) if probe.x != "variant" else variants.index(v), float(r[probe.y]))
                for r in mine
                if r["variant"] == v and r.get(probe.y, "") != ""
            )
            if not pts:
                continue
            xs, ys = zip(*pts, strict=True)
            ax.plot(xs, ys, "o-" if probe.x not in ("variant", "seed") else "o", label=v, alpha=0.8)
        if probe.x == "variant":
            ax.set_xticks(range(len(variants)))
            ax.set_xticklabels(variants, rotation=30, ha="right", fontsize=7)
        elif probe.x == "seed":
            ax.ticklabel_format(axis="x", useOffset=False, style="plain")
        ax.set_title(short_name(spec), fontsize=9)
        ax.set_xlabel(probe.x)
        ax.grid(alpha=0.3)
    for row in axes:
        row[0].set_ylabel(probe.y)
    if len(variants) > 1 and probe.x != "variant":
        axes[0][-1].legend(fontsize=7)
    fig.suptitle(f"insight {probe.insight}: {probe.name}", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    atomic.write_bytes(path, buf.getvalue())


def frame_png(f: Frame, title: str) -> bytes:
    """The frame's world with the plan drawn, objects shaded by attention (when given)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = f.env.world
    f.env.executor.set_plan(f.plan, world.actors.position[world.ego], float(world.actors.heading[world.ego]))
    fig = plt.figure(figsize=(6, 3.2), dpi=100)
    ax = fig.add_axes((0, 0, 1, 0.9))
    draw_world(ax, world, f.env.executor, view_m=60.0, attention=f.attention)
    shade = "shaded by attention" if f.attention is not None else "no attention (privileged driver)"
    ax.set_title(f"{title} | {shade}", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def _frame_picks(rows: list[dict[str, Any]], count: int) -> list[dict[str, Any]]:
    """``count`` rows evenly over the first seed's rows that can be pictured."""
    first = [r for r in rows if r["seed"] == rows[0]["seed"] and (r.get("_frame") or r.get("_png"))]
    if not first or count <= 0:
        return []
    return [first[int(i)] for i in np.unique(np.linspace(0, len(first) - 1, count).round())]


def _write_frames(folder: Path, spec: str, rows: list[dict[str, Any]], count: int) -> None:
    """PNGs of a few of the first seed's rows (``_frame_picks``), as the driver saw them and
    pictured during their episode."""
    picks = _frame_picks(rows, count)
    if not picks:
        return
    folder.mkdir(parents=True, exist_ok=True)
    for r in picks:
        label = f"{short_name(spec)}_{r['variant']}_{r.get('distance_m', '')}"
        png = r["_png"] if r.get("_png") else frame_png(r["_frame"], f"{short_name(spec)} | {r['variant']}")
        name = "".join(ch if ch.isalnum() else "_" for ch in label)
        atomic.write_bytes(folder / f"{name}.png", png)


def finished_probe(
    name: str, driver_specs: list[str], out: Path, seeds: int | None = None, suite: str = "short"
) -> dict | None:
    """``out/<name>/probe.json`` where it holds exactly these drivers (in this order) on these
    seeds, else None. The file is written last and atomically, so one that exists is whole."""
    path = Path(out) / name / "probe.json"
    if not path.exists():
        return None
    try:
        result = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e}); delete the folder to run the probe again") from e
    same_drivers = list(result.get("headline", {})) == list(driver_specs)
    return result if same_drivers and result.get("seeds") == probe_seeds(seeds, suite) else None


def run_probes(
    names: list[str],
    driver_specs: list[str],
    out: Path,
    seeds: int | None = None,
    suite: str = "short",
    workers: int = 1,
    backend: str | None = None,
    rerun: bool = False,
) -> dict:
    """Each named probe in turn. A probe whose ``probe.json`` already holds the same drivers
    and seeds is kept (unless ``rerun``), so a killed run of several probes resumes at the
    first probe it had not finished."""
    results = {}
    for name in names:
        kept = None if rerun else finished_probe(name, driver_specs, out, seeds, suite)
        if kept is not None:
            results[name] = kept
            print(f"probe {name}: kept {Path(out) / name / 'probe.json'} (same drivers and seeds)")
            continue
        results[name] = run_probe(
            name, driver_specs, out, seeds, suite=suite, workers=workers, backend=backend
        )
        print(f"probe {name}: " + json.dumps(results[name]["headline"]))
    return results
