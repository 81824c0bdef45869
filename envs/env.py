"""The gymnasium env: PlanT tokens in, a plan out, events in ``info``.

- ``reset(seed=s)`` builds the scene from a generator seeded with ``s``: the same seed gives
  the same observations and events, bit for bit.
- ``step(action)`` takes a flattened plan (``plan.ACTION_SIZE`` numbers, see ``Plan``), holds
  it for one decision (0.25 s = 5 ticks at 20 Hz) and returns the new tokens.
- The reward is 0: rewards are the RL fine-tuning stage's business (``plantrl.rl_finetune``),
  computed from ``info["events"]``.
- ``terminated``: the route is completed or the ego deviated from it (CARLA ends the route).
  ``truncated``: blocked, route timeout, or the scene's duration reached.
- A collision never ends the episode and the ego keeps full control after it.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from plantrl.envs.catalog import SCENES
from plantrl.envs.config import EnvConfig
from plantrl.envs.events import StepEvents
from plantrl.envs.lanes import LaneTable
from plantrl.envs.observation import observation_space, observe
from plantrl.envs.plan import ACTION_BOUND, ACTION_SIZE, Plan, PlanExecutor
from plantrl.envs.scenario import build, load
from plantrl.envs.scenes import Scene
from plantrl.envs.world import SIM_DT, World

DECISION_DT = 0.25  # s: the policy decides at 4 Hz, the waypoint spacing
TICKS_PER_DECISION = round(DECISION_DT / SIM_DT)


class PlanTDrivingEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 1 / DECISION_DT}

    def __init__(
        self,
        config: EnvConfig | dict[str, Any] | None = None,
        render_mode: str | None = None,
        scene_factory: Any = None,
    ) -> None:
        super().__init__()
        self.cfg = config if isinstance(config, EnvConfig) else EnvConfig.from_dict(config)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.observation_space = observation_space(self.cfg.observation)
        self.action_space = spaces.Box(-ACTION_BOUND, ACTION_BOUND, (ACTION_SIZE,), np.float32)
        # ``scene_factory(rng) -> Scene`` replaces the named scene (tests, suites)
        self._scene_factory = scene_factory
        if scene_factory is None and self.cfg.scenario is not None:
            spec = load(self.cfg.scenario)  # validated once, built per seed
            self._scene_factory = lambda rng: build(spec, rng)
        self.world: World | None = None
        self.scene: Scene | None = None
        self.executor = PlanExecutor()
        self.last_plan: Plan | None = None
        self.last_collision_t: float | None = None
        self.event_log: list[StepEvents] = []
        self._route_over = False

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self._scene_factory is not None:
            scene = self._scene_factory(self.np_random)
        else:
            scene = SCENES[self.cfg.scene](self.np_random, **self.cfg.scene_kwargs)
        perturbation = (options or {}).get("perturbation")
        if perturbation is not None:  # a plantrl.envs.perturb.Perturbation, applied to the scene
            scene = perturbation(scene)
        self.load_scene(scene)
        obs, dropped = self._observe()
        return obs, {"objects_dropped": dropped, "scene": scene.name}

    def load_scene(self, scene: Scene) -> None:
        """Start an episode on a given scene (used by reset and by open-loop probes)."""

        route = scene.route(LaneTable.from_network(scene.network))
        self.scene = scene
        self.world = World(
            scene.network, scene.actors, route, self.cfg.world, rules=scene.rules, rng=self.np_random
        )
        self.executor.reset()
        self.last_plan = None
        self.last_collision_t = None
        self.event_log = []
        self._route_over = False

    def step(self, action: np.ndarray):
        world = self._require_world()
        if self._route_over:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset()")
        plan = Plan.from_action(action)  # validates before anything changes
        a = world.actors
        e = world.ego
        assert e is not None
        self.executor.set_plan(plan, a.position[e].copy(), float(a.heading[e]))
        self.last_plan = plan
        a.target_speed[e] = plan.target_speed  # what other traffic assumes of the ego
        events = StepEvents(t=world.t)
        for _ in range(TICKS_PER_DECISION):
            control = self.executor.control(a.position[e], float(a.heading[e]), float(a.speed[e]))
            world.tick(control, events)
            if events.collisions:
                self.last_collision_t = events.collisions[-1].t
            if events.route_ended:
                break
        self.event_log.append(events)
        duration = self.cfg.duration_s or (self.scene.duration_s if self.scene else np.inf)
        terminated = events.completed or events.route_deviation
        truncated = (not terminated) and (events.blocked or events.timeout or world.t >= duration - 1e-9)
        self._route_over = terminated or truncated
        obs, dropped = self._observe()
        info = {"events": events.to_dict(), "objects_dropped": dropped, "t": world.t}
        return obs, 0.0, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from plantrl.envs.render import render_world  # matplotlib: only for envs that render

        world = self._require_world()
        return render_world(world, self.executor, self.cfg.render_size, self.cfg.render_view_m)

    def observe(self) -> dict:
        """The observation of the world as it is now: after a live change (``perturb``'s
        ``apply_to_env`` and ``crash_ahead``, ``World.remove``) the one ``step`` returned is stale."""
        return self._observe()[0]

    # ------------------------------------------------------------------ helpers
    def _observe(self) -> tuple[dict, int]:
        return observe(self._require_world(), self.cfg.observation, self.last_collision_t)

    def _require_world(self) -> World:
        if self.world is None:
            raise RuntimeError("call reset() before using the env")
        return self.world
