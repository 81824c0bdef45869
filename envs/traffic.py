"""highway-env's IDM/MOBIL traffic, vectorised over all traffic actors.

This is a re-implementation of ``highway_env.vehicle.behavior.IDMVehicle`` (longitudinal
IDM, MOBIL lane changes, the ``ControlledVehicle`` cascaded lateral controller) and of
``Vehicle.step`` (bicycle model with slip angle), with every constant and every quirk kept:

- ``acceleration`` uses the *calling* vehicle's ``DELTA``, also when MOBIL evaluates a
  follower's acceleration;
- distances between two vehicles are measured along the first vehicle's current lane;
- MOBIL evaluates the left then the right side lane and the last that passes wins;
- the lane-change timer ticks when ``timer > LANE_CHANGE_DELAY`` and resets to 0;
- neighbours are searched on the lane and its connected next/previous lanes
  (highway-env's ``neighbour_vehicles_connected_lanes=True``) with ``on_lane(margin=1)``.

The differential test against highway-env itself (``tests/envs/test_traffic_vs_highway_env.py``)
keeps this faithful. Everything here works on "candidate" rows: the alive actors that other
vehicles react to (all but layout actors such as fences).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plantrl.envs.lanes import LaneTable, wrap_to_pi

# highway_env.vehicle.behavior.IDMVehicle / controller.ControlledVehicle constants.
ACC_MAX = 6.0
COMFORT_ACC_MAX = 3.0
COMFORT_ACC_MIN = -5.0
DISTANCE_WANTED = 5.0 + 5.0  # 5 m + ControlledVehicle.LENGTH
TIME_WANTED = 1.5
LANE_CHANGE_MIN_ACC_GAIN = 0.2
LANE_CHANGE_MAX_BRAKING_IMPOSED = 2.0
LANE_CHANGE_DELAY = 1.0
POLITENESS = 0.0
TAU_HEADING = 0.2
TAU_LATERAL = 0.6
TAU_PURSUIT = 0.5 * TAU_HEADING
KP_HEADING = 1 / TAU_HEADING
KP_LATERAL = 1 / TAU_LATERAL
MAX_STEERING_ANGLE = np.pi / 3
VEHICLE_LENGTH = 5.0  # Vehicle.LENGTH: highway-env's wheelbase proxy for every vehicle
MAX_SPEED = 40.0
MIN_SPEED = -40.0
NEIGHBOUR_MARGIN = 1.0

# Not in highway-env: the obstacle test of CARLA's BasicAgent when its lateral offset takes
# its body over the lane line (``_vehicle_obstacle_detected`` with bounding boxes, as
# scenario_runner's InvadingActorFlow drives its cars): a vehicle is an obstacle when its
# body overlaps the strip the car sweeps at that offset, whatever lane it is on, and its
# centre is at most base + ratio x speed ahead (InvadingActorFlow's base_vehicle_threshold
# 10 m and detection_speed_ratio 2).
PATH_CHECK_BASE_M = 10.0
PATH_CHECK_SPEED_RATIO = 2.0


def clip(x: np.ndarray, lo: float | np.ndarray, hi: float | np.ndarray) -> np.ndarray:
    """``np.clip`` without its dispatch overhead (it dominates on arrays of 50)."""
    return np.minimum(np.maximum(x, lo), hi)


def not_zero(x: np.ndarray, eps: float = 1e-2) -> np.ndarray:
    """highway-env's ``utils.not_zero``, elementwise."""
    out = np.array(x, dtype=float, copy=True)
    small = np.abs(out) <= eps
    if small.any():
        out[small] = np.where(out[small] >= 0, eps, -eps)
    return out


def initial_timer(position: np.ndarray) -> np.ndarray:
    """highway-env's default lane-change timer phase: ``(sum(position) * pi) % delay``."""
    return (np.sum(position, axis=-1) * np.pi) % LANE_CHANGE_DELAY


