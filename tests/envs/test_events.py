"""Events with CARLA's definitions: collision counting, minimum speed, outside lanes, off-route,
bypass, deviation, timeouts. Each count below follows from the rules by hand."""

from __future__ import annotations

import numpy as np

from plantrl.envs.actors import Actors
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.events import Contact, EventConfig, EventTracker, StepEvents, route_timeout_s
from plantrl.envs.lanes import LaneTable
from plantrl.envs.plan import Plan
from plantrl.envs.scenes import Scene, add_ego, kmh, route_lanes, two_way_road
from plantrl.envs.scripted import route_plan


def _contact(other: int = 7, ego_speed: float = 3.0):
    return [Contact(other, "vehicle", "car", 3.0, ego_speed, 0.0, np.zeros(2))]


class _Drive:
    """A tracker fed tick by tick: the ego drives along x at ``speed`` (20 Hz ticks)."""

    def __init__(self, speed: float = 4.0, route_length: float = 1000.0) -> None:
        self.tracker = EventTracker(EventConfig(), route_length=route_length, route_timeout_s=1e9)
        self.out = StepEvents()
        self.speed = speed
        self.t = 0.0
        self.x = 0.0

    def tick(self, contacts=(), traffic_speed: float | None = None, on_route: bool = True) -> None:
        self.t += 0.05
        moved = self.speed * 0.05
        self.x += moved
        self.tracker.tick(
            self.out,
            self.t,
            0.05,
            self.speed,
            moved,
            self.x,
            0.0,
            on_route,
            list(contacts),
            ego_xy=np.array([self.x, 0.0]),
            traffic_speed=traffic_speed,
        )

    def run(self, seconds: float, **kw) -> None:
        for _ in range(round(seconds / 0.05)):
            self.tick(**kw)

    @property
    def counted(self) -> int:
        return sum(not c.ego_standing for c in self.out.collisions)


def test_the_same_actor_within_5_s_is_one_collision() -> None:
    d = _Drive(speed=4.0)
    d.tick(_contact(7))
    d.run(2.0)  # 8 m on: the location memory is gone, the id memory is not (5 s)
    d.tick(_contact(7))
    assert d.counted == 1


def test_a_second_actor_within_5_m_is_the_same_collision() -> None:
    d = _Drive(speed=4.0)
    d.tick(_contact(7))
    d.run(0.5)  # 2 m on: within COLLISION_RADIUS of where the ego was at the counted one
    d.tick(_contact(8))
    assert d.counted == 1
    d.run(1.0)  # 6.2 m from the counted place now: the location memory has ended
    d.tick(_contact(8))
    assert d.counted == 2


