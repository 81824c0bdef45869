"""Checks that the suites leave room between naive and good drivers.

``construction_needs_wait``: in a ConstructionObstacle episode, would an ego that drives up
at the expert's cruise speed and swerves into the oncoming lane without waiting meet
oncoming traffic there? Traffic is simulated on its own (the ego stands at its start, in its
own lane, where oncoming cars pass it untouched); the hypothetical pass is timed from that.
"""

from __future__ import annotations

import numpy as np

from plantrl.envs.actors import Behaviour, Kind
from plantrl.envs.controllers import Control
from plantrl.envs.env import PlanTDrivingEnv

CRUISE = 0.72 * 50 / 3.6  # m/s: the expert's cruise on a 50 km/h road (FACTS.md)
SWERVE_BEFORE_M = 15.0  # the ego starts moving over this far before the warning sign
CLEAR_AFTER_M = 5.0  # and is back in lane this far past the last cone
MARGIN_M = 10.0  # closer than this, front to front, counts as meeting oncoming traffic


def construction_needs_wait(seed: int, scenario: str = "construction_obstacle") -> bool:
    env = PlanTDrivingEnv({"scenario": scenario})
    env.reset(seed=seed)
    world = env.world
    assert world is not None and world.ego is not None
    a = world.actors
    site = a.kind == Kind.WARNING_SIGN
    cones = a.kind == Kind.CONE
    sign_x = float(a.position[site, 0].min())
    last_cone_x = float(a.position[cones, 0].max())
    ego_front = float(a.position[world.ego, 0] + a.length[world.ego] / 2)
    start = sign_x - SWERVE_BEFORE_M
    end = last_cone_x + CLEAR_AFTER_M + float(a.length[world.ego])
    t_start = max(start - ego_front, 0.0) / CRUISE
    t_end = t_start + (end - start) / CRUISE
    oncoming = np.flatnonzero((a.behaviour == Behaviour.IDM) & (np.cos(a.heading) < 0))
    stand = Control(0.0, 0.0, 1.0)
    while world.t < t_end:
        world.tick(stand)
        if world.t < t_start:
            continue
        x_ego = start + (world.t - t_start) * CRUISE  # the hypothetical ego's front
        alive = oncoming[a.alive[oncoming]]
        fronts = a.position[alive, 0] - a.length[alive] / 2
        if np.any(np.abs(fronts - x_ego) < MARGIN_M):
            return True
    return False