@dataclass
class Candidates:
    """The actors that traffic reacts to, with their lane coordinates on every lane."""

    rows: np.ndarray  # (M,) actor rows
    position: np.ndarray  # (M, 2)
    heading: np.ndarray  # (M,)
    speed: np.ndarray  # (M,)
    is_vehicle: np.ndarray  # (M,) moving vehicles (highway-env ``Vehicle``); others count as obstacles
    lane: np.ndarray  # (M,) current lane (closest lane with heading)
    target_speed: np.ndarray  # (M,)
    s: np.ndarray  # (M, L)
    r: np.ndarray  # (M, L)

    speed_limit: np.ndarray  # (M,) limit of each candidate's current lane (inf: exempt)
    width: np.ndarray  # (M,)
    is_ego: np.ndarray | None = None  # (M,) for queries that do not see the ego

    def __post_init__(self) -> None:
        # per-candidate pieces of IDM that do not depend on the calling vehicle
        target = clip(self.target_speed, 0, self.speed_limit)
        self.speed_ratio = np.maximum(self.speed, 0) / np.abs(not_zero(target))
        self.s_own = self.s[np.arange(self.s.shape[0]), self.lane]
        self.vx = self.speed * np.cos(self.heading)  # velocity, highway-env's ``speed * direction``
        self.vy = self.speed * np.sin(self.heading)
        self.cos = np.cos(self.heading)
        self.sin = np.sin(self.heading)


class ConnectedLanes:
    """For each lane, itself plus its next and previous lanes with the longitudinal offset
    that maps their coordinates into its own (highway-env's connected-lane neighbour search)."""

    def __init__(self, lanes: LaneTable) -> None:
        net = lanes.network
        per_lane: list[list[tuple[int, float]]] = []
        for i, (_from, _to, _id) in enumerate(lanes.index):
            entries = [(i, 0.0)]
            length = float(lanes.length[i])
            for next_lanes in net.graph.get(_to, {}).values():
                lane = next_lanes[_id] if _id < len(next_lanes) else next_lanes[0] if next_lanes else None
                if lane is not None:
                    entries.append((_lane_row(lanes, lane), length))
            for to_dict in net.graph.values():
                if _from in to_dict:
                    prev = to_dict[_from]
                    lane = prev[_id] if _id < len(prev) else prev[0] if prev else None
                    if lane is not None:
                        entries.append((_lane_row(lanes, lane), -float(lane.length)))
            per_lane.append(entries)
        width = max(len(e) for e in per_lane)
        self.lane = np.full((lanes.n, width), -1, dtype=np.int64)
        self.offset = np.zeros((lanes.n, width))
        for i, entries in enumerate(per_lane):
            for k, (lane_row, off) in enumerate(entries):
                self.lane[i, k] = lane_row
                self.offset[i, k] = off


def _lane_row(lanes: LaneTable, lane: object) -> int:
    for i, idx in enumerate(lanes.index):
        if lanes.network.get_lane(idx) is lane:
            return i
    raise KeyError("lane not in table")


def lane_coordinates(cand: Candidates, lanes: LaneTable, connected: ConnectedLanes) -> np.ndarray:
    """(M, L): each candidate's longitudinal coordinate in each lane's frame, NaN where it is
    on neither that lane nor one connected to it (``on_lane(margin=1)``; the first matching
    connected lane wins, in highway-env's order). Computed once per tick."""
    m, n_lanes = cand.s.shape
    coord = np.full((m, n_lanes), np.nan)
    for k in range(connected.lane.shape[1]):
        lk = connected.lane[:, k]  # (L,)
        valid = lk >= 0
        lk_safe = np.where(valid, lk, np.arange(n_lanes))
        s_k = cand.s[:, lk_safe]
        on = lanes.on_lane(s_k, cand.r[:, lk_safe], lk_safe, margin=NEIGHBOUR_MARGIN) & valid
        coord = np.where(np.isnan(coord) & on, s_k + connected.offset[:, k], coord)
    return coord


