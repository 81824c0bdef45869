"""A four-way junction of two-way roads (1+1 lanes), with traffic lights or stop signs.

Arm k points along angle k * 90 degrees (0 east, 1 north, 2 west, 3 south). Nodes: inbound
``a{k} -> i{k}`` (towards the centre), connectors ``i{k} -> x{j}`` (straight, left, right),
outbound ``x{j} -> b{j}``. Traffic drives on the right.
"""

from __future__ import annotations

import numpy as np
from highway_env.road.lane import LineType
from highway_env.road.road import LaneIndex, RoadNetwork

from plantrl.envs.actors import Actors
from plantrl.envs.geometry import wrap_angle
from plantrl.envs.lanes import LaneTable
from plantrl.envs.rule_actors import add_spawn, add_stop_line
from plantrl.envs.rules import LightCycle, RuleSpec
from plantrl.envs.scenes import LANE_WIDTH, Scene, add_ego, add_traffic_flow, kmh, route_lanes, segment_lane

TURN_SPEED = kmh(25)
TURNS = {"straight": 2, "right": 1, "left": 3}  # exit arm = (entry arm + offset) % 4: arms go anticlockwise


def four_way_junction(
    arm_length: float = 80.0, half_size: float = 10.0, speed_limit: float = kmh(50)
) -> tuple[RoadNetwork, list[LaneIndex], list[LaneIndex]]:
    """The road network, its inbound lanes (index k = arm k) and its connectors."""
    if arm_length <= 10 or half_size < LANE_WIDTH + 2:
        raise ValueError(f"junction arms must be > 10 m and the box half-size >= {LANE_WIDTH + 2} m")
    net = RoadNetwork()
    w = LANE_WIDTH
    inbound, near_in, near_out = [], [], []
    for k in range(4):
        theta = k * np.pi / 2
        u = np.array([np.cos(theta), np.sin(theta)])
        h_in, h_out = theta + np.pi, theta
        right_in = np.array([np.sin(h_in), -np.cos(h_in)])
        right_out = np.array([np.sin(h_out), -np.cos(h_out)])
        far_in = (half_size + arm_length) * u + w / 2 * right_in
        near_in.append((half_size * u + w / 2 * right_in, h_in))
        near_out.append((half_size * u + w / 2 * right_out, h_out))
        lines = (LineType.STRIPED, LineType.CONTINUOUS_LINE)
        net.add_lane(
            f"a{k}",
            f"i{k}",
            segment_lane((far_in[0], far_in[1], h_in), ("straight", arm_length), 0.0, lines, speed_limit),
        )
        out0 = near_out[-1][0]
        net.add_lane(
            f"x{k}",
            f"b{k}",
            segment_lane((out0[0], out0[1], h_out), ("straight", arm_length), 0.0, lines, speed_limit),
        )
        inbound.append((f"a{k}", f"i{k}", 0))
    connectors = []
    none = (LineType.NONE, LineType.NONE)
    for k in range(4):
        (p0, h0) = near_in[k]
        for offset in (2, 1, 3):
            j = (k + offset) % 4
            p1, h1 = near_out[j]
            turn = float(wrap_angle(h1 - h0))
            forward = float((p1 - p0) @ np.array([np.cos(h0), np.sin(h0)]))
            pose = (float(p0[0]), float(p0[1]), float(h0))
            if abs(turn) < 1e-6:
                lane = segment_lane(pose, ("straight", forward), 0.0, none, speed_limit)
            else:  # turning traffic slows to TURN_SPEED: IDM obeys the connector's limit
                lane = segment_lane(
                    pose,
                    ("arc", abs(forward), np.sign(turn) * np.pi / 2),
                    0.0,
                    none,
                    min(speed_limit, TURN_SPEED),
                )
            end = lane.position(lane.length, 0.0)
            if np.linalg.norm(end - p1) > 1e-6:
                raise AssertionError(
                    f"connector {k}->{j} misses its exit by {np.linalg.norm(end - p1):.3f} m"
                )
            net.add_lane(f"i{k}", f"x{j}", lane)
            connectors.append((f"i{k}", f"x{j}", 0))
    return net, inbound, connectors


def scene_junction(
    rng: np.random.Generator,
    *,
    control: str = "lights",
    ego_turn: str = "straight",
    per_minute: float = 10.0,
    arm_length: float = 80.0,
    speed_limit_kmh: float = 50.0,
    cycle: LightCycle | None = None,
    duration_s: float = 60.0,
) -> Scene:
    """The ego approaches from the south (arm 3) and turns as asked; traffic streams in on
    every arm and picks its turn at random."""
    if control not in ("lights", "stop"):
        raise ValueError(f"control must be 'lights' or 'stop', got {control!r}")
    if ego_turn not in TURNS:
        raise ValueError(f"ego_turn must be one of {sorted(TURNS)}, got {ego_turn!r}")
    limit = kmh(speed_limit_kmh)
    net, inbound, connectors = four_way_junction(arm_length, speed_limit=limit)
    table = LaneTable.from_network(net)
    actors = Actors()
    spec = RuleSpec(cycle=cycle or LightCycle(), junction_connectors=connectors)
    ego_arm = 3
    exit_arm = (ego_arm + TURNS[ego_turn]) % 4
    route = route_lanes(net, f"a{ego_arm}", f"b{exit_arm}", 0)
    add_ego(actors, table, route[0], 10.0, speed=0.0)
    for k, lane in enumerate(inbound):
        add_stop_line(actors, table, spec, lane, kind="light" if control == "lights" else "stop", group=k % 2)
        if k != ego_arm:
            add_traffic_flow(actors, table, [lane], rng, 1.5, 0.7 * limit, (0.0, arm_length - 15.0))
            add_spawn(spec, lane, per_minute, 0.7 * limit)
    return Scene(net, actors, route, 10.0, None, duration_s, name=f"junction_{control}", rules=spec)
