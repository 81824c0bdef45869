"""PlanT 2.0 tokens from the world: what the planner sees.

- objects: (N_max, 6) ``[x, y, yaw, speed, width, length]`` in the ego frame (m, rad, m/s),
  nearest first, zero rows for padding;
- object_class: (N_max,) ``ObjectClass`` ids, 0 for padding;
- route: (20, 2) route centreline points 1 m apart from 2.5 m ahead of the ego (un-shifted);
- speed_limit: (1,) index into {50, 80, 100, 120} km/h;
- map (optional): (128, 128) class raster, 0.5 m/px, 64 m x 64 m centred on the ego, rows
  from front (row 0 = 32 m ahead) to back and columns from left to right; classes
  0 background, 1 road, 2 solid lane line, 3 broken lane line;
- collided: (1,) 1.0 from a collision with the ego moving until the ego has stopped (below
  0.1 m/s), else 0.0: the state in which driving on counts as post-crash driving. A car
  knows it has crashed (its collision sensor says so); BC models never read it, a
  fine-tuned PlanT with ``ModelConfig.crash_response`` does;
- privileged (optional, for a critic only): ego_speed, time_since_collision, remaining_route.

Visibility (FACTS.md): vehicles (parked too), static objects (cones, warning signs) at speed
0 and emergency vehicles always; pedestrians only while moving; stop signs until the ego
stopped at them; lights only red or yellow and affecting the ego (the rule-bearing actors of
the next issue add these rows). Layout (fences) never. Range: the PlanT 2.0 ellipse (100 m
ahead, 50 m to the sides and back) or the original PlanT's 30 m circle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env.road.lane import LineType

from plantrl.envs.actors import Behaviour, ObjectClass
from plantrl.envs.geometry import to_ego, wrap_angle
from plantrl.envs.lanes import STRAIGHT
from plantrl.envs.route import speed_limit_index
from plantrl.envs.world import World

N_ROUTE = 20
ROUTE_START = 2.5  # m ahead
ROUTE_STEP = 1.0
MAP_SIZE = 128
MAP_RESOLUTION = 0.5  # m / px
NO_COLLISION_YET = 1000.0  # s, time_since_collision before the first collision
OBJECT_BOUND = 1000.0


OBJECT_RANGES = ("ellipse", "circle30")  # PlanT 2.0's, the original PlanT's


@dataclass(frozen=True)
class ObservationConfig:
    max_objects: int = 40
    object_range: str = "ellipse"  # "ellipse" (PlanT 2.0) or "circle30" (original PlanT)
    map_raster: bool = False
    privileged: bool = False

    def __post_init__(self) -> None:
        if self.max_objects < 1:
            raise ValueError(f"ObservationConfig.max_objects must be >= 1, got {self.max_objects}")
        if self.object_range not in OBJECT_RANGES:
            raise ValueError(
                f"ObservationConfig.object_range must be one of {OBJECT_RANGES}, got {self.object_range!r}"
            )


def observation_space(cfg: ObservationConfig) -> spaces.Dict:
    """A Dict of Box spaces only: SB3 one-hot encodes Discrete spaces and rescales uint8
    images, either of which would feed a wrapped BC network other inputs than it trained on."""
    n = cfg.max_objects
    d: dict[str, spaces.Space] = {
        "objects": spaces.Box(-OBJECT_BOUND, OBJECT_BOUND, (n, 6), np.float32),
        "object_class": spaces.Box(0, len(ObjectClass) - 1, (n,), np.int64),
        "route": spaces.Box(-OBJECT_BOUND, OBJECT_BOUND, (N_ROUTE, 2), np.float32),
        "speed_limit": spaces.Box(0, 3, (1,), np.int64),
        "collided": spaces.Box(0, 1, (1,), np.float32),
    }
    if cfg.map_raster:
        d["map"] = spaces.Box(0, 3, (MAP_SIZE, MAP_SIZE), np.uint8)
    if cfg.privileged:
        d["ego_speed"] = spaces.Box(0, 100, (1,), np.float32)
        d["time_since_collision"] = spaces.Box(0, NO_COLLISION_YET, (1,), np.float32)
        d["remaining_route"] = spaces.Box(0, 1e5, (1,), np.float32)
    return spaces.Dict(d)


def in_range(xy: Any, object_range: str) -> Any:
    """Whether each point (..., 2) in the ego frame lies in the planner's range. Written with
    operators numpy arrays and torch tensors share, so the model can apply a narrower range
    to tokens from a wider one (``ModelConfig.object_range``)."""
    x, y = xy[..., 0], xy[..., 1]
    if object_range == "circle30":
        return x * x + y * y <= 30.0**2
    ahead = (x > 0) & ((x / 2) ** 2 + y * y <= 50.0**2)
    behind = (x <= 0) & (x * x + y * y <= 50.0**2)
    return ahead | behind


def visible_rows(world: World) -> np.ndarray:
    """Rows the planner may see before the range test (class visibility rules)."""
    a = world.actors
    ok = a.alive.copy()
    ok &= a.cls != ObjectClass.LAYOUT
    ok &= a.behaviour != Behaviour.EGO
    ok &= (a.behaviour != Behaviour.SIGNAL) | world.signal_visible()
    static = a.cls == ObjectClass.STATIC
    ok &= ~static | (a.speed == 0)
    pedestrian = a.cls == ObjectClass.PEDESTRIAN
    ok &= ~pedestrian | (a.speed > 0)
    return np.flatnonzero(ok)


def token_rows(world: World, cfg: ObservationConfig) -> tuple[np.ndarray, int]:
    """The actor rows behind the object tokens, nearest first, and how many were dropped
    beyond ``max_objects``."""
    assert world.ego is not None
    a = world.actors
    e = world.ego
    rows = visible_rows(world)
    xy = to_ego(a.position[rows], a.position[e], float(a.heading[e]))
    keep = in_range(xy, cfg.object_range)
    rows, xy = rows[keep], xy[keep]
    order = np.argsort(np.hypot(xy[:, 0], xy[:, 1]), kind="stable")
    dropped = max(0, order.size - cfg.max_objects)
    return rows[order[: cfg.max_objects]], dropped


def observe(world: World, cfg: ObservationConfig, last_collision_t: float | None) -> tuple[dict, int]:
    """Tokens for the ego, and the number of objects dropped beyond ``max_objects``."""
    assert world.ego is not None and world.route is not None
    a = world.actors
    e = world.ego
    pos, heading = a.position[e], float(a.heading[e])
    rows, dropped = token_rows(world, cfg)
    xy = to_ego(a.position[rows], pos, heading)
    n = cfg.max_objects
    objects = np.zeros((n, 6), np.float32)
    classes = np.zeros(n, np.int64)
    k = rows.size
    objects[:k, 0:2] = xy
    objects[:k, 2] = wrap_angle(a.heading[rows] - heading)
    objects[:k, 3] = a.speed[rows]
    objects[:k, 4] = a.width[rows]
    objects[:k, 5] = a.length[rows]
    classes[:k] = a.cls[rows]
    route = world.route
    s_now = world.route_s
    pts = route.sample(s_now + ROUTE_START + ROUTE_STEP * np.arange(N_ROUTE))
    crashed = float(world.tracker is not None and world.tracker.crashed_unstopped)
    obs: dict[str, np.ndarray] = {
        "objects": np.clip(objects, -OBJECT_BOUND, OBJECT_BOUND),
        "object_class": classes,
        "route": np.clip(to_ego(pts, pos, heading), -OBJECT_BOUND, OBJECT_BOUND).astype(np.float32),
        "speed_limit": np.array([speed_limit_index(route.speed_limit_at(s_now))], np.int64),
        "collided": np.array([crashed], np.float32),
    }
    if cfg.map_raster:
        obs["map"] = map_raster(world)
    if cfg.privileged:
        since = (
            NO_COLLISION_YET
            if last_collision_t is None
            else min(world.t - last_collision_t, NO_COLLISION_YET)
        )
        obs["ego_speed"] = np.array([min(a.speed[e], 100.0)], np.float32)
        obs["time_since_collision"] = np.array([since], np.float32)
        obs["remaining_route"] = np.array([max(route.length - s_now, 0.0)], np.float32)
    return obs, dropped


MAP_LINE_WIDTH = 0.25  # m either side of a lane edge drawn as a line


def map_raster(world: World, lanes: np.ndarray | None = None) -> np.ndarray:
    """The SD-map raster around the ego (see the module docstring for its layout).

    ``lanes`` None: the lanes that can reach the raster (``raster_lanes``); the raster is the
    same as with every lane, only cheaper (junction scenes hold 20 lanes, a few near the ego).
    """
    assert world.ego is not None
    a, table = world.actors, world.lanes
    e = world.ego
    lanes = raster_lanes(world) if lanes is None else np.asarray(lanes, dtype=np.int64)
    half = MAP_SIZE * MAP_RESOLUTION / 2
    centres = (np.arange(MAP_SIZE) + 0.5) * MAP_RESOLUTION - half
    fwd = -centres  # row 0 is ahead
    left = -centres  # column 0 is left
    gx, gy = np.meshgrid(fwd, left, indexing="ij")
    c, s = np.cos(a.heading[e]), np.sin(a.heading[e])
    px = a.position[e, 0] + gx * c - gy * s
    py = a.position[e, 1] + gx * s + gy * c
    pts = np.stack([px.ravel(), py.ravel()], -1)
    raster = np.zeros(pts.shape[0], np.uint8)
    if lanes.size == 0:
        return raster.reshape(MAP_SIZE, MAP_SIZE)
    ls, lr = table.local(pts[:, None, :], lanes[None, :])  # (P, K): broadcast, points x lanes
    along = (ls >= 0) & (ls <= table.length[lanes])
    half_w = table.width[lanes] / 2
    road = np.any(along & (np.abs(lr) <= half_w), axis=1)
    raster[road] = 1
    for side, lines in ((1.0, table.left_line[lanes]), (-1.0, table.right_line[lanes])):
        on_edge = along & (np.abs(lr - side * half_w) <= MAP_LINE_WIDTH)
        solid = on_edge & ((lines == LineType.CONTINUOUS) | (lines == LineType.CONTINUOUS_LINE))
        broken = on_edge & (lines == LineType.STRIPED) & ((ls % 6.0) < 3.0)
        raster[np.any(broken, axis=1)] = 3
        raster[np.any(solid, axis=1)] = 2
    return raster.reshape(MAP_SIZE, MAP_SIZE)


def raster_lanes(world: World) -> np.ndarray:
    """Indices of the lanes whose surface (with its edge lines) may lie within the raster: a
    lower bound of the distance from the ego to the lane is at most the raster's half
    diagonal. Exact for straight lanes (a rectangle in lane coordinates); for arcs the radial
    distance alone, which can only keep too many."""
    assert world.ego is not None
    table = world.lanes
    ego = world.actors.position[world.ego][None, :]
    s0, r0 = (v[0] for v in table.local(ego))
    past_ends = np.where(table.kind == STRAIGHT, np.maximum(np.maximum(-s0, s0 - table.length), 0.0), 0.0)
    beside = np.maximum(np.abs(r0) - table.width / 2 - MAP_LINE_WIDTH, 0.0)
    reach = MAP_SIZE * MAP_RESOLUTION / 2 * np.sqrt(2.0)
    return np.flatnonzero(np.hypot(past_ends, beside) <= reach + 1e-6)
