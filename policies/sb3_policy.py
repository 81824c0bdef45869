"""PlanT as a stable-baselines3 ``ActorCriticPolicy`` (FACTS.md lists the traps this avoids).

- Actor: a PlanT whose plan head gives the action mean (the env's 56-number plan). Nothing
  of SB3's ``_build`` survives: no fresh ``action_net``, no orthogonal re-initialisation, no
  features extractor on the path (the observation is a Dict of Boxes, never one-hot encoded
  or rescaled, and every Box bound contains what the env emits, so SB3's action clipping
  and observation handling leave the BC network's inputs and outputs as they were).
- Critic: its own PlanT encoder, initialised from the BC backbone, read through one learned
  value token (``critic_token="value"``, the default; it starts as the mean of the BC
  model's plan queries) or through the plan's 28 query tokens pooled (``"plan"``), plus the
  privileged keys the actor never reads (ego speed, time since the last collision,
  remaining route), into a small MLP. No value-loss gradient can reach the actor. The value
  token makes the critic's sequence about a third as long as the actor's, which is most of
  what took PPO past twice the reference's decisions/s (docs/ppo.md).
- Crash response (``ModelConfig.crash_response``, on by default in fine-tuning): the actor
  reads the ``collided`` observation through two learned numbers, an affine map of the
  target speed while the ego has not stopped since a crash (``plant.crash_adjusted``). It
  starts as the identity and has its own optimizer group; the target speed is explored
  widely in those states (``crash_speed_std``), and the critic reads the flag too. Without
  it the actor cannot tell a post-crash state from any other, so no reward can teach it to
  stop. With ``isolate_crash_rows`` the post-crash rows train the response alone: the
  planner's weights learn from the other rows only (``PlanT.forward``).
- A frozen copy of the BC model rides along (``reference``) for the regulariser, which
  leaves post-crash states out when the crash response is on.
- Two samplers (what PPO explores over, measured in docs/ppo.md):

  ``plan``: a Gaussian over the full plan, one log-std for the path head's 40 numbers and
  one for the waypoint head's 16;
  ``speed_lateral``: a Gaussian over two numbers read off the plan, the controllers' target
  speed ``4 |wp[3] - wp[2]|`` and the path's lateral offset at ``LATERAL_POINT`` m; the
  sample is the head's plan adjusted so that both read exactly the sampled values
  (waypoints stretched along the head's own direction of travel, the path bent in a ramp up
  to that point). A target speed cannot be negative: a sample below 0 becomes a stop, so
  the speed is a Gaussian clipped at 0, whose log-probability at 0 is the mass of all
  samples at or below it. The adjustment is exact, so the stored action alone gives back
  the sample and its log-probability;
  ``speed``: the same Gaussian over the target speed alone; the lateral offset stays the
  head's own, so the policy gradient reaches the path only through what the two heads
  share.

  With ``noise_hold`` k > 1 the rollout's lateral draw is held for k decisions
  (``_exploration_noise``).

Deterministic actions are the head's plan in every case: before any update the policy
drives exactly as the BC model does.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from plantrl.envs.controllers import N_PATH, N_WAYPOINTS, WAYPOINT_DT
from plantrl.policies import checkpoint
from plantrl.policies.plant import INPUT_KEYS, ModelConfig, PlanT, collided_rows, plan_vector, trim_padding

SAMPLERS = ("plan", "speed_lateral", "speed")
# how many numbers each sampler explores, one log-std each
EXPLORED = {"plan": 2, "speed_lateral": 2, "speed": 1}
CRITIC_TOKENS = ("value", "plan")
PRIVILEGED_KEYS = ("ego_speed", "time_since_collision", "remaining_route")
LATERAL_POINT = 5  # path point (m ahead) whose lateral offset the low-dimensional sampler moves
PATH_DIMS = 2 * N_PATH


# the object columns (x, y, yaw, speed, width, length) that a mirror along the ego's heading negates
MIRROR_OBJECT_SIGN = (1.0, -1.0, -1.0, 1.0, 1.0, 1.0)


def mirrored(obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The observation of the scene's mirror image along the ego's heading: left and right
    swapped for every object (lateral position and yaw negated), the route and the map
    raster (columns run left to right); classes, speed limit and flags as they are. Padding
    rows are zero and stay zero."""
    out = dict(obs)
    objects = obs["objects"]
    out["objects"] = objects * torch.tensor(MIRROR_OBJECT_SIGN, dtype=objects.dtype, device=objects.device)
    route = obs["route"]
    out["route"] = route * torch.tensor((1.0, -1.0), dtype=route.dtype, device=route.device)
    if "map" in obs:
        out["map"] = obs["map"].flip(-1)
    return out


