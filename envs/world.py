"""The object-level driving world: highway-env's road network, our actors as arrays.

One ``World.tick`` is one 20 Hz simulation step:

1. traffic decides (vectorised IDM/MOBIL, ``traffic.decide``) on the state at the start of
   the tick, as highway-env's ``Road.act`` does for every vehicle before any moves;
2. the ego applies steer/throttle/brake through its own bicycle model; traffic integrates
   highway-env's slip-angle model; wrecks brake to a stop;
3. lanes are re-assigned (closest lane with heading, highway-env's rule) for actors that moved;
4. contacts are found and resolved along the minimum-translation vector; hit actors become
   wrecks and are removed ``despawn_s`` later; the ego keeps full control, always;
5. the ego's route progress, off-route driving and infractions become events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from highway_env.road.road import LaneIndex, RoadNetwork

from plantrl.envs.actors import BACKGROUND_TAG, Actors, Behaviour, Kind, ObjectClass
from plantrl.envs.contact import candidate_pairs, find_contacts, remove_inward_speed
from plantrl.envs.controllers import Control, EgoModelConfig, ego_step
from plantrl.envs.events import Contact, EventConfig, EventTracker, StepEvents, route_timeout_s
from plantrl.envs.lanes import LaneTable
from plantrl.envs.placement import add_car, add_static
from plantrl.envs.route import Route
from plantrl.envs.rules import Rules, RuleSpec
from plantrl.envs.traffic import Candidates, ConnectedLanes, decide, integrate

SIM_DT = 0.05  # s, 20 Hz
# plain ints: comparing arrays against IntEnum members goes through enum machinery each time
_EGO, _IDM, _STILL, _WRECK, _WALKER = (
    int(b) for b in (Behaviour.EGO, Behaviour.IDM, Behaviour.STILL, Behaviour.WRECK, Behaviour.WALKER)
)
_LAYOUT = int(ObjectClass.LAYOUT)
_VEHICLE, _EMERGENCY = int(ObjectClass.VEHICLE), int(ObjectClass.EMERGENCY)
FOLLOW_ROAD_MARGIN = 2.5  # highway-env switches lanes VEHICLE_LENGTH / 2 before the end
LEAVE_MARGIN = 5.0  # traffic past the end of a dead-end lane by this much leaves the world
OUT_OF_LANE_MARGIN = 0.5  # CARLA's ALLOWED_OUT_DISTANCE


@dataclass(frozen=True)
class WorldConfig:
    despawn_s: float = 10.0
    ego: EgoModelConfig = field(default_factory=EgoModelConfig)
    events: EventConfig = field(default_factory=EventConfig)

    def __post_init__(self) -> None:
        if not np.isfinite(self.despawn_s) or self.despawn_s < 0:
            raise ValueError(f"WorldConfig.despawn_s must be >= 0, got {self.despawn_s!r}")


@dataclass
class _Rows:
    alive: np.ndarray  # alive bodies (signals excluded): what contact considers
    idm: np.ndarray
    walker: np.ndarray
    wreck: np.ndarray
    traffic_and_wrecks: np.ndarray
    candidates: np.ndarray  # rows traffic reacts to: alive, not layout
    candidate_is_vehicle: np.ndarray
    candidate_is_car_body: np.ndarray  # cars of any behaviour (parked, wrecked, the ego): CARLA's vehicles
    idm_slot: np.ndarray  # position of each IDM row among the candidates

    @classmethod
    def of(cls, a: Actors) -> _Rows:
        idm = np.flatnonzero(a.alive & (a.behaviour == _IDM))
        wreck = np.flatnonzero(a.alive & (a.behaviour == _WRECK))
        walker = np.flatnonzero(a.alive & (a.behaviour == _WALKER))
        candidates = np.flatnonzero(a.alive & a.solid & (a.cls != _LAYOUT))
        slot = np.full(len(a), -1)
        slot[candidates] = np.arange(candidates.size)
        b = a.behaviour[candidates]
        return cls(
            alive=np.flatnonzero(a.alive & a.solid),
            idm=idm,
            walker=walker,
            wreck=wreck,
            traffic_and_wrecks=np.concatenate([idm, wreck]),
            candidates=candidates,
            candidate_is_vehicle=(b == _IDM) | (b == _EGO),
            candidate_is_car_body=np.isin(a.cls[candidates], (_VEHICLE, _EMERGENCY)),
            idm_slot=slot[idm],
        )


class World:
    """Actors on a road network. The ego, if any, is the row whose behaviour is EGO."""

    def __init__(
        self,
        network: RoadNetwork,
        actors: Actors,
        route: Route | None = None,
        cfg: WorldConfig | None = None,
        rules: RuleSpec | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.cfg = cfg or WorldConfig()
        self.network = network
        self.lanes = LaneTable.from_network(network)
        self.connected = ConnectedLanes(self.lanes)
        self.actors = actors
        self.route = route
        self.t = 0.0
        self.traffic_collisions = 0
        egos = np.flatnonzero(actors.behaviour == Behaviour.EGO)
        if egos.size > 1:
            raise ValueError(f"a world has at most one ego, got {egos.size}")
        self.ego: int | None = int(egos[0]) if egos.size else None
        if self.ego is not None and route is None:
            raise ValueError("a world with an ego needs a route")
        n = len(actors)
        self._s = np.zeros((n, self.lanes.n))
        self._r = np.zeros((n, self.lanes.n))
        rows = np.arange(n)
        self._update_coordinates(rows, with_lanes=True)
        self.tracker: EventTracker | None = None
        self._background = np.zeros(0, dtype=bool)
        self._route_hint = 0
        self._rows_key = b""
        self._rows_cache: _Rows | None = None
        self._ego_route_key: tuple[float, float, int] | None = None
        self._ego_route_value = (0, 0.0, 0.0)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        if route is not None:
            timeout = route_timeout_s(self.cfg.events, route.s, route.speed_limit)
            self.tracker = EventTracker(self.cfg.events, route.length, timeout)
            self._allowed_lanes = np.zeros(self.lanes.n, dtype=bool)
            self._allowed_lanes[route.lanes] = True
            self._bypass_lanes = self._adjacent_lanes(route.lanes)
            if self.ego is not None:
                self._route_hint, _, _ = route.project(actors.position[self.ego], 0, window=10**9)
        # rule-bearing actors last: they measure trigger distances along the ego's route
        has_emergency = bool(np.any(actors.kind == Kind.EMERGENCY_CAR))
        if rules is None and has_emergency:
            rules = RuleSpec()
        self.rules = Rules(rules, self) if rules is not None and (has_emergency or not rules.empty) else None

    # ------------------------------------------------------------------ geometry
    def _update_coordinates(self, rows: np.ndarray, with_lanes: bool) -> None:
        if rows.size == 0:
            return
        a = self.actors
        s, r = self.lanes.local(a.position[rows])
        self._s[rows], self._r[rows] = s, r
        if with_lanes:
            a.lane[rows] = self.lanes.closest(s, r, a.heading[rows])
            fresh = rows[a.target_lane[rows] < 0]
            a.target_lane[fresh] = a.lane[fresh]

    def _adjacent_lanes(self, route_lanes: list[int]) -> np.ndarray:
        """Lanes beside the route's lanes (either direction): allowed inside bypass zones."""
        table = self.lanes
        out = np.zeros(table.n, dtype=bool)
        mids = table.position(np.arange(table.n), table.length / 2, np.zeros(table.n))
        s, r = table.local(mids)
        for lane in route_lanes:
            near = (np.abs(r[:, lane]) <= 1.25 * table.width[lane]) & (s[:, lane] >= 0)
            near &= s[:, lane] <= table.length[lane]
            out |= near
        out[route_lanes] = False
        return out

    # ------------------------------------------------------------------ stepping
    def tick(self, control: Control | None, events: StepEvents | None = None) -> None:
        """Advance one 20 Hz step. ``control`` drives the ego (ignored without one)."""
        a = self.actors
        dt = SIM_DT
        if self.rules is not None:
            self.rules.before_traffic(self, dt)
        rows = self._rows()
        if rows.idm.size and self._follow_road(rows.idm):
            rows = self._rows()
        idm_rows, wreck_rows = rows.idm, rows.wreck
        steering = np.zeros(0)
        acceleration = np.zeros(0)
        if idm_rows.size:
            cand_rows = rows.candidates
            cand = Candidates(
                rows=cand_rows,
                position=a.position[cand_rows],
                heading=a.heading[cand_rows],
                speed=a.speed[cand_rows],
                is_vehicle=rows.candidate_is_vehicle,
                lane=a.lane[cand_rows],
                target_speed=a.target_speed[cand_rows] * a.speed_factor[cand_rows],
                s=self._s[cand_rows],
                r=self._r[cand_rows],
                speed_limit=np.where(
                    a.exempt_limit[cand_rows], np.inf, self.lanes.speed_limit[a.lane[cand_rows]]
                ),
                width=a.width[cand_rows],
            )
            cap = narrow = blind = None
            offset = a.lat_offset[idm_rows]  # a car's own offset (e.g. cutting over the centre line)
            if self.rules is not None:
                cap, way_offset, narrow, blind = self.rules.traffic_limits(self, idm_rows)
                cand.is_ego = cand_rows == self.ego
                offset = offset + way_offset
            decision = decide(
                cand,
                self.lanes,
                self.connected,
                rows.idm_slot,
                a.target_lane[idm_rows],
                a.timer[idm_rows],
                a.delta[idm_rows],
                a.lane_change[idm_rows],
                lat_offset=offset if offset.any() else None,
                acc_cap=cap,
                narrow=narrow,
                blind=blind,
                checks_path=a.checks_path[idm_rows],
                path_seen=rows.candidate_is_car_body,
            )
            a.target_lane[idm_rows] = decision.target_lane
            a.timer[idm_rows] = decision.timer
            steering, acceleration = decision.steering, decision.acceleration

        # integrate: traffic and wrecks with highway-env's model, the ego with its own
        moved = rows.traffic_and_wrecks
        if moved.size:
            steer = np.concatenate([steering, np.zeros(wreck_rows.size)])
            # unlike highway-env, traffic never reverses: IDM braking hard at a standstill would
            # otherwise back cars up, and highway-env's lateral controller is unstable backwards
            acceleration = np.maximum(acceleration, -np.maximum(a.speed[idm_rows], 0.0) / dt)
            acc = np.concatenate([acceleration, -a.speed[wreck_rows]])  # highway-env's crash brake
            a.steering[moved], a.acceleration[moved] = steer, acc
            pos, head, speed = integrate(a.position[moved], a.heading[moved], a.speed[moved], steer, acc, dt)
            a.position[moved], a.heading[moved], a.speed[moved] = pos, head, speed
            a.timer[idm_rows] += dt
        if rows.walker.size:
            assert self.rules is not None, "walkers belong to a RuleSpec crossing"
            self.rules.walk(self, rows.walker, dt)
            moved = np.concatenate([moved, rows.walker])
        ego_moved = 0.0
        if self.ego is not None and control is not None:
            e = self.ego
            before = a.position[e].copy()
            a.position[e], a.heading[e], a.speed[e] = ego_step(
                self.cfg.ego, a.position[e], float(a.heading[e]), float(a.speed[e]), control, dt
            )
            a.steering[e] = control.steer
            ego_moved = float(np.linalg.norm(a.position[e] - before))
            moved = np.append(moved, e)

        contacts = self._resolve_contacts(moved)
        if moved.size:
            self._update_coordinates(moved, with_lanes=True)
        self.t += dt
        self._despawn()
        if self.ego is not None and events is not None:
            self._ego_events(events, ego_moved, contacts)
            if self.rules is not None:
                self.rules.ego_events(self, events)

    def _rows(self) -> _Rows:
        """Row groups by behaviour; recomputed only when an actor changes behaviour or leaves."""
        a = self.actors
        key = a.alive.tobytes() + a.behaviour.tobytes()
        if key != self._rows_key:
            self._rows_cache = _Rows.of(a)
            self._rows_key = key
        assert self._rows_cache is not None
        return self._rows_cache

    def _follow_road(self, rows: np.ndarray) -> bool:
        """highway-env's ``follow_road``: switch the target lane near its end (rare, so Python).
        Returns whether a car left the world."""
        a = self.actors
        t = a.target_lane[rows]
        s_t = self._s[rows, t]
        near_end = s_t > self.lanes.length[t] - FOLLOW_ROAD_MARGIN
        if not near_end.any():
            return False
        left = False
        for row in rows[near_end]:
            chosen = int(a.next_lane[row])
            if chosen >= 0 and chosen in self.lanes.successors[a.target_lane[row]]:
                a.target_lane[row] = chosen  # a turn picked at a junction (envs/rules.py)
                a.next_lane[row] = -1
                continue
            current = self.lanes.index[a.target_lane[row]]
            nxt = self.network.next_lane(current, route=None, position=a.position[row])
            if nxt == current:
                if self._s[row, a.target_lane[row]] > self.lanes.length[a.target_lane[row]] + LEAVE_MARGIN:
                    a.alive[row] = False  # drove off the end of the map
                    left = True
                continue
            a.target_lane[row] = self.lanes.position_of[nxt]
        return left

    def _resolve_contacts(self, moved: np.ndarray) -> list[Contact]:
        """Find and resolve contacts of moving actors. Returns the ego's for this tick."""
        a = self.actors
        if moved.size == 0:
            return []
        moving = np.zeros(len(a), dtype=bool)
        moving[moved] = True
        pairs = candidate_pairs(a.position, 0.5 * np.hypot(a.length, a.width), self._rows().alive, moving)
        ego_hits: list[Contact] = []
        for _ in range(3):  # a few passes so the ego ends up free of every body it touches
            found = find_contacts(a.position, a.heading, a.length, a.width, pairs=pairs)
            if len(found) == 0:
                break
            for i, j, normal, depth in zip(found.a, found.b, found.normal, found.depth, strict=True):
                self._resolve_pair(int(i), int(j), normal, float(depth), ego_hits)
            # re-check only the ego's contacts: other overlaps left settle over the next ticks
            with_ego = (found.a == self.ego) | (found.b == self.ego)
            if not with_ego.any():
                break
            pairs = (found.a[with_ego], found.b[with_ego])
        return ego_hits

    def _movable(self, row: int) -> bool:
        return bool(self.actors.behaviour[row] != _STILL)

    def _resolve_pair(
        self,
        i: int,
        j: int,
        normal: np.ndarray,
        depth: float,
        ego_hits: list[Contact],
    ) -> None:
        a = self.actors
        mi, mj = self._movable(i), self._movable(j)
        if not (mi or mj):
            return
        share_i = 0.5 if (mi and mj) else (1.0 if mi else 0.0)
        a.position[i] += normal * depth * share_i
        a.position[j] -= normal * depth * (1.0 - share_i)
        if self.ego in (i, j):
            other = j if i == self.ego else i
            out_normal = normal if i == self.ego else -normal
            e = self.ego
            assert e is not None
            v_e = a.speed[e] * np.array([np.cos(a.heading[e]), np.sin(a.heading[e])])
            v_o = a.speed[other] * np.array([np.cos(a.heading[other]), np.sin(a.heading[other])])
            ego_hits.append(
                Contact(
                    int(a.id[other]),
                    ObjectClass(int(a.cls[other])).name.lower(),
                    Kind(int(a.kind[other])).name.lower(),
                    impact_speed=float(np.linalg.norm(v_e - v_o)),
                    ego_speed=float(a.speed[e]),
                    other_speed=float(a.speed[other]),
                    position=a.position[e].copy(),
                )
            )
            wheel = float(np.clip(a.steering[e], -1, 1)) * self.cfg.ego.max_wheel_angle
            slip = float(np.arctan(0.5 * np.tan(wheel)))
            a.speed[e] = remove_inward_speed(float(a.speed[e]), float(a.heading[e]) + slip, out_normal)
            self._wreck(other)
        else:
            if _IDM in (a.behaviour[i], a.behaviour[j]):
                self.traffic_collisions += 1
            self._wreck(i)
            self._wreck(j)

    def _added(self, row: int) -> None:
        """Lane coordinates for a row appended during the episode."""
        self._s = np.vstack([self._s, np.zeros((1, self.lanes.n))])
        self._r = np.vstack([self._r, np.zeros((1, self.lanes.n))])
        self._update_coordinates(np.array([row]), with_lanes=True)

    def spawn_car(self, lane: LaneIndex, s: float, speed: float, tag: str = BACKGROUND_TAG) -> int:
        """Add an IDM car during the episode (traffic spawners); returns its row. ``tag``
        ``BACKGROUND_TAG`` makes it background traffic for the minimum-speed test."""
        row = add_car(
            self.actors,
            self.lanes,
            lane,
            s,
            speed,
            target_speed=speed,
            delta=float(self.rng.uniform(3.5, 4.5)),
            tag=tag,
        )
        self._added(row)
        return row

    def spawn_static(self, kind: Kind, lane: LaneIndex, s: float, lateral: float, tag: str) -> int:
        """Add a parked car, cone, warning sign or fence during the episode (training's crash
        injection, ``perturb.crash_ahead``); returns its actor id."""
        row = add_static(self.actors, self.lanes, kind, lane, s, lateral=lateral, tag=tag)
        self._added(row)
        return int(self.actors.id[row])

    def remove(self, actor_id: int) -> None:
        """Take an actor out of the episode now, as a despawned wreck is (the post-crash
        probe's injected car, once it has been hit)."""
        rows = np.flatnonzero(self.actors.id == actor_id)
        if rows.size != 1 or int(rows[0]) == self.ego:
            raise ValueError(f"World.remove: no removable actor with id {actor_id}")
        self.actors.alive[rows[0]] = False

    def signal_visible(self) -> np.ndarray:
        """Per actor: a signal (light, stop sign) the planner sees now (envs/rules.py)."""
        out = np.zeros(len(self.actors), dtype=bool)
        if self.rules is not None and self.rules.line_rows.size:
            vis = self.rules.signal_visible(self)
            rows = self.rules.line_rows
            out[rows[(rows >= 0) & vis]] = True
        return out

    def _wreck(self, row: int) -> None:
        """A hit actor stops (speed decays as highway-env's crashed vehicles do) and is removed
        ``despawn_s`` later. Layout (fences) and the ego never become wrecks."""
        a = self.actors
        if row == self.ego or a.cls[row] == _LAYOUT or a.behaviour[row] == _WRECK:
            return
        a.behaviour[row] = _WRECK
        a.wreck_since[row] = self.t

    def _despawn(self) -> None:
        a = self.actors
        gone = a.alive & (a.behaviour == _WRECK) & (self.t - a.wreck_since >= self.cfg.despawn_s)
        a.alive[gone] = False

    # ------------------------------------------------------------------ ego events
    def ego_lane_status(self) -> tuple[bool, float]:
        """(on route lanes, distance to the route centreline) of the ego now."""
        assert self.ego is not None and self.route is not None
        e = self.ego
        s, r = self._s[e], self._r[e]
        table = self.lanes
        in_reach = (s >= -FOLLOW_ROAD_MARGIN) & (s <= table.length + FOLLOW_ROAD_MARGIN)
        inside = in_reach & (np.abs(r) <= table.width / 2 + OUT_OF_LANE_MARGIN)
        _, route_s, dist = self.ego_route()
        allowed = self._allowed_lanes
        if self.route.in_bypass(route_s):
            allowed = allowed | self._bypass_lanes
        # on route when inside one of the route's lanes (lanes overlap in junctions, and by
        # ALLOWED_OUT_DISTANCE at lane lines); CARLA never flags a wrong lane inside junctions
        return bool(np.any(inside & allowed)), dist

    def _ego_events(self, events: StepEvents, moved_m: float, contacts: list[Contact]) -> None:
        assert self.ego is not None and self.route is not None and self.tracker is not None
        a = self.actors
        e = self.ego
        idx, route_s, dist = self.ego_route()
        self._route_hint = idx
        on_route, _ = self.ego_lane_status()
        self.tracker.tick(
            events,
            self.t,
            SIM_DT,
            float(a.speed[e]),
            moved_m,
            route_s,
            dist,
            on_route,
            contacts,
            ego_xy=a.position[e],
            traffic_speed=self.background_speed(),
        )

    def background_speed(self) -> float | None:
        """The mean speed of the background traffic (the IDM cars tagged ``BACKGROUND_TAG``,
        as CARLA's ``MinimumSpeedRouteTest`` takes every vehicle whose role is
        "background"), or None when there is none."""
        a = self.actors
        if len(self._background) != len(a):  # traffic spawners append rows
            self._background = np.array([tag == BACKGROUND_TAG for tag in a.tag], dtype=bool)
        rows = self._background & a.alive & (a.behaviour == _IDM)
        return float(a.speed[rows].mean()) if rows.any() else None

    def ego_route(self) -> tuple[int, float, float]:
        """(centreline index, arc length, distance) of the ego's projection on its route;
        cached for as long as the ego stays where it is."""
        assert self.ego is not None and self.route is not None
        pos = self.actors.position[self.ego]
        key = (float(pos[0]), float(pos[1]), self._route_hint)
        if key != self._ego_route_key:
            self._ego_route_value = self.route.project(pos, self._route_hint)
            self._ego_route_key = key
        return self._ego_route_value

    @property
    def route_s(self) -> float:
        """Arc length of the ego's current projection on its route."""
        return self.ego_route()[1]
