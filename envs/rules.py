"""Rule-bearing actors: traffic lights, stop signs, pedestrians, emergency vehicles, triggers,
and junction right of way for traffic.

A scene describes them with a ``RuleSpec`` (plain data); the world turns it into ``Rules``,
which acts at three points of every tick:

- ``before_traffic``: light phases, triggers (a pedestrian starts crossing, a parked car
  pulls out), traffic making way for emergency vehicles, and the junction grants;
- ``traffic_limits``: per traffic car, an acceleration cap (IDM against a standing obstacle
  at a stop line it may not pass), a lateral offset (making way) and the emergency
  vehicles' narrow-passing flag, all fed to ``traffic.decide``;
- ``ego_events``: red lights run, stop signs not stopped at, failures to yield to an
  emergency vehicle, scenario timeouts.

Definitions (CARLA Leaderboard 2.0, ``atomic_criteria.py``):

- red light: the ego crosses a stop line of its route while that line's light is red
  (``RunningRedLightTest``; yellow is no infraction);
- stop sign: the ego crosses a stop-sign line without having been below 0.1 m/s within the
  ``STOP_ZONE_M`` = 5 m before it (``RunningStopTest``: ``SPEED_THRESHOLD = 0.1``; CARLA's
  zone is the sign's trigger box, 4 m ``PROXIMITY_THRESHOLD``, we state 5 m);
- failure to yield: once an emergency vehicle is within 50 m behind the ego, the ego has
  ``YIELD_TIME_S`` = 10 s to let it pass; if the emergency vehicle is still behind then, the
  event fires (``YieldToEmergencyVehicleTest``: the scenario ends 10 s after the vehicle
  comes within its 50 m trigger distance and the agent fails if still ahead of it);
- scenario timeout: the ego entered a scenario zone and did not leave it within the zone's
  time (CARLA's ``ScenarioTimeout``; 240 s there, per zone here).

Junction right of way (highway-env's own yielding is weak): a traffic car may pass its stop
line only if its signal allows it (green; yellow when it cannot stop comfortably; a stop
sign once it has stopped) *and* the junction grants it its connector. A grant is given only
if no car inside or already granted holds a connector that crosses or merges with it,
nearest car first; it is released when the car leaves the connector. An emergency vehicle
ignores lights, and while one is within 50 m of its line no conflicting grant is given to
anyone else. Lights cycle per group with an all-red interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

import numpy as np
from highway_env.road.road import LaneIndex

from plantrl.envs.actors import BACKGROUND_TAG, Actors, Behaviour, Kind
from plantrl.envs.events import StepEvents
from plantrl.envs.lanes import LaneTable
from plantrl.envs.route import Route
from plantrl.envs.traffic import COMFORT_ACC_MAX, COMFORT_ACC_MIN, DISTANCE_WANTED, TIME_WANTED


class World(Protocol):
    """What the rules read and call of ``envs.world.World``; a protocol, so that the world
    can own its ``Rules`` without the two modules importing each other."""

    actors: Actors
    lanes: LaneTable
    route: Route | None
    ego: int | None
    t: float
    rng: np.random.Generator
    _s: np.ndarray  # (actors, lanes): arc length of each actor on each lane
    _r: np.ndarray  # (actors, lanes): lateral offset of each actor from each lane

    @property
    def route_s(self) -> float: ...

    def spawn_car(self, lane: LaneIndex, s: float, speed: float, tag: str) -> int: ...


# plain ints: comparing against IntEnum members goes through enum machinery each time
_IDM, _STILL, _WALKER, _SIGNAL = (
    int(b) for b in (Behaviour.IDM, Behaviour.STILL, Behaviour.WALKER, Behaviour.SIGNAL)
)
_EV = int(Kind.EMERGENCY_CAR)

STOP_ZONE_M = 5.0
YIELD_DISTANCE_M = 50.0
YIELD_TIME_S = 10.0
MAKE_WAY_DISTANCE_M = 60.0  # traffic this far ahead of an emergency vehicle makes way
MAKE_WAY_OFFSET_M = -1.5  # to the right
MAKE_WAY_SPEED = 0.4  # of its target speed
EMERGENCY_OFFSET_M = 1.2  # the emergency vehicle keeps left while passing
APPROACH_M = 40.0  # traffic this close to its stop line asks for a grant
TRAFFIC_STOPPED = 0.5  # m/s: traffic counts as stopped at a stop sign below this
CONFLICT_M = 3.5  # connector centrelines closer than this conflict (two 2 m cars + 1.5 m)
COMFORT_DECEL = 3.0  # m/s^2: a car that would need more to stop at a yellow line goes on


class Light(IntEnum):
    GREEN = 0
    YELLOW = 1
    RED = 2


@dataclass(frozen=True)
class LightCycle:
    """Fixed-time phases: each group in turn gets green, yellow, then all red."""

    green_s: float = 12.0
    yellow_s: float = 3.0
    all_red_s: float = 2.0
    groups: int = 2
    offset_s: float = 0.0

    def __post_init__(self) -> None:
        if min(self.green_s, self.yellow_s, self.all_red_s) < 0 or self.groups < 1:
            raise ValueError(f"LightCycle needs non-negative times and >= 1 group, got {self}")

    @property
    def period(self) -> float:
        return self.groups * (self.green_s + self.yellow_s + self.all_red_s)

    def state(self, group: int, t: float) -> Light:
        slot = self.green_s + self.yellow_s + self.all_red_s
        local = (t + self.offset_s - group * slot) % self.period
        if local < self.green_s:
            return Light.GREEN
        if local < self.green_s + self.yellow_s:
            return Light.YELLOW
        return Light.RED


@dataclass
class StopLine:
    lane: LaneIndex
    s: float  # on that lane
    kind: str  # "light" or "stop"
    group: int = 0
    row: int = -1  # the signal actor (token) standing at the line


@dataclass
class Crossing:
    """A pedestrian that walks from ``start`` to ``end`` at ``speed`` once the ego comes
    within ``trigger_m`` of the crossing (measured along the ego's route)."""

    row: int
    start: tuple[float, float]
    end: tuple[float, float]
    speed: float
    trigger_m: float


@dataclass
class CutIn:
    """A parked car that pulls out into ``lane`` once the ego comes within ``trigger_m`` of it
    (along the ego's route), then drives on as traffic at ``speed``."""

    row: int
    lane: LaneIndex
    speed: float
    trigger_m: float


@dataclass
class Zone:
    """A scenario zone along the ego's route: entered at ``s0``, passed at ``s1`` (lane-sequence
    coordinates: metres from the start of the route's first lane)."""

    s0: float
    s1: float
    timeout_s: float
    name: str = "scenario"


@dataclass
class Spawn:
    """New traffic entering at the start of ``lane``: a Poisson stream of ``per_minute`` cars
    at ``speed``, a car only when the first 20 m of the lane are clear."""

    lane: LaneIndex
    per_minute: float
    speed: float
    tag: str = BACKGROUND_TAG


@dataclass
class RuleSpec:
    stop_lines: list[StopLine] = field(default_factory=list)
    cycle: LightCycle = field(default_factory=LightCycle)
    crossings: list[Crossing] = field(default_factory=list)
    cut_ins: list[CutIn] = field(default_factory=list)
    zones: list[Zone] = field(default_factory=list)
    junction_connectors: list[LaneIndex] = field(default_factory=list)
    spawns: list[Spawn] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.stop_lines or self.crossings or self.cut_ins or self.zones or self.spawns)


