"""The route's signed lateral offset: left of the direction of travel is positive."""

from __future__ import annotations

import numpy as np
import pytest

from plantrl.envs.lanes import LaneTable
from plantrl.envs.route import Route
from plantrl.envs.scenes import kmh, one_way_road, route_lanes


def _route(segments: list) -> Route:
    net, nodes = one_way_road(segments, 1, kmh(50))
    table = LaneTable.from_network(net)
    return Route.from_lanes(
        table, [table.position_of[lane] for lane in route_lanes(net, nodes[0], nodes[-1], 0)]
    )


def test_the_lateral_offset_is_signed_left_positive_on_straights_and_bends() -> None:
    route = _route([("straight", 100.0), ("arc", 40.0, np.pi / 2), ("straight", 100.0)])
    for s in (20.0, 130.0, 230.0):  # before, in and after the left bend
        centre = route.sample(np.array([s, s + 0.5]))
        heading = (centre[1] - centre[0]) / np.linalg.norm(centre[1] - centre[0])
        left = np.array([-heading[1], heading[0]])
        assert route.lateral_offset(centre[0] + 1.5 * left, s) == pytest.approx(1.5, abs=0.05)
        assert route.lateral_offset(centre[0] - 0.7 * left, s) == pytest.approx(-0.7, abs=0.05)
        assert abs(route.lateral_offset(centre[0], s)) < 0.05