class PlanGaussian:
    """Diagonal Gaussian over the full plan, one log-std per head."""

    def __init__(self, mean: torch.Tensor, log_std: torch.Tensor) -> None:
        scale = torch.cat([log_std[0].expand(PATH_DIMS), log_std[1].expand(2 * N_WAYPOINTS)]).exp()
        self.mean = mean
        self.normal = torch.distributions.Normal(mean, scale.expand_as(mean))

    def sample(self) -> torch.Tensor:
        return self.normal.rsample()

    def mode(self) -> torch.Tensor:
        return self.mean

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        return self.normal.log_prob(actions).sum(-1)

    def entropy(self) -> torch.Tensor:
        return self.normal.entropy().sum(-1)


STOPPED = 1e-4  # m/s: a read-back target speed at or below this is a clipped sample's stop


def speed_lateral(plan: torch.Tensor) -> torch.Tensor:
    """(B, 56) plans -> (B, 2): the controllers' target speed ``|wp[3] - wp[2]| / 0.25 s``
    (m/s, never negative) and the path's lateral offset at ``LATERAL_POINT`` (m)."""
    wp = plan[:, PATH_DIMS:].reshape(-1, N_WAYPOINTS, 2)
    path = plan[:, :PATH_DIMS].reshape(-1, N_PATH, 2)
    speed = torch.linalg.vector_norm(wp[:, 3] - wp[:, 2], dim=-1) / WAYPOINT_DT
    return torch.stack([speed, path[:, LATERAL_POINT, 1]], dim=-1)


