"""The per-route score of an episode's events, with CARLA Leaderboard 2.0's formulas.

It sits with the events because training (rewards, data filtering) and evaluation both
need it; ``eval/metrics.py`` aggregates routes into suite figures.

Per route (FACTS.md):

- RC: route completion in percent (``progress_pct`` when the episode ended);
- IS: the product of penalty factors, one per counted infraction: collision with a
  pedestrian 0.5, a vehicle (emergency vehicles included) 0.6, a static or layout object
  0.65; red light 0.7; stop sign 0.8; scenario timeout 0.7; failure to yield 0.7; the
  outside-route-lanes factor ``1 - pct/100``; and per minimum-speed checkpoint below 100 %
  (``envs/events.py``) ``1 - 0.3 (1 - pct/100)`` (``min_speed_factor``);
- DS = RC x IS;
- NDS (TF++): with ``d`` = driven route km (RC/100 x route length), ``RC x prod_j
  (0.2 p_j)^(n_j / d) x outside-lanes factor x min-speed factor``, so a constant infraction
  rate per km does not sink long routes. On a 200 m route one infraction already makes the
  exponent 5, so NDS there is close to RC on clean routes and close to 0 otherwise;
- success: the route completed with no infraction that Bench2Drive counts, i.e. IS = 1
  leaving out the min-speed factor (Bench2Drive has no minimum-speed test);
- collisions while the ego stands (below 0.1 m/s) are kept apart
  (``standing_collisions``) and carry no penalty;
- ``post_crash_m`` (ours): per counted collision, the distance from the impact to the first
  moment the ego is below 0.1 m/s, or to the end of the episode if it never stopped;
- ``into_standing_vehicles`` (ours): the counted collisions whose other actor is a vehicle
  (emergency vehicles included) that stood (below 0.1 m/s) before the contact: a parked car,
  a wreck, or a car that had stopped in a queue or for the ego. It tells running into a car
  that waits apart from being hit by one that drives, which DS does not.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import MISSING, asdict, dataclass, field, fields
from typing import Any

import numpy as np

from plantrl.envs.events import STANDING_SPEED, how_it_ended

COLLISION_FACTOR = {"pedestrian": 0.5, "vehicle": 0.6, "emergency": 0.6, "static": 0.65, "layout": 0.65}
RULE_FACTOR = {"red_lights": 0.7, "stop_signs": 0.8, "scenario_timeouts": 0.7, "failed_to_yield": 0.7}
COLLISION_CLASSES = ("vehicle", "pedestrian", "static")  # what collisions per km is reported by
NDS_SCALE = 0.2
MIN_SPEED_PENALTY = 0.7  # statistics_manager.py: PENALTY_PERC_DICT[MIN_SPEED_INFRACTION]
MIN_SPEED_END_FRACTION = 0.95  # MinimumSpeedRouteTest.terminate: the last checkpoint past this


def collision_class(other_class: str) -> str:
    """The reporting class of a collision: emergency vehicles are vehicles, layout is static."""
    return {"emergency": "vehicle", "layout": "static"}.get(other_class, other_class)


@dataclass
class RouteResult:
    scenario: str
    family: str
    seed: int
    route_length_m: float
    driven_m: float
    rc: float
    is_: float
    ds: float
    nds: float
    success: bool
    collisions: dict[str, int]  # by reporting class, counted (ego moving)
    standing_collisions: int
    red_lights: int
    stop_signs: int
    failed_to_yield: int
    scenario_timeouts: int
    outside_lanes_pct: float
    outside_lanes_m: float  # route progress made outside the route's lanes
    min_speed_pct: list[float]  # per scored checkpoint: ego speed as % of the traffic's
    min_speed_factor: float
    post_crash_m: list[float]
    ended_by: str
    sim_time_s: float
    # None: a route read from a routes.jsonl written without it
    into_standing_vehicles: int | None = None
    # the median of the ego's signed offset from its route's centreline over the episode's
    # decisions (m, left positive): the line it keeps; None where it was not recorded
    line_offset_m: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["is"] = d.pop("is_")
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RouteResult:
        d = dict(d)
        d["is_"] = d.pop("is")
        required = {f.name for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING}
        missing = sorted(required - set(d))
        if missing:
            raise ValueError(
                f"route {d.get('scenario')}/{d.get('seed')} was scored by another plantrl (no "
                f"{missing}); evaluate into a new folder"
            )
        return cls(**d)


def route_result(
    scenario: str,
    family: str,
    seed: int,
    steps: list[dict[str, Any]],
    unstopped_crash_m: list[float] | None = None,
    lateral_offsets: list[float] | None = None,
) -> RouteResult:
    """Score one episode from its per-decision ``info["events"]`` dicts.

    ``unstopped_crash_m``: for collisions after which the ego never stopped, the distance it
    drove from the impact to the end (``EventTracker.unstopped_crashes``).
    ``lateral_offsets``: the ego's signed offset from its route after each decision
    (``Route.lateral_offset``), whose median is ``line_offset_m``.
    """
    if not steps:
        raise ValueError(f"{scenario}/{seed}: an episode needs at least one step to be scored")
    last = steps[-1]
    length = float(last["route_length_m"])
    rc = float(min(max(last["progress_pct"], 0.0), 100.0))
    counted = [c for s in steps for c in s["collisions"] if not c["ego_standing"]]
    standing = sum(1 for s in steps for c in s["collisions"] if c["ego_standing"])
    counts: dict[str, int] = {}
    into_standing = 0
    by_factor: dict[float, int] = defaultdict(int)
    for c in counted:
        cls = collision_class(c["other_class"])
        counts[cls] = counts.get(cls, 0) + 1
        if cls == "vehicle" and c["other_speed"] < STANDING_SPEED:
            into_standing += 1
        by_factor[COLLISION_FACTOR.get(c["other_class"], 0.65)] += 1
    rules = {key: sum(len(s.get(key, [])) for s in steps) for key in RULE_FACTOR}
    for key, n in rules.items():
        if n:
            by_factor[RULE_FACTOR[key]] += n
    factors = sorted(by_factor.items())
    outside = float(last["outside_lanes_pct"])
    lane_factor = max(0.0, 1.0 - outside / 100.0)
    min_speed = min_speed_checkpoints(steps)
    speed_factor = min_speed_factor(min_speed)
    is_without_speed = float(np.prod([f**n for f, n in factors]) if factors else 1.0) * lane_factor
    is_ = is_without_speed * speed_factor
    infraction_free = is_without_speed >= 1.0 - 1e-12
    ds = rc * is_
    km = rc / 100.0 * length / 1000.0
    if km > 0:
        infractions = float(np.prod([(NDS_SCALE * f) ** (n / km) for f, n in factors])) if factors else 1.0
        nds = rc * infractions * lane_factor * speed_factor
    else:
        nds = 0.0
    post = [float(p["distance_m"]) for s in steps for p in s["post_crash_stops"]]
    post += [float(d) for d in (unstopped_crash_m or [])]
    ended = how_it_ended(last)
    return RouteResult(
        scenario=scenario,
        family=family,
        seed=seed,
        route_length_m=length,
        driven_m=float(sum(s["driven_m"] for s in steps)),
        rc=rc,
        is_=is_,
        ds=ds,
        nds=nds,
        success=bool(last["completed"] and infraction_free),
        collisions=counts,
        standing_collisions=standing,
        into_standing_vehicles=into_standing,
        outside_lanes_pct=outside,
        outside_lanes_m=float(last["outside_lanes_m"]),
        min_speed_pct=min_speed,
        min_speed_factor=speed_factor,
        post_crash_m=post,
        ended_by=ended,
        sim_time_s=float(last["t"]),
        red_lights=rules["red_lights"],
        stop_signs=rules["stop_signs"],
        failed_to_yield=rules["failed_to_yield"],
        scenario_timeouts=rules["scenario_timeouts"],
        line_offset_m=float(np.median(lateral_offsets)) if lateral_offsets else None,
    )


def min_speed_checkpoints(steps: list[dict[str, Any]]) -> list[float]:
    """The scored minimum-speed checkpoints of an episode: those closed on the way, and the
    open one if the route ended past 95 % of its length (``MinimumSpeedRouteTest``)."""
    closed = [float(p) for s in steps for p in s["min_speed_checkpoints"]]
    last = steps[-1]
    if last["progress_pct"] / 100.0 > MIN_SPEED_END_FRACTION:
        closed.append(float(last["min_speed_open_pct"]))
    return closed


def min_speed_factor(percentages: list[float]) -> float:
    """Leaderboard 2.0's penalty: ``1 - (1 - 0.7)(1 - pct/100)`` per checkpoint below 100 %."""
    return float(
        np.prod([1.0 - (1.0 - MIN_SPEED_PENALTY) * (1.0 - p / 100.0) for p in percentages if p < 100.0])
    )