def neighbours(
    cand: Candidates,
    coord: np.ndarray,
    who: np.ndarray,
    lane: np.ndarray,
    narrow: np.ndarray | None = None,
    blind: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """highway-env's ``Road.neighbour_vehicles`` for each query (candidate ``who[q]``, lane ``lane[q]``).

    ``coord`` is ``lane_coordinates``. Returns candidate indices of the front and rear
    neighbour, -1 where there is none. Queries flagged ``narrow`` (an emergency vehicle
    squeezing past traffic that makes way; not in highway-env) ignore candidates whose body
    does not overlap theirs sideways, with 0.5 m to spare. Queries flagged ``blind`` do not
    see the ego (a scripted adversary, as CARLA's scenarios have).
    """
    q = who.shape[0]
    if q == 0 or coord.shape[0] == 0:
        return np.full(q, -1), np.full(q, -1)
    c = coord[:, lane].T  # (Q, M) copy
    rows = np.arange(q)
    c[rows, who] = np.nan  # a vehicle is not its own neighbour
    if blind is not None and blind.any() and cand.is_ego is not None:
        c[np.ix_(np.flatnonzero(blind), np.flatnonzero(cand.is_ego))] = np.nan
    if narrow is not None and narrow.any():
        k = np.flatnonzero(narrow)
        r_other = cand.r[:, lane[k]].T  # (K, M)
        r_self = cand.r[who[k], lane[k]][:, None]
        clear = np.abs(r_other - r_self) > (cand.width[None, :] + cand.width[who[k]][:, None]) / 2 + 0.5
        c[k] = np.where(clear, np.nan, c[k])
    s_self = cand.s[who, lane][:, None]
    with np.errstate(invalid="ignore"):
        front_s = np.where(c >= s_self, c, np.inf)
        rear_s = np.where(c < s_self, c, -np.inf)
    front = np.argmin(front_s, axis=1)
    rear = np.argmax(rear_s, axis=1)
    front[front_s[rows, front] == np.inf] = -1
    rear[rear_s[rows, rear] == -np.inf] = -1
    return front, rear


def path_obstacles(
    cand: Candidates,
    lanes: LaneTable,
    connected: ConnectedLanes,
    who: np.ndarray,
    lane: np.ndarray,
    offset: np.ndarray,
    seen: np.ndarray,
    blind: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """For each query (candidate ``who[q]`` on ``lane[q]``, driving ``offset[q]`` m left of
    its centre), the nearest candidate among ``seen`` whose body overlaps the strip the
    query sweeps and whose centre lies ahead within ``PATH_CHECK_BASE_M +
    PATH_CHECK_SPEED_RATIO * speed``; -1 where there is none. Also returns the distance
    along the query's lane, continued onto the lanes connected to it so that it holds
    around a bend. ``blind`` queries do not see the ego."""
    s = cand.s[:, lane].T  # (Q, M) in each query's lane frame
    r = cand.r[:, lane].T
    length = lanes.length[lane][:, None]
    inside = (s >= 0) & (s <= length)
    for k in range(1, connected.lane.shape[1]):
        lk = connected.lane[lane, k]
        valid = lk >= 0
        lk_safe = np.where(valid, lk, lane)
        s_k, r_k = cand.s[:, lk_safe].T, cand.r[:, lk_safe].T
        take = ~inside & valid[:, None] & (s_k >= 0) & (s_k <= lanes.length[lk_safe][:, None])
        s = np.where(take, s_k + connected.offset[lane, k][:, None], s)
        r = np.where(take, r_k, r)
        inside |= take
    ahead = s - cand.s[who, lane][:, None]
    reach = PATH_CHECK_BASE_M + PATH_CHECK_SPEED_RATIO * np.maximum(cand.speed[who], 0.0)
    overlap = np.abs(r - offset[:, None]) < (cand.width[None, :] + cand.width[who][:, None]) / 2
    hit = overlap & seen[None, :] & (ahead > 0) & (ahead <= reach[:, None])
    hit[np.arange(who.shape[0]), who] = False
    if blind is not None and blind.any() and cand.is_ego is not None:
        hit[np.ix_(np.flatnonzero(blind), np.flatnonzero(cand.is_ego))] = False
    dist = np.where(hit, ahead, np.inf)  # M >= 1: every query is a candidate itself
    nearest = np.argmin(dist, axis=1)
    gap = dist[np.arange(who.shape[0]), nearest]
    return np.where(np.isfinite(gap), nearest, -1), gap


def idm_acceleration(
    cand: Candidates,
    lanes: LaneTable,
    ego: np.ndarray,
    front: np.ndarray,
    delta: np.ndarray,
    distance: np.ndarray | None = None,
) -> np.ndarray:
    """``IDMVehicle.acceleration(ego_vehicle, front_vehicle)`` with the caller's ``delta``.

    ``ego`` or ``front`` may be -1 (no vehicle). A non-vehicle ``ego`` gets 0, as in highway-env.
    ``distance`` replaces highway-env's gap along the ego's current lane where it is given.
    """
    ego_safe = np.maximum(ego, 0)
    acc = COMFORT_ACC_MAX * (1 - np.power(cand.speed_ratio[ego_safe], delta))
    has_front = front >= 0
    front_safe = np.maximum(front, 0)
    d = cand.s[front_safe, cand.lane[ego_safe]] - cand.s_own[ego_safe] if distance is None else distance
    gap = desired_gap(cand, ego_safe, front_safe)
    ratio = gap / not_zero(d)
    acc = acc - np.where(has_front, COMFORT_ACC_MAX * ratio * ratio, 0.0)
    valid = (ego >= 0) & cand.is_vehicle[ego_safe]
    return np.where(valid, acc, 0.0)


def desired_gap(cand: Candidates, ego: np.ndarray, front: np.ndarray) -> np.ndarray:
    """``IDMVehicle.desired_gap`` with velocities projected on the ego's heading."""
    ab = -COMFORT_ACC_MAX * COMFORT_ACC_MIN
    ce, se = cand.cos[ego], cand.sin[ego]
    ve = cand.speed[ego]
    dv = (cand.vx[ego] - cand.vx[front]) * ce + (cand.vy[ego] - cand.vy[front]) * se
    return DISTANCE_WANTED + ve * TIME_WANTED + ve * dv / (2 * np.sqrt(ab))


@dataclass
class TrafficDecision:
    steering: np.ndarray
    acceleration: np.ndarray
    target_lane: np.ndarray
    timer: np.ndarray


def decide(
    cand: Candidates,
    lanes: LaneTable,
    connected: ConnectedLanes,
    idm: np.ndarray,
    target_lane: np.ndarray,
    timer: np.ndarray,
    delta: np.ndarray,
    lane_change: np.ndarray,
    lat_offset: np.ndarray | None = None,
    acc_cap: np.ndarray | None = None,
    narrow: np.ndarray | None = None,
    blind: np.ndarray | None = None,
    checks_path: np.ndarray | None = None,
    path_seen: np.ndarray | None = None,
) -> TrafficDecision:
    """One ``IDMVehicle.act`` for every IDM vehicle at once.

    ``idm`` are candidate indices of the IDM vehicles; the other arrays are per IDM vehicle.
    ``target_lane`` must already have been advanced past lane ends (``follow_road``).
    Beyond highway-env, for the rule-bearing actors (``envs/rules.py``): ``lat_offset`` (m,
    left of the lane centre) shifts the lateral controller's target, ``acc_cap`` bounds the
    acceleration (stopping at lines), ``narrow`` marks emergency vehicles squeezing past and
    ``blind`` those that do not see the ego. ``checks_path`` marks cars that also brake, by
    IDM, for the nearest candidate in ``path_seen`` (M,) within their swept strip at
    ``lat_offset`` (``path_obstacles``).
    """
    target_before = target_lane
    target_lane = target_lane.copy()
    timer = timer.copy()
    lane = cand.lane[idm]
    speed = cand.speed[idm]
    n = idm.shape[0]
    coord = lane_coordinates(cand, lanes, connected)

    # IDM on the current lane; MOBIL reuses it as the vehicle's "acceleration if it stays".
    front, rear = neighbours(cand, coord, idm, lane, narrow, blind)
    acc_here = idm_acceleration(cand, lanes, idm, front, delta)

    # --- MOBIL, for vehicles not already changing lane, at the decision tick.
    settled = lane == target_lane
    tick = settled & lane_change & (timer > LANE_CHANGE_DELAY)
    timer = np.where(tick, 0.0, timer)
    if np.any(tick):
        asks, cand_lanes = [], []
        for side in (lanes.side_left, lanes.side_right):  # left first; the last success wins
            side_lane = side[lane]
            k = np.flatnonzero(tick & (side_lane >= 0) & (np.abs(speed) >= 1))
            asks.append(k)
            cand_lanes.append(side_lane[k])
        k = np.concatenate(asks)
        if k.size:
            cl = np.concatenate(cand_lanes)
            s_c, r_c = cand.s[idm[k], cl], cand.r[idm[k], cl]
            reachable = (
                ~lanes.forbidden[cl]
                & (np.abs(r_c) <= 2 * lanes.width[cl])
                & (s_c >= 0)
                & (s_c < lanes.length[cl] + 5.0)
            )
            ok = reachable & _mobil(cand, lanes, coord, idm[k], cl, delta[k], front[k], rear[k], acc_here[k])
            target_lane[k[ok]] = cl[ok]  # later (right-side) entries overwrite earlier ones

    # --- abort an ongoing lane change if another vehicle is changing into the same lane.
    # highway-env runs ``act`` vehicle by vehicle, so vehicle i sees this tick's decisions
    # of the vehicles before it in the list and last tick's of those after it.
    changing = np.flatnonzero(~settled & lane_change)
    # only vehicles that are themselves mid-change can make another abort: with fewer than
    # two of them (the usual case) there is nothing to check
    mid_change = (lane != target_lane) | (lane != target_before)
    if np.count_nonzero(mid_change) < 2:
        changing = changing[:0]
    order = np.arange(n)
    for i in changing:
        if lanes.index[lane[i]][:2] != lanes.index[target_lane[i]][:2]:
            continue
        seen = np.where(order < i, target_lane, target_before)
        others = (seen == target_lane[i]) & (lane != target_lane[i])
        others[i] = False
        for j in np.flatnonzero(others):
            d = cand.s[idm[j], lane[i]] - cand.s[idm[i], lane[i]]
            gap = desired_gap(cand, idm[i : i + 1], idm[j : j + 1])[0]
            if 0 < d < gap:
                target_lane[i] = lane[i]
                break

    # --- lateral: ControlledVehicle.steering_control on the target lane.
    s_t = cand.s[idm, target_lane]
    r_t = cand.r[idm, target_lane]
    future_heading = lanes.heading_at(target_lane, s_t + speed * TAU_PURSUIT)
    lateral_speed = -KP_LATERAL * (r_t if lat_offset is None else r_t - lat_offset)
    heading_cmd = np.arcsin(clip(lateral_speed / not_zero(speed), -1, 1))
    heading_ref = future_heading + clip(heading_cmd, -np.pi / 4, np.pi / 4)
    heading_rate = KP_HEADING * wrap_to_pi(heading_ref - cand.heading[idm])
    slip = np.arcsin(clip(VEHICLE_LENGTH / 2 / not_zero(speed) * heading_rate, -1, 1))
    steering = clip(np.arctan(2 * np.tan(slip)), -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE)

    # --- longitudinal: IDM on the current lane, and on the target lane while changing.
    acc = acc_here
    moving = np.flatnonzero(lane != target_lane)
    if moving.size:
        front_t, _ = neighbours(
            cand, coord, idm[moving], target_lane[moving], None, None if blind is None else blind[moving]
        )
        acc_t = idm_acceleration(cand, lanes, idm[moving], front_t, delta[moving])
        acc = acc.copy()
        acc[moving] = np.minimum(acc[moving], acc_t)
    if checks_path is not None and checks_path.any():
        assert path_seen is not None, "checks_path needs path_seen"
        k = np.flatnonzero(checks_path)
        blind_k = None if blind is None else blind[k]
        # the world passes no offsets when none is set: the strip is then the car's own lane
        offset_k = np.zeros(k.size) if lat_offset is None else lat_offset[k]
        obstacle, dist = path_obstacles(cand, lanes, connected, idm[k], lane[k], offset_k, path_seen, blind_k)
        acc_path = idm_acceleration(cand, lanes, idm[k], obstacle, delta[k], distance=dist)
        acc = acc.copy()
        acc[k] = np.minimum(acc[k], acc_path)
    if acc_cap is not None:
        acc = np.minimum(acc, acc_cap)
    acc = clip(acc, -ACC_MAX, ACC_MAX)
    return TrafficDecision(steering, acc, target_lane, timer)


def _mobil(
    cand: Candidates,
    lanes: LaneTable,
    coord: np.ndarray,
    who: np.ndarray,
    new_lane: np.ndarray,
    delta: np.ndarray,
    old_front: np.ndarray,
    old_rear: np.ndarray,
    self_a: np.ndarray,
) -> np.ndarray:
    """``IDMVehicle.mobil`` for vehicles without a lane-specific route (highway-env's traffic).

    ``old_front``, ``old_rear`` and ``self_a`` (IDM acceleration on the current lane) are
    already known from the tick's IDM pass.
    """
    new_front, new_rear = neighbours(cand, coord, who, new_lane)
    q = who.shape[0]
    # one batched IDM call: [new follower behind me, me behind the new leader]
    acc = idm_acceleration(
        cand,
        lanes,
        np.concatenate([new_rear, who]),
        np.concatenate([who, new_front]),
        np.concatenate([delta, delta]),
    )
    new_rear_pred_a, self_pred_a = acc[:q], acc[q:]
    safe = new_rear_pred_a >= -LANE_CHANGE_MAX_BRAKING_IMPOSED
    gain = self_pred_a - self_a
    if POLITENESS:
        new_rear_a = idm_acceleration(cand, lanes, new_rear, new_front, delta)
        old_rear_a = idm_acceleration(cand, lanes, old_rear, who, delta)
        old_rear_pred_a = idm_acceleration(cand, lanes, old_rear, old_front, delta)
        gain = gain + POLITENESS * (new_rear_pred_a - new_rear_a + old_rear_pred_a - old_rear_a)
    return safe & (gain >= LANE_CHANGE_MIN_ACC_GAIN)


def integrate(
    position: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    steering: np.ndarray,
    acceleration: np.ndarray,
    dt: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``Vehicle.step``: bicycle model with slip angle at the centre of gravity."""
    acc = np.where(speed > MAX_SPEED, np.minimum(acceleration, MAX_SPEED - speed), acceleration)
    acc = np.where(speed < MIN_SPEED, np.maximum(acc, MIN_SPEED - speed), acc)
    beta = np.arctan(0.5 * np.tan(steering))
    angle = heading + beta
    velocity = speed[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    new_position = position + velocity * dt
    new_heading = heading + speed * np.sin(beta) / (VEHICLE_LENGTH / 2) * dt
    new_speed = speed + acc * dt
    return new_position, new_heading, new_speed