def test_a_20_m_fence_scrape_counts_once_per_5_m() -> None:
    # 4 m fence segments (envs/scenes.py:add_fence), one contact every tick at 5 m/s, 0.25 m a
    # tick. CARLA's rules: the first contact counts at x = 0.25; each other segment is a new
    # actor, so a contact counts again at the first tick more than 5 m from the last counted
    # place: x = 5.5, 10.75, 16.0; at 20.0 the scrape has ended. 4 collisions.
    d = _Drive(speed=5.0)
    counted_at = []
    while d.x < 20.0 - 1e-9:
        before = d.counted
        d.tick([Contact(100 + int((d.x + 0.25) // 4.0), "layout", "fence", 5.0, 5.0, 0.0, np.zeros(2))])
        if d.counted > before:
            counted_at.append(round(d.x, 2))
    assert counted_at == [0.25, 5.5, 10.75, 16.0]
    assert d.counted == 4


def test_the_same_actor_after_6_s_and_6_m_counts_twice() -> None:
    d = _Drive(speed=1.0)
    d.tick(_contact(7))
    d.run(6.0)  # 6 m and 6 s on: both memories have ended
    d.tick(_contact(7))
    assert d.counted == 2


def test_a_standing_ego_counts_no_collision() -> None:
    d = _Drive(speed=0.0)
    for _ in range(10):
        d.tick(_contact(7, ego_speed=0.05))
    d.tick(_contact(8, ego_speed=0.05))
    assert d.counted == 0
    # logged for the data filter, once per actor as the memory says (the ego does not move)
    assert [c.other_id for c in d.out.collisions] == [7]


def test_min_speed_checkpoints_are_a_quarter_of_the_route_each() -> None:
    # 400 m at 5 m/s beside traffic at 10 m/s: a checkpoint closes once progress is more
    # than 100 m past its start (at 100.25, 200.5, 300.75 m), each at 50 %
    d = _Drive(speed=5.0, route_length=400.0)
    while d.x < 400.0 - 1e-9:
        d.tick(traffic_speed=10.0)
    assert d.out.min_speed_checkpoints == [50.0, 50.0, 50.0]
    assert d.out.min_speed_open_pct == 50.0  # the last one, scored at the end of the route


def test_min_speed_without_traffic_is_100_and_faster_is_above() -> None:
    d = _Drive(speed=6.0, route_length=400.0)
    d.run(17.0)  # 102 m, no traffic: the checkpoint closes at 100 %
    d.run(17.0, traffic_speed=5.0)  # the next one at 120 %
    assert d.out.min_speed_checkpoints == [100.0, 120.0]


def test_outside_lanes_counts_route_progress_not_distance_driven() -> None:
    d = _Drive(speed=4.0, route_length=100.0)
    d.run(5.0)  # 20 m on the route
    d.run(5.0, on_route=False)  # 20 m of progress outside the lanes
    d.run(2.5)  # 10 m on the route
    assert np.isclose(d.out.outside_lanes_m, 20.0) and np.isclose(d.out.outside_lanes_pct, 40.0)


def test_post_crash_distance_until_stopped() -> None:
    tr = EventTracker(EventConfig(), route_length=100.0, route_timeout_s=1e9)
    out = StepEvents()
    tr.tick(out, 0.05, 0.05, 5.0, 0.25, 0.0, 0.0, True, _contact(), ego_xy=np.zeros(2), traffic_speed=None)
    for k in range(2, 12):  # 10 more ticks at 5 m/s: 2.5 m
        tr.tick(out, 0.05 * k, 0.05, 5.0, 0.25, 0.0, 0.0, True, [], ego_xy=np.zeros(2), traffic_speed=None)
    assert not out.post_crash_stops
    tr.tick(out, 0.6, 0.05, 0.05, 0.0, 0.0, 0.0, True, [], ego_xy=np.zeros(2), traffic_speed=None)
    assert len(out.post_crash_stops) == 1
    assert np.isclose(out.post_crash_stops[0].distance_m, 2.5)
    assert np.isclose(out.post_crash_driving_m, 2.5)


def test_route_timeout_is_carla_formula() -> None:
    s = np.array([0.0, 50.0, 100.0])
    limit = np.array([kmh(50), kmh(50), kmh(50)])
    expected = 300.0 + 100.0 / (kmh(50) * 0.1)
    assert np.isclose(route_timeout_s(EventConfig(), s, limit), expected)


def _straight_env(bypass=None, events=None) -> PlanTDrivingEnv:
    net, fwd, _ = two_way_road([("straight", 300.0)], 1, kmh(50))
    table = LaneTable.from_network(net)
    route = route_lanes(net, fwd[0], fwd[-1], 0)

    def factory(rng: np.random.Generator) -> Scene:
        actors = Actors()
        add_ego(actors, table, route[0], 10.0, speed=8.0)
        return Scene(net, actors, route, 10.0, None, 60.0, bypass=list(bypass or []))

    env = PlanTDrivingEnv({"world": {"events": events or {}}}, scene_factory=factory)
    env.reset(seed=0)
    return env


def _drive(env: PlanTDrivingEnv, steps: int, lateral: float):
    infos = []
    for _ in range(steps):
        _, _, term, trunc, info = env.step(route_plan(env.world, 8.0, lateral=lateral).to_action())
        infos.append(info)
        if term or trunc:
            break
    return infos, term, trunc


def test_driving_in_the_oncoming_lane_is_off_route_except_in_a_bypass_zone() -> None:
    env = _straight_env()
    infos, _, _ = _drive(env, 40, lateral=4.0)
    off = sum(i["events"]["off_route_m"] for i in infos)
    assert off > 40.0
    assert infos[-1]["events"]["outside_lanes_pct"] > 50.0
    env = _straight_env(bypass=[(0.0, 300.0)])
    infos, _, _ = _drive(env, 40, lateral=4.0)
    assert sum(i["events"]["off_route_m"] for i in infos) < 1.0
    env = _straight_env()
    infos, _, _ = _drive(env, 40, lateral=0.0)
    assert sum(i["events"]["off_route_m"] for i in infos) == 0.0


def test_route_deviation_ends_the_route() -> None:
    env = _straight_env()
    world = env.world
    assert world is not None
    world.actors.position[0, 1] += 35.0  # teleport far from the route
    _, _, term, trunc, info = env.step(route_plan(world, 8.0).to_action())
    assert info["events"]["route_deviation"] and term and not trunc


def test_blocked_ego_truncates() -> None:
    env = _straight_env(events={"blocked_s": 2.0})
    stop = np.zeros(56, np.float32)
    stop[0:40:2] = np.arange(20)  # a straight path, all waypoints at the ego: target speed 0
    for _ in range(40):
        _, _, term, trunc, info = env.step(stop)
        if term or trunc:
            break
    assert trunc and not term and info["events"]["blocked"]
    assert info["t"] < 8.0


def test_route_completion_terminates() -> None:
    env = _straight_env()
    _, term, trunc = _drive(env, 400, lateral=0.0)
    assert term and not trunc
    assert env.event_log[-1].completed and env.event_log[-1].progress_pct > 99.0


def test_the_collided_key_is_set_from_a_moving_crash_until_the_ego_stops() -> None:
    env = PlanTDrivingEnv({"scenario": "parked_obstacle"})
    obs, _ = env.reset(seed=3)
    assert obs["collided"][0] == 0.0

    def lane_plan(obs: dict, lateral: float, speed: float) -> np.ndarray:
        route = obs["route"]
        x = np.arange(20.0)
        path = np.c_[x, np.interp(x, route[:, 0], route[:, 1]) + lateral]
        path[0] = 0.0
        return Plan(path, np.c_[speed * 0.25 * np.arange(1, 9), np.zeros(8)]).to_action()

    # 0.9 m left of the lane centre at 8 m/s: the ego hits the warning sign head on (and
    # stops at once: no post-crash driving), then scrapes the parked car and drives on
    for _ in range(200):
        obs, _, terminated, truncated, info = env.step(lane_plan(obs, 0.9, 8.0))
        if obs["collided"][0] == 1.0:
            break
        assert not (terminated or truncated)
    assert obs["collided"][0] == 1.0
    assert any(not c["ego_standing"] for c in info["events"]["collisions"])
    for _ in range(3):
        obs, _, _, _, info = env.step(lane_plan(obs, 0.9, 8.0))
        assert obs["collided"][0] == 1.0 and info["events"]["post_crash_driving_m"] > 1.0
    for _ in range(40):
        obs, _, _, _, info = env.step(lane_plan(obs, 0.9, 0.0))
        if info["events"]["post_crash_stops"]:
            break
        assert obs["collided"][0] == 1.0  # still moving since the crash
    assert info["events"]["post_crash_stops"] and obs["collided"][0] == 0.0
    assert env.observation_space.contains(obs)
