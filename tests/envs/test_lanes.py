"""LaneTable answers as highway-env's lanes do, for all lanes at once."""

from __future__ import annotations

import numpy as np

from plantrl.envs.lanes import LaneTable
from plantrl.envs.scenes import two_way_road


def test_local_coordinates_match_highway_env_lanes() -> None:
    net, _, _ = two_way_road([("straight", 50.0), ("arc", 40.0, np.pi / 3), ("arc", 30.0, -np.pi / 4)], 2)
    table = LaneTable.from_network(net)
    rng = np.random.default_rng(0)
    points = rng.uniform([-20, -60], [120, 120], size=(200, 2))
    s, r = table.local(points)
    for i, idx in enumerate(table.index):
        lane = net.get_lane(idx)
        for p in range(0, 200, 7):
            ref_s, ref_r = lane.local_coordinates(points[p])
            assert abs(s[p, i] - ref_s) < 1e-9 and abs(r[p, i] - ref_r) < 1e-9
        ss = np.linspace(0, lane.length, 5)
        pos = table.position(np.full(5, i), ss, np.full(5, 0.7))
        for k in range(5):
            assert np.allclose(pos[k], lane.position(ss[k], 0.7))
            assert np.isclose(table.heading_at(np.array([i]), np.array([ss[k]]))[0], lane.heading_at(ss[k]))


def test_closest_lane_matches_highway_env() -> None:
    net, _, _ = two_way_road([("straight", 60.0), ("arc", 50.0, np.pi / 2)], 2)
    table = LaneTable.from_network(net)
    rng = np.random.default_rng(1)
    points = rng.uniform([0, -20], [110, 70], size=(100, 2))
    headings = rng.uniform(-np.pi, np.pi, size=100)
    s, r = table.local(points)
    ours = table.closest(s, r, headings)
    for p in range(100):
        assert table.index[ours[p]] == net.get_closest_lane_index(points[p], headings[p])
