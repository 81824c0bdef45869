"""A privileged rule-based planner in the spirit of PDM-Lite, and the lane follower.

It reads the world directly and outputs a ``Plan`` that the same controllers execute as for
every other driver:

- cruise at min(0.72 x limit, 72 km/h) along the route (PDM-Lite);
- IDM over everything in its corridor: actors whose body overlaps the ego's swept width
  along the planned path, pedestrians about to enter it, and virtual standing obstacles at
  red or yellow lights and at stop signs until it has stopped there;
- bypass: a static obstacle (cones, signs, parked or crashed cars) that blocks the corridor
  inside a scenario's bypass zone is passed in the lane to the left, but only when a gap
  check against oncoming traffic says the whole manoeuvre fits with margin; once begun,
  the manoeuvre is kept;
- oncoming cars cutting over the centre line: the path moves right, as far as the room to
  the nearest standing object on the right (read from the world) allows, at most 1.2 m;
- emergency vehicles: within 90 m behind, it pulls 1.8 m right and slows to 2 m/s until the
  vehicle has passed; it does not enter a junction an emergency vehicle is about to cross.

``ExpertConfig(bypass=False, obey_rules=False, make_way=False)`` is the lane follower: IDM
along the route, nothing more.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plantrl.envs.actors import Behaviour, Kind
from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.envs.geometry import to_ego
from plantrl.envs.plan import Plan
from plantrl.envs.rules import Light
from plantrl.envs.world import World

# IDM for the ego (same model as the traffic, tuned a little firmer)
A_MAX, B_COMF, TIME_GAP, JAM = 2.0, 3.0, 1.2, 3.0
CORRIDOR_MARGIN = 0.4  # m of lateral clearance the corridor keeps on each side
# standing objects do not move toward the path, so less clearance suffices; with 0.4 m a
# fence 1.6 m right of the lane centre (0.4 m into a 4 m lane) would stop the ego for good
STANDING_MARGIN = 0.2
RAMP_IN, RAMP_OUT = 12.0, 10.0  # m over which the path moves out and back
LOOK_AHEAD = 80.0
MAX_MAKE_ROOM_M = 1.2  # with nothing beside it, the ego keeps its body within 0.2 m of its lane


@dataclass(frozen=True)
class ExpertConfig:
    bypass: bool = True
    obey_rules: bool = True
    make_way: bool = True
    cruise_factor: float = 0.72
    max_cruise: float = 72 / 3.6
    gap_margin_s: float = 2.0  # extra time the oncoming lane must stay clear
    gap_margin_m: float = 12.0
    # privileged foresight: pedestrians about to enter the corridor, and the scripted
    # triggers of pedestrians and cut-in cars (slow down before reaching them). This is the
    # knowledge a rigid expert passes on to an imitator (the paper's insight 5).
    foresight: bool = True
    # Labelling another driver's states (DAgger): while that driver has not yet left its lane,
    # a begun bypass is decided again every decision, so an oncoming car that arrives while
    # it hesitates turns the label back to waiting. Driving itself, the expert commits.
    recheck_bypass: bool = False
    # how far left a bypass moves the path: the next lane's centre. Smaller offsets give the
    # small margins of the paper's insight 3 (the clearance probe's tests drive such experts)
    bypass_offset_m: float = 4.0


LANE_FOLLOWER = ExpertConfig(bypass=False, obey_rules=False, make_way=False, foresight=False)
RECHECK_LATERAL_M = 1.0  # ego this close to its route: a bypass is not yet under way
TRIGGER_SPEED_MARGIN_M = 7.0  # trigger distances run centre to centre: two half cars and 2 m


class Expert:
    """Stateful: it remembers a begun bypass and the stop signs it has stopped at."""

    def __init__(self, cfg: ExpertConfig | None = None) -> None:
        self.cfg = cfg or ExpertConfig()
        self.reset()

    def reset(self) -> None:
        self.bypass: tuple[float, float] | None = None  # route arc length [start, end]
        self.stopped_lines: set[int] = set()
        self.last_shift = 0.0

    # ------------------------------------------------------------------ the plan
    def plan(self, world: World) -> Plan:
        assert world.ego is not None and world.route is not None
        a, route, e = world.actors, world.route, world.ego
        s0 = world.route_s
        v = float(a.speed[e])
        cruise = min(self.cfg.cruise_factor * route.speed_limit_at(s0), self.cfg.max_cruise)
        if self.cfg.foresight:
            cruise = min(cruise, self._trigger_speed(world, s0))
        objects = self._objects(world, s0)
        shift = self._invading_shift(world, objects, s0)
        target_cap = cruise
        if self.cfg.make_way and self._emergency_behind(world, s0):
            shift, target_cap = -1.8, 2.0
        if self.bypass is not None and s0 > self.bypass[1] + RAMP_OUT:
            self.bypass = None
        recheck = self.cfg.recheck_bypass and self.bypass is not None and s0 < self.bypass[0]
        if recheck and world.ego_route()[2] < RECHECK_LATERAL_M:
            self.bypass = None

        def offsets(s: np.ndarray) -> np.ndarray:  # the path's lateral offset along the route
            return self._offset(np.asarray(s, dtype=float), shift)

        gap, v_front = self._leader(world, objects, s0, offsets)
        if self.cfg.bypass and self.bypass is None and gap < 40.0:
            self._maybe_start_bypass(world, objects, s0, cruise)
            gap, v_front = self._leader(world, objects, s0, offsets)
        if self.cfg.obey_rules:
            line_gap = self._rule_stop(world, s0, v)
            if line_gap < gap:
                gap, v_front = line_gap, 0.0
        acc = _idm(v, min(cruise, target_cap), gap, v_front)
        return self._make_plan(world, s0, v, acc, min(cruise, target_cap), offsets)

    def _make_plan(self, world: World, s0: float, v: float, acc: float, cap: float, offsets) -> Plan:
        assert world.ego is not None and world.route is not None
        route, a, e = world.route, world.actors, world.ego
        t = WAYPOINT_DT * np.arange(1, N_WAYPOINTS + 1)
        speeds = np.clip(v + acc * t, 0.0, max(cap, 0.0))
        dist = np.cumsum(speeds * WAYPOINT_DT)
        path_s = s0 + np.arange(N_PATH, dtype=float)
        path = _shifted(route, path_s, offsets(path_s))
        wps = _shifted(route, s0 + dist, offsets(s0 + dist))
        pos, heading = a.position[e], float(a.heading[e])
        return Plan(to_ego(path, pos, heading), to_ego(wps, pos, heading))

    # ------------------------------------------------------------------ perception
    def _objects(self, world: World, s0: float) -> dict[str, np.ndarray]:
        """Solid actors near the route ahead: route arc length, signed lateral offset from the
        centreline, half extents along and across it, speed along it."""
        assert world.route is not None and world.ego is not None
        a, route = world.actors, world.route
        rows = np.flatnonzero(a.alive & a.solid & (np.arange(len(a)) != world.ego))
        near = np.hypot(*(a.position[rows] - a.position[world.ego]).T) < LOOK_AHEAD + 20
        rows = rows[near]
        lo = int(np.searchsorted(route.s, s0 - 30.0))
        hi = int(np.searchsorted(route.s, s0 + LOOK_AHEAD + 10.0))
        pts = route.points[lo:hi]
        if rows.size == 0 or pts.shape[0] < 2:
            return {
                k: np.zeros(0) for k in ("row", "s", "d", "half_l", "half_w", "v_along", "still", "oncoming")
            }
        d2 = ((a.position[rows, None, :] - pts[None, :, :]) ** 2).sum(-1)
        k = np.argmin(d2, axis=1)
        k = np.clip(k, 0, pts.shape[0] - 2)
        tangent = pts[k + 1] - pts[k]
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        rel = a.position[rows] - pts[k]
        s = route.s[lo + k] + (rel * tangent).sum(-1)
        d = tangent[:, 0] * rel[:, 1] - tangent[:, 1] * rel[:, 0]
        yaw = a.heading[rows] - np.arctan2(tangent[:, 1], tangent[:, 0])
        c, sn = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
        half_l = 0.5 * (c * a.length[rows] + sn * a.width[rows])
        half_w = 0.5 * (sn * a.length[rows] + c * a.width[rows])
        still = (a.behaviour[rows] == Behaviour.STILL) | (a.behaviour[rows] == Behaviour.WRECK)
        return {
            "row": rows,
            "s": s,
            "d": d,
            "half_l": half_l,
            "half_w": half_w,
            "v_along": a.speed[rows] * np.cos(yaw),
            "still": still & (a.kind[rows] != Kind.PEDESTRIAN),
            "oncoming": (a.behaviour[rows] == Behaviour.IDM) & (np.cos(yaw) < -0.5),
            "walking": a.behaviour[rows] == Behaviour.WALKER,
            "heading_cos": np.cos(yaw),
            "lateral_speed": a.speed[rows] * np.sin(yaw),
        }

    def _offset(self, s: np.ndarray, shift: float) -> np.ndarray:
        out = np.full(s.shape, shift)
        if self.bypass is not None:
            b0, b1 = self.bypass
            ramp_in = np.clip((s - (b0 - RAMP_IN)) / RAMP_IN, 0, 1)
            ramp_out = np.clip(((b1 + RAMP_OUT) - s) / RAMP_OUT, 0, 1)
            out = out + self.cfg.bypass_offset_m * np.minimum(ramp_in, ramp_out)
        return out

    def _leader(self, world: World, objs: dict[str, np.ndarray], s0: float, offsets) -> tuple[float, float]:
        """Gap (m, bumper to bumper) and speed along the route of the nearest corridor blocker."""
        if objs["row"].size == 0:
            return np.inf, 0.0
        assert world.ego is not None
        half_w_ego = 0.5 * float(world.actors.width[world.ego])
        half_l_ego = 0.5 * float(world.actors.length[world.ego])
        off = offsets(objs["s"])
        reach = half_w_ego + objs["half_w"] + np.where(objs["still"], STANDING_MARGIN, CORRIDOR_MARGIN)
        inside = np.abs(objs["d"] - off) < reach
        if self.cfg.foresight:  # where walking pedestrians will be in 3 s
            d_pred = objs["d"] + np.where(objs["walking"], objs["lateral_speed"] * 3.0, 0.0)
            crosses = np.sign(objs["d"] - off) != np.sign(d_pred - off)
            inside |= objs["walking"] & (crosses | (np.abs(d_pred - off) < reach))
        ahead = objs["s"] - objs["half_l"] > s0 + half_l_ego - 0.5
        block = inside & ahead & (objs["s"] < s0 + LOOK_AHEAD)
        if not block.any():
            return np.inf, 0.0
        i = int(np.argmin(np.where(block, objs["s"], np.inf)))
        gap = float(objs["s"][i] - objs["half_l"][i] - s0 - half_l_ego)
        return max(gap, 0.0), float(max(objs["v_along"][i], 0.0))

    def _invading_shift(self, world: World, objs: dict[str, np.ndarray], s0: float) -> float:
        """Move right, away from oncoming cars over the centre line, as far as the room to the
        nearest standing object on the right (a fence, a parked car) allows, and at most
        ``MAX_MAKE_ROOM_M``."""
        if objs["row"].size == 0 or not self.cfg.bypass:
            return 0.0
        assert world.ego is not None
        half_w_ego = 0.5 * float(world.actors.width[world.ego])
        window = (objs["s"] > s0 - 5) & (objs["s"] < s0 + 35)
        near = objs["oncoming"] & window & (objs["d"] > 0)
        if not near.any():
            return 0.0
        intrusion = half_w_ego + CORRIDOR_MARGIN - (objs["d"][near] - objs["half_w"][near])
        return -float(np.clip(intrusion.max(), 0.0, self._room_right(objs, window, half_w_ego)))

    def _room_right(self, objs: dict[str, np.ndarray], window: np.ndarray, half_w_ego: float) -> float:
        """How far right the path may move before its corridor touches a standing object on
        the right along ``window`` (so ``_leader`` does not then stop for that object)."""
        right = objs["still"] & window & (objs["d"] < 0)
        if not right.any():
            return MAX_MAKE_ROOM_M
        inner_edge = np.min(-objs["d"][right] - objs["half_w"][right])
        return float(np.clip(inner_edge - half_w_ego - STANDING_MARGIN - 0.05, 0.0, MAX_MAKE_ROOM_M))

    def _maybe_start_bypass(
        self, world: World, objs: dict[str, np.ndarray], s0: float, cruise: float
    ) -> None:
        assert world.route is not None and world.ego is not None
        half_w = 0.5 * float(world.actors.width[world.ego])
        block = objs["still"] & (np.abs(objs["d"]) < half_w + objs["half_w"] + CORRIDOR_MARGIN)
        block &= objs["s"] > s0
        if not block.any():
            return
        first = float(np.min(objs["s"][block] - objs["half_l"][block]))
        if not world.route.in_bypass(first):
            return
        # the obstacle group: blockers that follow each other with less than 15 m between
        order = np.argsort(objs["s"][block])
        starts = (objs["s"][block] - objs["half_l"][block])[order]
        ends = (objs["s"][block] + objs["half_l"][block])[order]
        end = float(ends[0])
        for s_start, s_end in zip(starts[1:], ends[1:], strict=True):
            if s_start - end > 15.0:
                break
            end = max(end, float(s_end))
        start = first - 3.0
        v_pass = min(cruise, 8.0)
        duration = (end + RAMP_OUT + 5.0 - s0) / max(v_pass, 1.0) + self.cfg.gap_margin_s
        onc = objs["oncoming"] & (objs["s"] > s0 - 10.0)
        if onc.any():
            arrive = objs["s"][onc] - objs["half_l"][onc] - np.maximum(-objs["v_along"][onc], 0.0) * duration
            if np.any(arrive < end + RAMP_OUT + self.cfg.gap_margin_m):
                return  # oncoming traffic would meet us in the other lane: wait
        # nothing else may stand in the other lane along the manoeuvre
        other = np.abs(objs["d"] - self.cfg.bypass_offset_m) < half_w + objs["half_w"] + CORRIDOR_MARGIN
        other &= (objs["s"] > s0) & (objs["s"] < end + RAMP_OUT) & ~onc
        if other.any():
            return
        self.bypass = (start, end)

    def _rule_stop(self, world: World, s0: float, v: float) -> float:
        """Gap to the nearest stop line the ego must stop at (red/yellow light, stop sign not
        yet stopped at, or a junction an emergency vehicle is about to cross)."""
        rules = world.rules
        if rules is None or rules.line_s.size == 0:
            return np.inf
        assert world.ego is not None
        e = world.ego
        half_l = 0.5 * float(world.actors.length[e])
        best = np.inf
        for k in np.flatnonzero(rules.line_on_route):
            lane = rules.line_lane[k]
            if abs(world._r[e, lane]) > 3.0:
                continue
            gap = float(rules.line_s[k] - world._s[e, lane] - half_l)
            # A stop sign not yet stopped at binds until the ego's centre is past the line (where
            # the rule is judged), so a driver that overshoots the stop point is told to stop
            # now, not to go; anything else counts as passed once the front is 1 m beyond.
            unstopped_sign = not rules.line_is_light[k] and k not in self.stopped_lines
            passed_at = -half_l - 0.5 if unstopped_sign else -1.0
            if gap < passed_at or gap > LOOK_AHEAD:
                continue
            must_stop = False
            if rules.line_is_light[k]:
                state = rules.lights[k]
                must_stop = state == Light.RED or (state == Light.YELLOW and gap > v * v / (2 * B_COMF))
            elif k not in self.stopped_lines:
                if v < 0.08 and gap < 3.5:
                    self.stopped_lines.add(int(k))
                else:
                    must_stop = True
            if not must_stop and rules.connectors.size and gap < 25.0:
                must_stop = self._junction_busy(world, int(lane))
            if must_stop:  # a standing obstacle just past the line: IDM's jam gap stops us ~1 m before it
                best = min(best, max(gap + JAM - 1.0, 0.0))
        return best

    @staticmethod
    def _junction_busy(world: World, line_lane: int) -> bool:
        """Whether a car inside the junction, or granted to enter it, or an emergency vehicle
        within 50 m of its line, holds a connector that crosses the ego's."""
        rules, route = world.rules, world.route
        assert rules is not None and route is not None
        a = world.actors
        if line_lane not in route.lanes or route.lanes.index(line_lane) + 1 >= len(route.lanes):
            return False
        mine = route.lanes[route.lanes.index(line_lane) + 1]
        held = [int(conn) for row, conn in rules.grants.items() if a.alive[row]]
        inside = a.alive & rules.is_connector[a.lane] & (np.arange(len(a)) != world.ego)
        held += [int(lane) for lane in a.lane[inside & a.solid]]
        for row in np.flatnonzero(a.alive & (a.kind == Kind.EMERGENCY_CAR) & (a.next_lane >= 0)):
            line = rules.line_of_lane[a.lane[row]]
            if line >= 0 and rules.line_s[line] - world._s[row, rules.line_lane[line]] < 50.0:
                held.append(int(a.next_lane[row]))
        return any(conn == mine or rules._conflicting(mine, conn) for conn in held)

    @staticmethod
    def _trigger_speed(world: World, s0: float) -> float:
        """A speed from which the ego can stop short of where a not yet fired pedestrian or
        cut-in trigger will put its actor, read from the scenario's rules (privileged)."""
        rules = world.rules
        if rules is None:
            return np.inf
        best = np.inf
        pending: list[tuple[float, float]] = []
        for fire_at, trigger_m, fired in (
            *zip(
                rules.crossing_trigger_s,
                [c.trigger_m for c in rules.spec.crossings],
                rules.crossing_started,
                strict=True,
            ),
            *zip(
                rules.cut_in_trigger_s,
                [c.trigger_m for c in rules.spec.cut_ins],
                rules.cut_in_started,
                strict=True,
            ),
        ):
            if not fired:
                pending.append((fire_at, trigger_m))
        for trigger_s, trigger_m in pending:
            ahead = trigger_s - s0  # to the point where it fires
            if -1.0 < ahead < 40.0:
                room = max(trigger_m - TRIGGER_SPEED_MARGIN_M, 0.0)
                best = min(best, float(np.sqrt(2 * B_COMF * room)))
        return best

    def _emergency_behind(self, world: World, s0: float) -> bool:
        assert world.route is not None
        a = world.actors
        for row in np.flatnonzero(a.alive & (a.kind == Kind.EMERGENCY_CAR)):
            _, s, dist = world.route.project(a.position[row], 0, window=10**9)
            if dist < 6.0 and 0 < s0 - s < 90.0:
                return True
        return False


def _idm(v: float, v0: float, gap: float, v_front: float) -> float:
    free = A_MAX * (1 - (max(v, 0.0) / max(v0, 0.1)) ** 4)
    if not np.isfinite(gap):
        return free
    s_star = JAM + v * TIME_GAP + v * (v - v_front) / (2 * np.sqrt(A_MAX * B_COMF))
    return float(free - A_MAX * (max(s_star, 0.0) / max(gap, 0.1)) ** 2)


def _shifted(route, s: np.ndarray, offset: np.ndarray) -> np.ndarray:
    pts = route.sample(s)
    ahead = route.sample(s + 0.5)
    tangent = ahead - pts
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    return pts + offset[:, None] * np.stack([-tangent[:, 1], tangent[:, 0]], -1)
