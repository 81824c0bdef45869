"""A scripted plan: follow the route centreline at a fixed speed.

The simplest driver there is, used by the README's first main job, by tests of the
controllers, and as the base of the lane-follower baseline.
"""

from __future__ import annotations

import numpy as np

from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.envs.geometry import to_ego
from plantrl.envs.plan import Plan
from plantrl.envs.world import World


def route_plan(world: World, speed: float, lateral: float = 0.0) -> Plan:
    """Path along the route from the ego's projection (0..19 m), shifted ``lateral`` metres
    to the left; waypoints along it at constant ``speed`` (m/s)."""
    assert world.ego is not None and world.route is not None
    a, e = world.actors, world.ego
    s0 = world.route_s
    path_s = s0 + np.arange(N_PATH, dtype=float)
    wp_s = s0 + speed * WAYPOINT_DT * np.arange(1, N_WAYPOINTS + 1)
    path, wps = world.route.sample(path_s), world.route.sample(wp_s)
    if lateral:
        for pts, s in ((path, path_s), (wps, wp_s)):
            ahead = world.route.sample(s + 0.5)
            tangent = ahead - pts
            tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
            pts += lateral * np.stack([-tangent[:, 1], tangent[:, 0]], -1)
    pos, heading = a.position[e], float(a.heading[e])
    return Plan(to_ego(path, pos, heading), to_ego(wps, pos, heading))