def adjust_plan(plan: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The plan moved so that ``speed_lateral`` of the result equals ``target`` exactly, a
    target speed below 0 taken as 0 (a stop)."""
    speed = target[:, 0].clamp(min=0.0)
    wp = plan[:, PATH_DIMS:].reshape(-1, N_WAYPOINTS, 2).clone()
    path = plan[:, :PATH_DIMS].reshape(-1, N_PATH, 2).clone()
    step = wp[:, 3] - wp[:, 2]
    norm = torch.linalg.vector_norm(step, dim=-1, keepdim=True)
    forward = torch.tensor([1.0, 0.0], dtype=plan.dtype, device=plan.device).expand_as(step)
    direction = torch.where(norm > 1e-9, step / norm.clamp(min=1e-9), forward)
    # waypoint i (0-based, at (i+1) * 0.25 s) moves (i+1) * 0.25 s * dv along that direction,
    # so wp[3] - wp[2] becomes (v_old + dv) * 0.25 s * direction: its length reads back v
    dv = speed - norm[:, 0] / WAYPOINT_DT
    t = WAYPOINT_DT * torch.arange(1, N_WAYPOINTS + 1, dtype=plan.dtype, device=plan.device)
    wp = wp + (dv[:, None] * t)[..., None] * direction[:, None, :]
    delta_lateral = target[:, 1:] - path[:, LATERAL_POINT, 1:]
    ramp = (torch.arange(N_PATH, dtype=plan.dtype, device=plan.device) / LATERAL_POINT).clamp(max=1.0)
    path[..., 1] = path[..., 1] + delta_lateral * ramp
    return torch.cat([path.reshape(plan.shape[0], -1), wp.reshape(plan.shape[0], -1)], dim=1)


class SpeedLateralGaussian:
    """Gaussian over (target speed, lateral offset), or over the target speed alone with
    ``lateral=False`` (the lateral offset stays the mean plan's); samples are adjusted plans."""

    def __init__(self, mean_plan: torch.Tensor, std: torch.Tensor, lateral: bool = True) -> None:
        """``std``: (k,) or (B, k), m/s and m, k = 2 with ``lateral``, else 1."""
        self.mean_plan = mean_plan
        self.lateral = lateral
        mean = speed_lateral(mean_plan)
        self.mean_lateral = mean[:, 1:]
        explored = mean if lateral else mean[:, :1]
        self.normal = torch.distributions.Normal(explored, std.expand_as(explored))

    def sample(self, noise: torch.Tensor | None = None) -> torch.Tensor:
        """A sample; ``noise``: the standard-normal draw to use, as ``self.normal``'s shape (None:
        a new one)."""
        draw = self.normal.rsample() if noise is None else self.normal.loc + self.normal.scale * noise
        return adjust_plan(self.mean_plan, draw if self.lateral else torch.cat([draw, self.mean_lateral], 1))

    def mode(self) -> torch.Tensor:
        return self.mean_plan

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        value = speed_lateral(actions)
        per_dim = self.normal.log_prob(value[:, : self.normal.mean.shape[1]])
        # the speed is clipped at 0: a stop carries the mass of every sample at or below 0
        below_zero = torch.special.log_ndtr(-self.normal.mean[:, 0] / self.normal.scale[:, 0])
        speed = torch.where(value[:, 0] <= STOPPED, below_zero, per_dim[:, 0])
        return speed + per_dim[:, 1:].sum(-1)

    def entropy(self) -> torch.Tensor:
        # the unclipped Gaussian's: the clipped one's is lower, by an amount PPO does not need
        # (ent_coef is 0 by default)
        return self.normal.entropy().sum(-1)


class ValueHead(nn.Module):
    """Pooled critic tokens + privileged scalars (+ the ``collided`` flag) -> value."""

    def __init__(self, hidden: int, privileged: bool, collided: bool = False) -> None:
        super().__init__()
        self.privileged, self.collided = privileged, collided
        extra = (len(PRIVILEGED_KEYS) if privileged else 0) + (1 if collided else 0)
        self.mlp = nn.Sequential(nn.Linear(hidden + extra, 128), nn.Tanh(), nn.Linear(128, 1))

    def forward(self, pooled: torch.Tensor, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        if self.collided:  # whether post-crash penalties are still running
            pooled = torch.cat([pooled, obs["collided"].float()], dim=-1)
        if self.privileged:
            speed = obs["ego_speed"].float() / 10.0
            recent_crash = torch.exp(-obs["time_since_collision"].float() / 2.0)
            remaining = torch.log1p(obs["remaining_route"].float() / 10.0)
            pooled = torch.cat([pooled, speed, recent_crash, remaining], dim=-1)
        return self.mlp(pooled)


class PlanTPolicy(ActorCriticPolicy):
    """See the module docstring. ``plant_config`` is a ``ModelConfig`` as a dict (so SB3 can
    save and rebuild the policy); ``bc_state`` the BC weights, used once at construction
    (``PPO.load`` restores every weight from its own file instead)."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Any,
        plant_config: dict[str, Any],
        bc_state: dict[str, torch.Tensor] | None = None,
        sampler: str = "speed_lateral",
        log_std_init: float = -2.0,
        crash_speed_std: float = 0.0,
        critic_token: str = "value",
        isolate_crash_rows: bool = False,
        held_parameters: tuple[str, ...] = (),
        noise_hold: int = 1,
        **kwargs: Any,
    ) -> None:
        if sampler not in SAMPLERS:
            raise ValueError(f"sampler must be one of {SAMPLERS}, got {sampler!r}")
        if critic_token not in CRITIC_TOKENS:
            raise ValueError(f"critic_token must be one of {CRITIC_TOKENS}, got {critic_token!r}")
        if not isinstance(observation_space, spaces.Dict) or not {"objects", "route"} <= set(
            observation_space.spaces
        ):
            raise ValueError("PlanTPolicy needs the PlanT env's Dict observation space")
        self.plant_config = dict(plant_config)
        self.sampler = sampler
        self.crash_speed_std = crash_speed_std  # m/s, fixed; 0: the log-std's as elsewhere
        self.critic_token = critic_token
        self.isolate_crash_rows = isolate_crash_rows
        self.held_parameters = tuple(held_parameters)
        if noise_hold < 1:
            raise ValueError(f"noise_hold must be >= 1 decision, got {noise_hold}")
        self.noise_hold = noise_hold
        self._held_noise: torch.Tensor | None = None  # the rollout's draw and how often it was used
        self._held_uses = 0
        self._bc_state = bc_state
        self._privileged = set(PRIVILEGED_KEYS) <= set(observation_space.spaces)
        kwargs.pop("ortho_init", None)
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            ortho_init=False,
            log_std_init=log_std_init,
            **kwargs,
        )
        self._bc_state = None  # not kept: the weights now live in the modules

    # ------------------------------------------------------------------ construction
    def _build(self, lr_schedule: Any) -> None:
        # no dropout while fine-tuning: PPO's ratio compares log-probabilities of the same
        # actions under rollout (eval mode) and training; dropout noise would bias it
        cfg = dataclasses.replace(ModelConfig(**self.plant_config), dropout=0.0)
        if self.isolate_crash_rows and not cfg.crash_response:
            raise ValueError("isolate_crash_rows needs a PlanT with crash_response")
        self.actor = PlanT(cfg)
        if self._bc_state is not None:
            # a BC checkpoint has no crash response: its map keeps its start, the identity
            missing, unexpected = self.actor.load_state_dict(self._bc_state, strict=False)
            if unexpected or set(missing) - {"crash_speed_map"}:
                raise ValueError(
                    f"the BC weights do not fit the policy's PlanT: missing {missing}, "
                    f"unexpected {unexpected}"
                )
        self.critic = copy.deepcopy(self.actor)
        # (1, 1, H), or None: the critic reads the plan's query tokens
        self.value_query = (
            nn.Parameter(self.actor.query.detach().mean(dim=1, keepdim=True).clone())
            if self.critic_token == "value"
            else None
        )
        self.reference = copy.deepcopy(self.actor).requires_grad_(False).eval()
        self.value_head = ValueHead(cfg.hidden, self._privileged, collided=cfg.crash_response)
        self.log_std = nn.Parameter(torch.full((EXPLORED[self.sampler],), float(self.log_std_init)))
        for p in held_actor_parameters(self.actor, self.held_parameters):
            p.requires_grad_(False)  # after the copies: the critic's encoder still learns
        # one group each, so the training loop can give the critic and the crash response
        # their own learning rates (SB3's update_learning_rate would set one for all groups)
        crash = [self.actor.crash_speed_map] if self.actor.crash_speed_map is not None else []
        actor = [p for p in self.actor_parameters() if p.requires_grad and all(p is not c for c in crash)]
        groups = [
            {"params": actor, "name": "actor"},
            {
                "params": self.critic_parameters(),
                "name": "critic",
            },
        ]
        if crash:
            groups.append({"params": crash, "name": "crash"})
        self.optimizer = self.optimizer_class(  # type: ignore[call-arg]
            groups,
            lr=lr_schedule(1),
            **self.optimizer_kwargs,
        )

    def set_training_mode(self, mode: bool) -> None:
        # always eval mode: no dropout (see _build) and the map encoder's BatchNorm keeps the
        # statistics BC gave it, so rollout and training see one and the same network
        super().set_training_mode(False)

    def actor_parameters(self) -> list[nn.Parameter]:
        return [*self.actor.parameters(), self.log_std]

    def critic_parameters(self) -> list[nn.Parameter]:
        token = [self.value_query] if self.value_query is not None else []
        return [*self.critic.parameters(), *token, *self.value_head.parameters()]

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        for key in ("net_arch", "activation_fn", "ortho_init", "use_sde", "full_std", "use_expln"):
            data.pop(key, None)
        data.update(
            plant_config=self.plant_config,
            bc_state=None,
            sampler=self.sampler,
            log_std_init=self.log_std_init,
            crash_speed_std=self.crash_speed_std,
            isolate_crash_rows=self.isolate_crash_rows,
            critic_token=self.critic_token,
            held_parameters=self.held_parameters,
            noise_hold=self.noise_hold,
        )
        return data

    @classmethod
    def kwargs_from_checkpoint(
        cls, path: Any, crash_response: bool | None = None, **overrides: Any
    ) -> dict[str, Any]:
        """``policy_kwargs`` for PPO that build this policy from a PlanT checkpoint;
        ``crash_response`` (None: as the checkpoint has it) adds or drops the model's learned
        reaction to ``collided`` (it starts at no reaction)."""

        model, _ = checkpoint.load(path)
        config = dataclasses.asdict(model.cfg)
        if crash_response is not None:
            config["crash_response"] = crash_response
        return {
            "plant_config": config,
            "bc_state": model.state_dict(),
            **overrides,
        }

    # ------------------------------------------------------------------ pieces
    def _actor_obs(self, obs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return trim_padding({k: obs[k] for k in INPUT_KEYS if k in obs})

    def mean_plan(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        return plan_vector(self.actor(self._actor_obs(obs), isolate_crash_rows=self.isolate_crash_rows))

    def reference_plan(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        with torch.no_grad():
            return plan_vector(self.reference(self._actor_obs(obs)))

    def bc_distance(
        self, obs: dict[str, torch.Tensor], mean: torch.Tensor, reference: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Mean squared distance of the plans ``mean`` from the frozen BC plans (``reference``,
        computed from ``obs`` when not given: the training loop passes it once to every
        regulariser of a minibatch). With a crash response, post-crash states (``collided``)
        are left out: the expert data holds none, and changing them is what the crash response
        is for."""
        reference = self.reference_plan(obs) if reference is None else reference
        return self._mean_before_crashes((mean - reference).pow(2).mean(dim=1), obs)

    def bc_lateral_distance(
        self, obs: dict[str, torch.Tensor], mean: torch.Tensor, reference: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Mean squared distance (m^2) of the lateral offset that ``speed_lateral`` reads off
        the plans ``mean`` from the frozen BC plans' one; ``reference`` and post-crash states
        as in ``bc_distance``."""
        return self._mean_before_crashes(self._lateral_change(obs, mean, reference).pow(2), obs)

    def lateral_shift(
        self, obs: dict[str, torch.Tensor], mean: torch.Tensor, reference: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The square of the mean change (m) of the sampler's lateral offset from the frozen BC
        plans over the batch, ``reference`` and post-crash states as in ``bc_distance``: the
        part of a lateral change that all scenes of the batch share, where a change per scene
        averages out."""
        return self._mean_before_crashes(self._lateral_change(obs, mean, reference), obs).pow(2)

    def lateral_asymmetry(
        self, obs: dict[str, torch.Tensor], mean: torch.Tensor, reference: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Mean squared sum (m^2) of the lateral change from BC in each scene and in its mirror
        image (``mirrored``), ``reference`` and post-crash states as in ``bc_distance``. A
        change that follows the scene (pull right for a car behind, pull left in the mirror)
        cancels in the sum; a shift of every line one way, which the scene does not explain,
        adds up. Costs two more forward passes, the policy's (with gradient) and BC's."""
        mirror = mirrored(obs)
        change = self._lateral_change(obs, mean, reference)
        mirror_change = self._lateral_change(mirror, self.mean_plan(mirror), None)
        return self._mean_before_crashes((change + mirror_change).pow(2), obs)

    def _lateral_change(
        self, obs: dict[str, torch.Tensor], mean: torch.Tensor, reference: torch.Tensor | None
    ) -> torch.Tensor:
        reference = self.reference_plan(obs) if reference is None else reference
        return speed_lateral(mean)[:, 1] - speed_lateral(reference)[:, 1]

    def _mean_before_crashes(self, per_row: torch.Tensor, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        if self.actor.crash_speed_map is None:
            return per_row.mean()
        keep = (~collided_rows(obs["collided"])).to(per_row.dtype)
        return (per_row * keep).sum() / keep.sum().clamp_min(1.0)

    def distribution(
        self, mean: torch.Tensor, obs: dict[str, torch.Tensor]
    ) -> PlanGaussian | SpeedLateralGaussian:
        if self.sampler == "plan":
            return PlanGaussian(mean, self.log_std)
        std = self.log_std.exp().expand(mean.shape[0], EXPLORED[self.sampler])
        if self.actor.crash_speed_map is not None and self.crash_speed_std > 0:
            # after a crash, wide exploration of the target speed: the longitudinal
            # controller gives full throttle 0.5 m/s below its target, so samples 0.37 m/s
            # either side of a plan that wants to speed up again all drive alike
            crashed = collided_rows(obs["collided"])
            speed_std = torch.where(crashed, torch.full_like(std[:, 0], self.crash_speed_std), std[:, 0])
            std = torch.cat([speed_std[:, None], std[:, 1:]], dim=1)
        return SpeedLateralGaussian(mean, std, lateral=self.sampler == "speed_lateral")

    def predict_values(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:  # type: ignore[override]
        if self.value_query is not None:
            x, _ = self.critic.encode(self._actor_obs(obs), queries=self.value_query)
            return self.value_head(x[:, 0], obs)
        x, _ = self.critic.encode(self._actor_obs(obs))
        return self.value_head(x[:, : self.critic.n_query].mean(dim=1), obs)

    # ------------------------------------------------------------------ SB3 interface
    def forward(  # type: ignore[override]
        self, obs: dict[str, torch.Tensor], deterministic: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        dist = self.distribution(self.mean_plan(obs), obs)
        if deterministic:
            actions = dist.mode()
        elif isinstance(dist, SpeedLateralGaussian):
            actions = dist.sample(self._exploration_noise(dist.normal.loc.shape))
        else:
            actions = dist.sample()
        return actions, self.predict_values(obs), dist.log_prob(actions)

    def _exploration_noise(self, shape: torch.Size) -> torch.Tensor | None:
        """The standard-normal draw of the rollout's samples. With ``noise_hold`` k > 1 each
        env's lateral draw is held for k decisions (k x 0.25 s), as gSDE's
        ``sde_sample_freq`` holds its noise: a lateral draw renewed at every decision is
        smoothed away by the path's controller, so one sample changes little of what follows
        and its advantage is mostly noise, while a held one moves the car for the length of a
        manoeuvre. The target speed's draw stays new at every decision: a slow draw held for
        seconds would make stopping short look like the way through every scene. Each action
        is still N(mean, std) on its own, the probability PPO's ratio reads. None: new draws
        each decision."""
        if self.noise_hold == 1:
            return None
        held = self._held_noise
        if held is None or held.shape != shape or self._held_uses >= self.noise_hold:
            held = self._held_noise = torch.randn(shape, device=self.device)
            self._held_uses = 0
        self._held_uses += 1
        return torch.cat([torch.randn(shape[0], 1, device=self.device), held[:, 1:]], dim=1)

    def evaluate_actions(  # type: ignore[override]
        self, obs: dict[str, torch.Tensor], actions: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        dist = self.distribution(self.mean_plan(obs), obs)
        return self.predict_values(obs), dist.log_prob(actions), dist.entropy()

    def get_distribution(self, obs: dict[str, torch.Tensor]) -> Any:  # type: ignore[override]
        return _SB3Distribution(self.distribution(self.mean_plan(obs), obs))

    def _predict(self, observation: Any, deterministic: bool = False) -> torch.Tensor:
        dist = self.distribution(self.mean_plan(observation), observation)
        return dist.mode() if deterministic else dist.sample()


def held_actor_parameters(actor: PlanT, names: tuple[str, ...]) -> list[nn.Parameter]:
    """The actor's parameters whose names start with one of ``names`` (module or parameter
    names, e.g. ``query`` or ``path_head.out``); a name that matches none raises, listing the
    top-level names there are. The crash map is never held."""
    params = [(n, p) for n, p in actor.named_parameters() if n != "crash_speed_map"]
    held = []
    for name in names:
        matched = [p for n, p in params if n == name or n.startswith(name + ".")]
        if not matched:
            tops = sorted({n.split(".")[0] for n, _ in params})
            raise ValueError(f"held_parameters: {name!r} names no PlanT parameter; its modules: {tops}")
        held += matched
    return held


class _SB3Distribution:
    """What SB3 code outside training asks of ``get_distribution`` (``get_actions``)."""

    def __init__(self, dist: PlanGaussian | SpeedLateralGaussian) -> None:
        self.dist = dist

    def get_actions(self, deterministic: bool = False) -> torch.Tensor:
        return self.dist.mode() if deterministic else self.dist.sample()

    def log_prob(self, actions: torch.Tensor) -> torch.Tensor:
        return self.dist.log_prob(actions)

    def entropy(self) -> torch.Tensor:
        return self.dist.entropy()


def parameter_drift(policy: PlanTPolicy) -> dict[str, dict[str, float]]:
    """Per top-level actor module: relative L2 distance of its weights from the BC weights;
    the log-std; the crash response's gain and offset."""
    out = weight_drift(policy.actor, policy.reference)
    out["log_std"] = {
        "value": float(np.mean(policy.log_std.detach().numpy())),
        "parameters": policy.log_std.numel(),
    }
    return out


def weight_drift(model: PlanT, reference: PlanT) -> dict[str, dict[str, float]]:
    """Per top-level module of ``model``: the relative L2 distance of its weights from
    ``reference``'s, and the crash response's gain and offset where it has one."""
    ref = dict(reference.named_parameters())
    groups: dict[str, list[float]] = {}
    for name, p in model.named_parameters():
        if name == "crash_speed_map":  # given as gain and offset below: from 0, a relative L2 means nothing
            continue
        top = name.split(".")[0]
        d = float((p.detach() - ref[name].detach()).pow(2).sum())
        n = float(ref[name].detach().pow(2).sum())
        acc = groups.setdefault(top, [0.0, 0.0, 0.0])
        acc[0] += d
        acc[1] += n
        acc[2] += p.numel()
    out: dict[str, dict[str, float]] = {
        top: {"relative_l2": math.sqrt(d / max(n, 1e-12)), "parameters": int(k)}
        for top, (d, n, k) in groups.items()
    }
    speed_map = model.crash_speed_map
    if speed_map is not None:
        log_gain, offset = (float(v) for v in speed_map.detach())
        out["crash_speed_map"] = {"gain": math.exp(log_gain), "offset": offset, "parameters": 2}
    return out
