"""``FinetuneConfig``: the typed config of PPO fine-tuning, one run or several.

Each default carries a one-line reason; what else was measured is in docs/ppo.md,
"Alternatives measured".
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plantrl.policies.sb3_policy import CRITIC_TOKENS, SAMPLERS, PlanTPolicy
from plantrl.rl_finetune.rewards import RewardConfig
from plantrl.settings import build

SOUPS = ("greedy", "uniform")
VEC_ENVS = ("subproc", "dummy", "ray")
AUTO_FOCUS_BY = ("shortfall", "collisions")  # auto_focus.py


@dataclass(frozen=True)
class FinetuneConfig:
    """PPO fine-tuning of a BC PlanT. Each default's reason is one line; the measurements
    behind them are in docs/ppo.md ("Alternatives measured")."""

    suite: str = "short"  # the suite whose train split PPO drives
    split: str = "train"
    eval_split: str = "val"  # periodic evaluation and the greedy soup: never test or probe seeds
    # PPO env steps (0.25 s decisions), 180 iterations: a third of it left post-crash driving high
    total_decisions: int = 92_160
    n_envs: int = 4  # env processes; with n_steps, 512 decisions an iteration
    # "subproc"; "dummy" (one process: for tests and debugging); "ray" (envs in Ray actors)
    vec_env: str = "subproc"
    n_steps: int = 128  # per env and iteration
    batch_size: int = 256  # 2 minibatches an epoch
    n_epochs: int = 2  # SB3 uses 10; with these sizes the update already costs twice the rollout
    gamma: float = 0.99  # SB3's default: about 25 s of horizon at 4 Hz
    gae_lambda: float = 0.95  # SB3's default
    clip_range: float = 0.2  # SB3's default
    lr: float = 1e-5  # the actor's, decaying to 0; 3e-5 made first updates with approx_kl 0.5
    critic_lr_scale: float = 10.0  # the fresh critic learns 10x faster than the pretrained actor
    # epochs of the value loss alone after each update (RegularisedPPO); 4 tripled the critic's
    # explained variance in the quick preset and left DS as it was (docs/ppo.md, "The main job")
    value_epochs: int = 0
    max_grad_norm: float = 0.5  # SB3's default
    vf_coef: float = 0.5  # SB3's default
    ent_coef: float = 0.0  # SB3's default: no push toward a wider Gaussian than log_std_init
    target_kl: float | None = 0.02  # SB3's early stop of an update (None: off); keeps steps small
    # a Gaussian over the target speed and a lateral shift; over the whole plan (56 numbers)
    # one Adam step already passed target_kl, and the actor did not move; "speed": the target
    # speed alone, the path's lateral offset left to the head
    sampler: str = "speed_lateral"
    # decisions one lateral exploration draw is held for (PlanTPolicy._exploration_noise); 1: a
    # new draw each decision; 8 with lateral_mirror_coef gained the quick preset's obstacle
    # families and lost InvadingTurn (docs/ppo.md, "The main job")
    noise_hold: int = 1
    # the critic reads the encoder through one learned token ("value"); "plan" runs a quarter slower
    critic_token: str = "value"
    # None: per sampler ("plan" -2, "speed_lateral" -1: about 0.4 m/s and 0.4 m, small enough
    # that the first rollouts drive like the BC model)
    log_std_init: float | None = None
    # false: PlanT's weights (and the log-std) stay as IL left them; PPO trains the crash map
    # and the critic only
    train_planner: bool = True
    critic_warmup_iters: int = 5  # the actor frozen while the fresh value head learns
    bc_coef: float = 1.0  # weight of mean((plan - plan_BC)^2), the guard against forgetting
    # None: it decays over the whole run; gone after a third, a longer run fell apart late
    bc_decay_iters: int | None = None
    # weight of mean((lateral - lateral_BC)^2), m^2, the sampler's lateral offset, held over
    # the whole run; 0: off
    bc_lateral_coef: float = 0.0
    # weight of (the minibatch's mean lateral - lateral_BC)^2, m^2: the lateral change that all
    # scenes share, where one per scene averages out (a minibatch's decisions come from one
    # iteration's n_envs episodes or a few more); 0: off
    lateral_shift_coef: float = 0.0
    # weight of mean((change + change in the mirrored scene)^2), m^2, the lateral change from
    # BC that the scene's geometry does not explain (``PlanTPolicy.lateral_asymmetry``); 0: off
    lateral_mirror_coef: float = 0.0
    # PlanT parameters (names or name prefixes, e.g. "query") that PPO leaves as BC had them
    held_parameters: tuple[str, ...] = ()
    # the two-number affine map of the target speed after a crash; without it post-crash
    # driving stayed at 95 to 137 % of IL's
    crash_response: bool = True
    # the map's own rate (the actor's 1e-5 would hardly move two numbers); with the map
    # brake-only, 0.5 learned the stop in 12 iterations where 0.2 did not (docs/ppo.md)
    crash_lr: float = 0.5
    hold_crash_lr: bool = True  # held while the others decay: a decayed rate ran out before the stop
    # the map may only brake (gain <= 1, offset <= 0, kept so after every step): a run with a
    # free map learned to speed up after a crash (gain 0.44 and +2.1 m/s; docs/ppo.md)
    crash_brake_only: bool = True
    crash_speed_std: float = 3.0  # m/s, the sampled target speed's spread after a crash (0: the log-std's)
    # the post-crash rows' mean advantage taken out within each minibatch: with it the map
    # learned to stop in every seed tried
    crash_baseline: bool = True
    # post-crash rows' gradient reaches only the crash map and log-std; off, as on it cost DS
    isolate_crash_rows: bool = False
    # the share of training episodes given one crash no driver avoids (suite_env.CrashInjection):
    # the policy's own crashes are few, so what follows one is seen in few rollouts
    crash_injection: float = 0.5
    # the share of obstacle-scene training episodes that start 10 to 40 m before the obstacle,
    # the ego turned up to 30 degrees either way (suite_env.PoseInjection); off by default, as
    # its gain is measured from too few IL seeds (docs/ppo.md, "with pose injection")
    pose_injection: float = 0.0
    # the share of training episodes drawn from the ``focus`` scenarios only (suite_env.SuiteEnv),
    # e.g. ("invading_turn",), where most of the IL's collisions are; off by default
    focus: tuple[str, ...] = ()
    focus_share: float = 0.0
    # one weight per ``focus`` scenario for that share's draw (empty: by their route counts)
    focus_weights: tuple[float, ...] = ()
    # k > 0: before PPO the IL drives the first k train routes of each scenario, and
    # ``focus``, ``focus_weights`` become the scenarios it fails on, weighted by
    # ``auto_focus_by`` (auto_focus.py); off by default
    auto_focus: int = 0
    # "shortfall": 100 - mean DS; "collisions": collisions per route, what the reward penalises
    auto_focus_by: str = "shortfall"
    eval_every: int = 15  # iterations between validation evaluations (0: never); 12 in a default run
    eval_routes: int = 22  # the first routes of the eval split: 2 per short family
    eval_workers: int = 2
    # the learner's, per run; runs trained at once get fewer where the cores are fewer than
    # their threads (soup.learner_threads)
    torch_threads: int = 2
    # one run per seed; three because runs from one model end far apart
    # (collisions 38 to 87 % of IL's), and their soup drives better than a run on average
    seeds: tuple[int, ...] = (10, 11, 12)
    # how several runs make model.pt: "greedy" (Wortsman et al., 2022) keeps a run in the
    # weight mean only if validation DS does not fall with it; "uniform" means all runs
    soup: str = "greedy"
    reward: RewardConfig = dataclasses.field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        seeds = (self.seeds,) if isinstance(self.seeds, int) else tuple(self.seeds)
        object.__setattr__(self, "seeds", seeds)  # a list from JSON or --set, kept hashable
        if not seeds or len(set(seeds)) != len(seeds) or not all(isinstance(s, int) for s in seeds):
            raise ValueError(f"FinetuneConfig.seeds must be distinct integers, at least one, got {seeds!r}")
        if self.soup not in SOUPS:
            raise ValueError(f"FinetuneConfig.soup must be one of {SOUPS}, got {self.soup!r}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"FinetuneConfig.vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        if self.noise_hold < 1:
            raise ValueError(f"FinetuneConfig.noise_hold must be >= 1 decision, got {self.noise_hold}")
        if self.noise_hold > 1 and self.sampler != "speed_lateral":
            raise ValueError(
                f"FinetuneConfig: noise_hold holds the lateral draw of sampler 'speed_lateral'; "
                f"sampler {self.sampler!r} has none to hold"
            )
        if self.value_epochs < 0:
            raise ValueError(f"FinetuneConfig.value_epochs must be >= 0, got {self.value_epochs}")
        for name in ("total_decisions", "n_envs", "n_steps", "batch_size", "n_epochs"):
            if getattr(self, name) < 1:
                raise ValueError(f"FinetuneConfig.{name} must be >= 1, got {getattr(self, name)}")
        if (self.n_steps * self.n_envs) % self.batch_size:
            raise ValueError(
                f"FinetuneConfig: n_steps x n_envs ({self.n_steps * self.n_envs}) must be a multiple "
                f"of batch_size ({self.batch_size})"
            )
        if self.lr <= 0 or self.crash_lr < 0 or self.crash_speed_std < 0:
            raise ValueError(
                f"FinetuneConfig: lr must be > 0, crash_lr and crash_speed_std >= 0, got {self.lr}, "
                f"{self.crash_lr} and {self.crash_speed_std}"
            )
        if self.sampler not in SAMPLERS:
            raise ValueError(f"FinetuneConfig.sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.critic_token not in CRITIC_TOKENS:
            raise ValueError(
                f"FinetuneConfig.critic_token must be one of {CRITIC_TOKENS}, got {self.critic_token!r}"
            )
        focus = (self.focus,) if isinstance(self.focus, str) else tuple(self.focus)
        object.__setattr__(self, "focus", focus)  # a list from JSON or --set, kept hashable
        weights = (self.focus_weights,) if isinstance(self.focus_weights, int | float) else self.focus_weights
        object.__setattr__(self, "focus_weights", tuple(float(w) for w in weights))
        if self.auto_focus < 0:
            raise ValueError(
                f"FinetuneConfig.auto_focus must be >= 0 (routes a scenario), got {self.auto_focus}"
            )
        if self.auto_focus_by not in AUTO_FOCUS_BY:
            raise ValueError(
                f"FinetuneConfig.auto_focus_by must be one of {AUTO_FOCUS_BY}, got {self.auto_focus_by!r}"
            )
        if self.auto_focus and not self.focus_share > 0:
            raise ValueError("FinetuneConfig: auto_focus > 0 needs focus_share > 0, the share it draws")
        if self.focus_share > 0 and not (focus or self.auto_focus):
            raise ValueError(
                "FinetuneConfig: focus_share > 0 needs focus, the scenarios to draw more of, or auto_focus"
            )
        if self.focus_weights and len(self.focus_weights) != len(focus):
            raise ValueError(
                f"FinetuneConfig: focus_weights needs one weight per focus scenario, got "
                f"{self.focus_weights} for {focus}"
            )
        for name in ("crash_injection", "pose_injection", "focus_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"FinetuneConfig.{name} must be in [0, 1], got {getattr(self, name)}")
        if self.split == "probe" or self.eval_split == "probe":
            raise ValueError("probe seeds are for the insight probes only")
        if (self.isolate_crash_rows or self.crash_baseline) and not self.crash_response:
            raise ValueError(
                "FinetuneConfig: isolate_crash_rows and crash_baseline (on by default) need "
                "crash_response; with crash_response=false set crash_baseline=false too"
            )
        if not (self.train_planner or self.crash_response):
            raise ValueError(
                "FinetuneConfig: with train_planner=false only the crash map learns; it needs crash_response"
            )
        for name in ("bc_lateral_coef", "lateral_shift_coef", "lateral_mirror_coef"):
            if getattr(self, name) < 0:
                raise ValueError(f"FinetuneConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.bc_decay_iters is not None and self.bc_decay_iters < 1:
            raise ValueError(f"FinetuneConfig.bc_decay_iters must be >= 1 or None, got {self.bc_decay_iters}")

    @property
    def seed(self) -> int:
        """The seed of a single run (one of ``seeds``, see ``member``)."""
        if len(self.seeds) != 1:
            raise ValueError(f"FinetuneConfig: the seeds {self.seeds} make several runs, not one")
        return self.seeds[0]

    def member(self, seed: int) -> FinetuneConfig:
        """The config of the single run with this seed."""
        return dataclasses.replace(self, seeds=(seed,))

    @property
    def iterations(self) -> int:
        """PPO iterations of the run (rollout and update), the last one possibly partial."""
        return -(-self.total_decisions // (self.n_steps * self.n_envs))

    @property
    def resolved_bc_decay_iters(self) -> int:
        return self.bc_decay_iters if self.bc_decay_iters is not None else self.iterations

    @property
    def resolved_log_std_init(self) -> float:
        if self.log_std_init is not None:
            return self.log_std_init
        return {"plan": -2.0, "speed_lateral": -1.0, "speed": -1.0}[self.sampler]

    def policy_kwargs(self, init: Path) -> dict[str, Any]:
        """PPO's ``policy_kwargs``: ``PlanTPolicy`` built from the checkpoint ``init`` with
        this config's sampler, log-std, crash response and critic."""
        return PlanTPolicy.kwargs_from_checkpoint(
            init,
            sampler=self.sampler,
            log_std_init=self.resolved_log_std_init,
            crash_response=self.crash_response,
            crash_speed_std=self.crash_speed_std,
            critic_token=self.critic_token,
            isolate_crash_rows=self.isolate_crash_rows,
            held_parameters=self.held_parameters,
            noise_hold=self.noise_hold,
        )

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FinetuneConfig:
        d = dict(d)
        if "seed" in d:  # a run's config.json from before ``seeds``: one run
            d["seeds"] = (d.pop("seed"),)
        return build(cls, d)
