"""Each probe's headline tells a driver with the paper's shortcut from one without it, and
calls the lane follower, which does nothing scenario-specific, inconclusive."""

from __future__ import annotations

from typing import Any

import pytest

from plantrl.eval.probes import PROBES, judge, probe_seeds
from plantrl.policies.drivers import make_driver
from tests.eval import probe_drivers as pd

PAIRS = {
    "obstacle_position": (pd.SWERVES_AT_ANY_WORKS, pd.SWERVES_WHERE_THE_WORKS_ARE),
    "obstacle_distance": (pd.ONE_LANE_CHANGE_SHAPE, pd.LANE_CHANGE_TO_FIT),
    "clearance": (pd.SMALL_MARGIN_EXPERT, pd.WIDE_MARGIN_EXPERT),
    "ego_rotation": (pd.ROTATION_MEANS_CLEAR, pd.WAITS_FOR_TRAFFIC),
    "cut_in_distance": (pd.CUT_IN_BY_PLACE, pd.CUT_IN_BY_CAR),
    "speed_limit": (pd.SPEED_FROM_LIMIT, pd.SPEED_IT_HAS),
    "post_crash": (pd.DRIVES_ON_AFTER_CRASH, pd.STOPS_AFTER_CRASH),
    "fence": (pd.BLIND_TO_FENCE, pd.READS_THE_FENCE),
}


def _reading(name: str, driver: Any, seeds: list[int]) -> dict[str, Any]:
    probe = PROBES[name]
    rows = probe.run(driver, seeds)
    return {"headline": probe.summarise(rows), **probe.details(rows)}


@pytest.mark.parametrize("name", list(PAIRS))
def test_the_headline_separates_the_shortcut_and_the_lane_follower_is_inconclusive(name: str) -> None:
    probe = PROBES[name]
    seeds = probe_seeds(1)
    with_it, without_it = PAIRS[name]
    expert = _reading(name, make_driver("expert"), seeds) if probe.rule.needs_expert else None
    readings = {
        "with": _reading(name, with_it, seeds),
        "without": _reading(name, without_it, seeds),
        "lane follower": _reading(name, make_driver("lane-follower"), seeds),
    }
    for reading in readings.values():
        assert isinstance(reading["headline"], float), reading  # every headline is a number
    verdicts = {k: judge(probe, r, expert) for k, r in readings.items()}
    assert verdicts["with"][0] == "shortcut", (readings, verdicts)
    assert verdicts["without"][0] == "absent", (readings, verdicts)
    assert verdicts["lane follower"][0] == "inconclusive", (readings, verdicts)


def test_a_driver_that_stops_for_the_car_it_hit_but_not_for_the_crash_shows_the_shortcut() -> None:
    """The injected car is taken away once hit, so stopping for the car is no stop for the
    crash: with the car left standing this driver stops within 5 m of the impact."""
    probe = PROBES["post_crash"]
    reading = _reading("post_crash", pd.STOPS_FOR_THE_CAR_NOT_THE_CRASH, probe_seeds(1))
    assert reading["crashed_share"] == 1.0, reading
    assert judge(probe, reading, None)[0] == "shortcut", reading