class Rules:
    """The runtime side of a ``RuleSpec`` inside one world."""

    def __init__(self, spec: RuleSpec, world: World) -> None:
        self.spec = spec
        table = world.lanes
        self.line_lane = np.array([table.position_of[ln.lane] for ln in spec.stop_lines], dtype=np.int64)
        self.line_s = np.array([ln.s for ln in spec.stop_lines], dtype=float)
        self.line_is_light = np.array([ln.kind == "light" for ln in spec.stop_lines], dtype=bool)
        self.line_group = np.array([ln.group for ln in spec.stop_lines], dtype=np.int64)
        self.line_rows = np.array([ln.row for ln in spec.stop_lines], dtype=np.int64)
        self.lights = np.zeros(len(spec.stop_lines), dtype=np.int64)
        self.line_of_lane = np.full(table.n, -1, dtype=np.int64)
        self.line_of_lane[self.line_lane] = np.arange(len(spec.stop_lines))
        self.connectors = np.array([table.position_of[c] for c in spec.junction_connectors], dtype=np.int64)
        self.is_connector = np.zeros(table.n, dtype=bool)
        self.is_connector[self.connectors] = True
        self.conflict = _conflicts(world, self.connectors)
        self.grants: dict[int, int] = {}  # actor row -> connector lane row
        self.stopped_at_line: set[int] = set()  # traffic rows that stopped at their stop sign
        self.crossing_started = [False] * len(spec.crossings)
        self.cut_in_started = [False] * len(spec.cut_ins)
        self.crossing_trigger_s = [
            self._route_s(world, np.add(c.start, c.end) / 2) - c.trigger_m for c in spec.crossings
        ]
        self.cut_in_trigger_s = [
            self._route_s(world, world.actors.position[c.row]) - c.trigger_m for c in spec.cut_ins
        ]
        # ego bookkeeping
        self.ego_line_done = np.zeros(len(spec.stop_lines), dtype=bool)  # passed or stopped at
        self.ego_stopped_at = np.zeros(len(spec.stop_lines), dtype=bool)
        self.yield_since: dict[int, float] = {}
        self.yield_reported: set[int] = set()
        self.zone_entered: list[float | None] = [None] * len(spec.zones)
        self.zone_reported = [False] * len(spec.zones)
        self._ego_line_s_prev: np.ndarray | None = None
        self.way_offset = np.zeros(len(world.actors))  # m left, per actor, while making way
        self._update_lights(world.t)
        route_lanes = world.route.lanes if world.route is not None else []
        self.line_on_route = np.isin(self.line_lane, route_lanes)

    def _update_lights(self, t: float) -> None:
        for k in range(self.line_s.size):
            self.lights[k] = (
                self.spec.cycle.state(int(self.line_group[k]), t) if self.line_is_light[k] else Light.RED
            )

    @staticmethod
    def _route_s(world: World, point: np.ndarray) -> float:
        return np.inf if world.route is None else world.route.arc_length_of(point)

    def start_crossing(self, world: World, k: int) -> None:
        """Pedestrian ``k`` starts crossing now: its trigger fires it, and probes fire it by
        hand to picture a crossing from any ego position."""
        crossing = self.spec.crossings[k]
        self.crossing_started[k] = True
        world.actors.behaviour[crossing.row] = _WALKER
        world.actors.speed[crossing.row] = crossing.speed

    # ------------------------------------------------------------------ per tick
    def before_traffic(self, world: World, dt: float) -> None:
        a = world.actors
        t = world.t
        self._update_lights(t)
        ego_s = world.route_s if world.ego is not None else -np.inf
        for k, crossing in enumerate(self.spec.crossings):
            if not a.alive[crossing.row]:
                continue
            if not self.crossing_started[k] and ego_s >= self.crossing_trigger_s[k]:
                self.start_crossing(world, k)
        for k, cut in enumerate(self.spec.cut_ins):
            if (
                not self.cut_in_started[k]
                and ego_s >= self.cut_in_trigger_s[k]
                and a.behaviour[cut.row] == _STILL
            ):
                self.cut_in_started[k] = True
                lane = world.lanes.position_of[cut.lane]
                a.behaviour[cut.row] = _IDM
                a.lane[cut.row] = a.target_lane[cut.row] = lane
                a.target_speed[cut.row] = cut.speed
                a.lane_change[cut.row] = False
        for spawn in self.spec.spawns:
            if world.rng.random() < spawn.per_minute / 60.0 * dt:
                self._spawn(world, spawn)
        self._make_way(world)
        if self.connectors.size:
            self._choose_turns(world, world.rng)
            self._grant(world)

    @staticmethod
    def _spawn(world: World, spawn: Spawn) -> None:
        lane = world.lanes.position_of[spawn.lane]
        a = world.actors
        s, r = world._s[:, lane], world._r[:, lane]
        solid = a.alive & a.solid
        if np.any(solid & (s > -10.0) & (s < 20.0) & (np.abs(r) < 3.0)):
            return
        world.spawn_car(spawn.lane, 0.0, spawn.speed, spawn.tag)

    def walk(self, world: World, rows: np.ndarray, dt: float) -> None:
        """Move walking pedestrians along their crossing; at its end they stand still."""
        a = world.actors
        for k, crossing in enumerate(self.spec.crossings):
            row = crossing.row
            if not self.crossing_started[k] or a.behaviour[row] != _WALKER:
                continue
            end = np.asarray(crossing.end, dtype=float)
            delta = end - a.position[row]
            dist = float(np.hypot(delta[0], delta[1]))
            step = crossing.speed * dt
            if dist <= step:
                a.position[row] = end
                a.speed[row] = 0.0
                a.behaviour[row] = _STILL
            else:
                a.position[row] += delta / dist * step
                a.heading[row] = float(np.arctan2(delta[1], delta[0]))

    def traffic_limits(
        self, world: World, idm_rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(acceleration cap, making-way lateral offset, narrow flag, blind flag) per IDM row.
        An emergency vehicle at a junction (on an approach with a stop line, or inside) is
        blind to the ego: it takes priority as CARLA's scripted adversary does."""
        a = world.actors
        cap = np.full(idm_rows.size, np.inf)
        if self.line_s.size:
            line = self.line_of_lane[a.lane[idm_rows]]
            has = line >= 0
            for k in np.flatnonzero(has):
                row = int(idm_rows[k])
                ln = int(line[k])
                s = world._s[row, self.line_lane[ln]]
                gap = self.line_s[ln] - s
                if gap < -1.0 or self.may_pass(world, row, ln, gap):
                    continue
                cap[k] = _idm_to_standstill(float(a.speed[row]), float(a.target_speed[row]), gap)
        narrow = a.kind[idm_rows] == _EV
        lanes = a.lane[idm_rows]
        at_junction = self.is_connector[lanes] | (
            (self.line_of_lane[lanes] >= 0) & (self.connectors.size > 0)
        )
        return cap, self.way_offset[idm_rows], narrow, narrow & at_junction

    def may_pass(self, world: World, row: int, line: int, gap: float) -> bool:
        """At a junction a car passes its line only with a grant (a grant commits it);
        elsewhere when its signal allows."""
        if self.connectors.size:
            return row in self.grants
        return self.signal_allows(world, row, line, gap)

    def signal_allows(self, world: World, row: int, line: int, gap: float) -> bool:
        a = world.actors
        if a.kind[row] == _EV:
            return True
        if self.line_is_light[line]:
            state = self.lights[line]
            v = float(a.speed[row])
            can_stop = gap > v * v / (2 * COMFORT_DECEL)
            return not (state == Light.RED or (state == Light.YELLOW and can_stop))
        if row in self.stopped_at_line:
            return True
        if a.speed[row] < TRAFFIC_STOPPED and gap < STOP_ZONE_M + 3.0:
            self.stopped_at_line.add(row)
            return True
        return False

    # ------------------------------------------------------------------ traffic rules
    def _make_way(self, world: World) -> None:
        """Traffic within 60 m ahead of an emergency vehicle on its lane pulls right and slows;
        the emergency vehicle keeps left while something is ahead of it."""
        a = world.actors
        self.way_offset = np.zeros(len(a))
        ev = np.flatnonzero(a.alive & (a.kind == _EV) & (a.behaviour == _IDM))
        traffic = a.alive & (a.behaviour == _IDM) & (a.kind != _EV)
        yielding = np.zeros(len(a), dtype=bool)
        for e in ev:
            lane = a.lane[e]
            ahead = world._s[:, lane] - world._s[e, lane]
            near = traffic & (ahead > 0) & (ahead < MAKE_WAY_DISTANCE_M) & (np.abs(world._r[:, lane]) < 3.0)
            yielding |= near
            if near.any() or self._ego_ahead(world, int(e)):
                self.way_offset[e] = EMERGENCY_OFFSET_M
        self.way_offset[yielding] = MAKE_WAY_OFFSET_M
        a.speed_factor[traffic] = np.where(yielding[traffic], MAKE_WAY_SPEED, 1.0)

    @staticmethod
    def _ego_ahead(world: World, ev: int) -> bool:
        if world.ego is None:
            return False
        lane = world.actors.lane[ev]
        d = world._s[world.ego, lane] - world._s[ev, lane]
        return bool(0 < d < MAKE_WAY_DISTANCE_M and abs(world._r[world.ego, lane]) < 3.0)

    def _choose_turns(self, world: World, rng: np.random.Generator) -> None:
        """A car that enters a junction approach lane picks its connector at random."""
        a = world.actors
        rows = np.flatnonzero(a.alive & (a.behaviour == _IDM) & (a.next_lane < 0))
        for row in rows:
            lane = int(a.target_lane[row])
            options = [s for s in world.lanes.successors[lane] if self.is_connector[s]]
            if options and self.line_of_lane[lane] >= 0:
                a.next_lane[row] = options[int(rng.integers(len(options)))]

    def _grant(self, world: World) -> None:
        a = world.actors
        # release: the car is gone or has left its connector for the exit lane
        for row, conn in list(self.grants.items()):
            lane = int(a.lane[row])
            if not a.alive[row] or (
                lane != conn and not self.is_connector[lane] and self.line_of_lane[lane] < 0
            ):
                del self.grants[row]
                self.stopped_at_line.discard(row)
        held = set(self.grants.values())
        inside = np.flatnonzero(a.alive & self.is_connector[a.lane] & (a.behaviour != _SIGNAL))
        held |= {int(a.lane[r]) for r in inside if r != world.ego}
        # traffic waits for an ego inside the junction; an emergency vehicle does not
        ego_held = {int(a.lane[world.ego])} if world.ego is not None and world.ego in inside else set()
        # emergency vehicles near their line reserve their connector
        reserved: set[int] = set()
        waiting: list[tuple[float, int, int]] = []
        for row in map(int, np.flatnonzero(a.alive & (a.behaviour == _IDM) & (a.next_lane >= 0))):
            if row in self.grants:
                continue
            line = self.line_of_lane[a.lane[row]]
            if line < 0:
                continue
            gap = self.line_s[line] - world._s[row, self.line_lane[line]]
            if gap > APPROACH_M:
                continue
            if a.kind[row] == _EV and gap < YIELD_DISTANCE_M:
                reserved.add(int(a.next_lane[row]))
            waiting.append((0.0 if a.kind[row] == _EV else gap, int(row), int(line)))
        # only the first car of each approach may be granted: the ones behind follow it later
        first: dict[int, tuple[float, int, int]] = {}
        for item in waiting:
            if item[2] not in first or item[0] < first[item[2]][0]:
                first[item[2]] = item
        waiting = list(first.values())
        ego_conn = self._ego_request(world)
        if ego_conn is not None:  # an ego waiting at its line with right of way goes next
            reserved.add(ego_conn)
        for _, row, line in sorted(waiting):
            conn = int(a.next_lane[row])
            is_ev = a.kind[row] == _EV
            blockers = held if is_ev else held | ego_held | (reserved - {conn})
            if any(self._conflicting(conn, other) for other in blockers):
                continue
            gap = self.line_s[line] - world._s[row, self.line_lane[line]]
            if not self.signal_allows(world, row, line, gap):
                continue
            self.grants[row] = conn
            held.add(conn)

    def _ego_request(self, world: World) -> int | None:
        """The connector of an ego within 10 m of its stop line while its light is green or it
        has stopped at its stop sign: traffic then gives way to it, first come, first served."""
        if world.ego is None or world.route is None:
            return None
        e = world.ego
        lane = int(world.actors.lane[e])
        line = self.line_of_lane[lane]
        if line < 0 or lane not in world.route.lanes:
            return None
        k = world.route.lanes.index(lane)
        if k + 1 >= len(world.route.lanes) or self.line_s[line] - world._s[e, lane] > 10.0:
            return None
        allowed = self.lights[line] == Light.GREEN if self.line_is_light[line] else self.ego_stopped_at[line]
        return int(world.route.lanes[k + 1]) if allowed else None

    def _conflicting(self, a: int, b: int) -> bool:
        ia = np.flatnonzero(self.connectors == a)
        ib = np.flatnonzero(self.connectors == b)
        return bool(ia.size and ib.size and self.conflict[ia[0], ib[0]])

    # ------------------------------------------------------------------ ego
    def ego_events(self, world: World, events: StepEvents) -> None:
        assert world.ego is not None and world.route is not None
        a = world.actors
        e = world.ego
        t = world.t
        on_route = self.line_on_route
        if self.line_s.size:
            s_now = world._s[e, self.line_lane]
            near = on_route & (np.abs(world._r[e, self.line_lane]) < 3.0)
            prev = self._ego_line_s_prev if self._ego_line_s_prev is not None else s_now
            slow = a.speed[e] < 0.1
            in_zone = near & (s_now > self.line_s - STOP_ZONE_M) & (s_now <= self.line_s + 0.5)
            self.ego_stopped_at |= in_zone & slow
            crossed = near & (prev < self.line_s) & (s_now >= self.line_s) & ~self.ego_line_done
            for line in map(int, np.flatnonzero(crossed)):
                self.ego_line_done[line] = True
                if self.line_is_light[line] and self.lights[line] == Light.RED:
                    events.red_lights.append({"t": t, "line": line})
                elif not self.line_is_light[line] and not self.ego_stopped_at[line]:
                    events.stop_signs.append({"t": t, "line": line})
            self._ego_line_s_prev = s_now
        # emergency vehicles behind the ego
        ego_s = world.route_s
        for ev in map(int, np.flatnonzero(a.alive & (a.kind == _EV))):
            _, ev_s, dist = world.route.project(a.position[ev], 0, window=10**9)
            behind = dist < 6.0 and ego_s - ev_s > 0
            if ev in self.yield_reported:
                continue
            if behind and ego_s - ev_s < YIELD_DISTANCE_M and ev not in self.yield_since:
                self.yield_since[ev] = t
            start = self.yield_since.get(ev)
            if start is not None and t - start >= YIELD_TIME_S:
                if behind:
                    events.failed_to_yield.append({"t": t, "emergency_id": int(a.id[ev])})
                self.yield_reported.add(ev)
        seq_s = world.route.sequence_s(ego_s)
        for k, zone in enumerate(self.spec.zones):
            if self.zone_reported[k]:
                continue
            if self.zone_entered[k] is None and seq_s >= zone.s0:
                self.zone_entered[k] = t
            entered = self.zone_entered[k]
            if seq_s >= zone.s1:
                self.zone_reported[k] = True
            elif entered is not None and t - entered > zone.timeout_s:
                events.scenario_timeouts.append({"t": t, "zone": zone.name})
                self.zone_reported[k] = True

    def signal_visible(self, world: World) -> np.ndarray:
        """Per stop line: shown to the planner (on the ego's route, ahead, and red or yellow
        for a light, not yet stopped at for a stop sign)."""
        if not self.line_s.size or world.ego is None or world.route is None:
            return np.zeros(self.line_s.size, dtype=bool)
        e = world.ego
        on_route = self.line_on_route
        ahead = world._s[e, self.line_lane] < self.line_s + 0.5
        relevant = on_route & ahead & ~self.ego_line_done
        light_on = self.line_is_light & (self.lights != Light.GREEN)
        stop_pending = ~self.line_is_light & ~self.ego_stopped_at
        return relevant & (light_on | stop_pending)


def _idm_to_standstill(speed: float, target: float, gap: float) -> float:
    """IDM acceleration against a standing car whose rear is at the stop line (so the car
    stops with its front about 2.5 m short of the line, as behind a queue)."""
    d = max(gap + 2.5, 0.1)
    target = max(target, 0.1)
    free = COMFORT_ACC_MAX * (1 - (max(speed, 0) / target) ** 4)
    s_star = (
        DISTANCE_WANTED / 2
        + speed * TIME_WANTED
        + speed * speed / (2 * np.sqrt(-COMFORT_ACC_MAX * COMFORT_ACC_MIN))
    )
    return float(free - COMFORT_ACC_MAX * (s_star / d) ** 2)


def _conflicts(world: World, connectors: np.ndarray) -> np.ndarray:
    """Connector pairs that cross or merge: their centrelines come within ``CONFLICT_M``, other
    than two connectors leaving the same lane (those share a start, and IDM keeps them apart)."""
    n = connectors.size
    out = np.zeros((n, n), dtype=bool)
    if n == 0:
        return out
    table = world.lanes
    samples = []
    for lane in connectors:
        s = np.linspace(0.0, table.length[lane], 25)
        samples.append(table.position(np.full(s.shape, lane), s, np.zeros_like(s)))
    starts = [table.index[lane][0] for lane in connectors]
    for i in range(n):
        for j in range(i + 1, n):
            if starts[i] == starts[j]:
                continue
            d = np.linalg.norm(samples[i][:, None, :] - samples[j][None, :, :], axis=-1)
            out[i, j] = out[j, i] = bool(d.min() < CONFLICT_M)
    return out
