"""PPO fine-tuning of a BC PlanT with stable-baselines3.

``finetune_run(init, out, cfg)`` builds ``PlanTPolicy`` from the BC checkpoint, runs
``RegularisedPPO`` over the suite's train split and writes to ``out`` (one seed; several
seeds train one such run each into ``out/seed_<n>/``, ``soup.py``; the entry point of both
is ``finetune.py``):

- ``config.json``: the resolved fine-tuning config;
- ``ppo.zip``: SB3's save of the whole algorithm (policy, optimizer, counters), written to a
  temporary file and renamed after every iteration, so a killed run resumes from the last
  finished iteration (``finetune`` again with the same ``out``);
- ``model.pt``: the actor as a PlanT checkpoint (what ``evaluate --driver ppo:OUT`` reads),
  and ``checkpoints/iter_K.pt`` at every closed-loop evaluation;
- ``eval_history.jsonl``: the periodic closed-loop evaluations on the validation split;
- ``tb/``: TensorBoard (SB3's own names: ``rollout/``, ``train/``, ``time/``; ours:
  ``reward/<term>``, ``eval/ds``, ``eval/collisions_per_km``, ``eval/post_crash_m``,
  ``train/bc_reg``, ``train/bc_coef``, ``train/bc_lateral_reg``, ``train/lateral_shift``,
  ``train/lateral_asymmetry``, ``train/actor_frozen``,
  ``train/crash_speed_gain``, ``train/crash_speed_offset``);
- ``param_drift.json``: how far each actor module moved from the BC weights.

``RegularisedPPO`` is SB3's PPO with its one ``train`` override: the clipped surrogate and
value loss as SB3 computes them, plus (1) a critic warm-up, the actor frozen for the first
``critic_warmup_iters`` iterations while the fresh value head learns, (2) a regulariser
``bc_coef x mean((plan - plan_BC)^2)`` toward the frozen BC plan whose coefficient decays
linearly to 0 over ``bc_decay_iters`` iterations (the whole run by default), and, held over
the run and off by default, ``bc_lateral_coef x mean((lateral - lateral_BC)^2)`` on the
sampler's lateral offset, ``lateral_shift_coef x mean(lateral - lateral_BC)^2`` on the
minibatch's shared lateral change and ``lateral_mirror_coef x mean((change + change in the
mirrored scene)^2)`` (``PlanTPolicy.lateral_asymmetry``), (3) separate
learning rates for actor and critic (the critic's ``critic_lr_scale`` times higher; SB3
would set one for all); (4) a baseline of its own for the post-crash rows
(``crash_baseline``, on by default); (5) ``value_epochs`` more epochs of the value loss
alone after each update, as Phasic Policy Gradient (Cobbe et al., 2021) trains a separate
critic longer than the policy: the critic here is its own copy of the encoder, so this
moves nothing the actor reads.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.utils import explained_variance
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv
from torch.nn import functional as F
from tqdm import tqdm

from plantrl import atomic
from plantrl.eval.closed_loop import evaluate
from plantrl.policies import checkpoint
from plantrl.policies.plant import ModelConfig, PlanT, collided_rows, resolve_device
from plantrl.policies.sb3_policy import PlanTPolicy, parameter_drift
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ray_vec_env import RayVecEnv
from plantrl.rl_finetune.rewards import TERMS
from plantrl.rl_finetune.suite_env import make_env


def centred_within_crashes(adv: torch.Tensor, obs: dict[str, torch.Tensor]) -> torch.Tensor:
    """Advantages with the post-crash rows' own mean taken out of theirs.

    The crash response learns from a few post-crash rows per minibatch. What sets their
    advantage is mostly how far the critic is off in those rare states, the same for every
    action, while the part the sampled speed decides is small. A baseline per group of
    states, which does not depend on the action, leaves the policy gradient as it was in
    expectation and removes that shared part. Needs two post-crash rows or more."""
    if "collided" not in obs:
        return adv
    crashed = collided_rows(obs["collided"])
    if int(crashed.sum()) < 2:
        return adv
    return torch.where(crashed, adv - adv[crashed].mean(), adv)


def keep_brake_only(speed_map: torch.Tensor | None) -> None:
    """Puts the crash map back on log-gain <= 0 and offset <= 0 after an optimizer step
    (projected gradient descent), so that after a crash a plan may get slower, never faster.
    In training, not in the forward pass: a checkpoint keeps the meaning it was saved with."""
    if speed_map is not None:
        with torch.no_grad():
            speed_map.clamp_(max=0.0)


def group_learning_rate(
    group: str, lr_now: float, lr_start: float, scales: dict[str, float], hold_crash_lr: bool
) -> float:
    """One optimizer group's learning rate: the schedule's rate now (its start for the crash
    response when ``hold_crash_lr``), times the group's scale (1 for the actor)."""
    base = lr_start if group == "crash" and hold_crash_lr else lr_now
    return base * scales.get(group, 1.0)


class RegularisedPPO(PPO):
    """PPO with critic warm-up, a decaying BC regulariser, per-group learning rates and
    optional value-only epochs."""

    policy: PlanTPolicy

    def __init__(
        self,
        *args: Any,
        critic_warmup_iters: int = 0,
        bc_coef: float = 0.0,
        bc_decay_iters: int = 1,
        bc_lateral_coef: float = 0.0,
        lateral_shift_coef: float = 0.0,
        lateral_mirror_coef: float = 0.0,
        critic_lr_scale: float = 10.0,
        crash_lr_scale: float = 1.0,
        hold_crash_lr: bool = False,
        crash_baseline: bool = False,
        crash_brake_only: bool = False,
        train_planner: bool = True,
        value_epochs: int = 0,
        **kwargs: Any,
    ) -> None:
        self.critic_warmup_iters = critic_warmup_iters
        self.value_epochs = value_epochs
        self.bc_coef = bc_coef
        self.bc_decay_iters = max(1, bc_decay_iters)
        self.bc_lateral_coef = bc_lateral_coef
        self.lateral_shift_coef = lateral_shift_coef
        self.lateral_mirror_coef = lateral_mirror_coef
        self.critic_lr_scale = critic_lr_scale
        self.crash_lr_scale = crash_lr_scale
        self.hold_crash_lr = hold_crash_lr
        self.crash_baseline = crash_baseline
        self.crash_brake_only = crash_brake_only
        self.train_planner = train_planner
        self.iterations_trained = 0
        super().__init__(*args, **kwargs)

    def current_bc_coef(self) -> float:
        return self.bc_coef * max(0.0, 1.0 - self.iterations_trained / self.bc_decay_iters)

    def train(self) -> None:
        self.policy.set_training_mode(True)
        lr = self.lr_schedule(self._current_progress_remaining)
        scales = {"critic": self.critic_lr_scale, "crash": self.crash_lr_scale}
        if not self.train_planner:  # PlanT's weights and the log-std stay; Adam at rate 0 moves nothing
            scales["actor"] = 0.0
        start_lr = self.lr_schedule(1.0)  # progress_remaining is 1 at the start
        for group in self.policy.optimizer.param_groups:
            name = group.get("name", "actor")
            group["lr"] = group_learning_rate(name, lr, start_lr, scales, self.hold_crash_lr)
        self.logger.record("train/learning_rate", lr)
        clip = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        frozen = self.iterations_trained < self.critic_warmup_iters
        bc_coef = self.current_bc_coef()
        terms = (
            "pg",
            "value",
            "entropy",
            "kl",
            "clip",
            "bc_reg",
            "bc_lateral_reg",
            "lateral_shift",
            "lateral_asymmetry",
            "loss",
        )
        # the frozen BC plans, one forward pass a minibatch for all the regularisers that read them
        lateral_coefs = (self.bc_lateral_coef, self.lateral_shift_coef, self.lateral_mirror_coef)
        needs_reference = max(bc_coef, *lateral_coefs) > 0
        logs: dict[str, list[float]] = {k: [] for k in terms}
        stop = False  # SB3's target_kl rule: no more actor steps once the policy moved too far
        for _ in range(self.n_epochs):
            if stop:
                break
            for batch in self.rollout_buffer.get(self.batch_size):
                obs = batch.observations
                # evaluate_actions, with the actor's mean kept for the regulariser (one forward)
                mean = self.policy.mean_plan(obs)  # type: ignore[arg-type]
                dist = self.policy.distribution(mean, obs)  # type: ignore[arg-type]
                log_prob, entropy = dist.log_prob(batch.actions), dist.entropy()
                values = self.policy.predict_values(obs)  # type: ignore[arg-type]
                adv = batch.advantages
                if self.normalize_advantage and len(adv) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                if self.crash_baseline:
                    adv = centred_within_crashes(adv, obs)  # type: ignore[arg-type]
                log_ratio = log_prob - batch.old_log_prob
                ratio = torch.exp(log_ratio)
                pg_loss = -torch.min(adv * ratio, adv * ratio.clamp(1 - clip, 1 + clip)).mean()
                value_loss = F.mse_loss(batch.returns, values.flatten())
                entropy_loss = -entropy.mean()
                loss = self.vf_coef * value_loss
                bc_reg = bc_lateral_reg = lateral_shift = lateral_asymmetry = torch.zeros(())
                with torch.no_grad():
                    kl = float(((ratio - 1) - log_ratio).mean())
                if self.target_kl is not None and kl > 1.5 * self.target_kl and not frozen:
                    stop = True
                    break
                if not frozen:
                    reference = (
                        self.policy.reference_plan(obs) if needs_reference else None  # type: ignore[arg-type]
                    )
                    if bc_coef > 0:
                        bc_reg = self.policy.bc_distance(obs, mean, reference)  # type: ignore[arg-type]
                    if self.bc_lateral_coef > 0:
                        bc_lateral_reg = self.policy.bc_lateral_distance(obs, mean, reference)  # type: ignore[arg-type]
                    if self.lateral_shift_coef > 0:
                        lateral_shift = self.policy.lateral_shift(obs, mean, reference)  # type: ignore[arg-type]
                    if self.lateral_mirror_coef > 0:
                        lateral_asymmetry = self.policy.lateral_asymmetry(obs, mean, reference)  # type: ignore[arg-type]
                    loss = (
                        loss
                        + pg_loss
                        + self.ent_coef * entropy_loss
                        + bc_coef * bc_reg
                        + self.bc_lateral_coef * bc_lateral_reg
                        + self.lateral_shift_coef * lateral_shift
                        + self.lateral_mirror_coef * lateral_asymmetry
                    )
                self.policy.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                if self.crash_brake_only:
                    keep_brake_only(self.policy.actor.crash_speed_map)
                logs["kl"].append(kl)
                logs["clip"].append(float(((ratio - 1).abs() > clip).float().mean()))
                for key, value in (
                    ("pg", pg_loss),
                    ("value", value_loss),
                    ("entropy", entropy_loss),
                    ("bc_reg", bc_reg),
                    ("bc_lateral_reg", bc_lateral_reg),
                    ("lateral_shift", lateral_shift),
                    ("lateral_asymmetry", lateral_asymmetry),
                    ("loss", loss),
                ):
                    logs[key].append(value.item())
            self._n_updates += 1
        if self.value_epochs:
            logs["value_only"] = self._fit_values(self.value_epochs)
        self.iterations_trained += 1
        explained = explained_variance(
            self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()
        )
        record = self.logger.record
        record("train/early_stopped", float(stop))
        if not logs["pg"]:  # stopped before the first step
            return
        record("train/policy_gradient_loss", float(np.mean(logs["pg"])))
        record("train/value_loss", float(np.mean(logs["value"])))
        if "value_only" in logs:
            record("train/value_only_loss", float(np.mean(logs["value_only"])))
        record("train/entropy_loss", float(np.mean(logs["entropy"])))
        record("train/approx_kl", float(np.mean(logs["kl"])))
        record("train/clip_fraction", float(np.mean(logs["clip"])))
        record("train/loss", float(np.mean(logs["loss"])))
        record("train/explained_variance", float(explained))
        record("train/std", float(torch.exp(self.policy.log_std.detach()).mean()))
        record("train/n_updates", self._n_updates, exclude="tensorboard")
        record("train/clip_range", clip)
        record("train/bc_reg", float(np.mean(logs["bc_reg"])))
        record("train/bc_coef", bc_coef)
        record("train/bc_lateral_reg", float(np.mean(logs["bc_lateral_reg"])))
        record("train/lateral_shift", float(np.mean(logs["lateral_shift"])))
        record("train/lateral_asymmetry", float(np.mean(logs["lateral_asymmetry"])))
        record("train/actor_frozen", float(frozen))
        speed_map = self.policy.actor.crash_speed_map
        if speed_map is not None:
            record("train/crash_speed_gain", float(speed_map[0].detach().exp()))
            record("train/crash_speed_offset", float(speed_map[1].detach()))

    def _fit_values(self, epochs: int) -> list[float]:
        """``epochs`` passes of the value loss alone over the rollout. Only the critic's
        parameters get a gradient, and Adam skips a parameter whose gradient is None."""
        losses = []
        for _ in range(epochs):
            for batch in self.rollout_buffer.get(self.batch_size):
                values = self.policy.predict_values(batch.observations)  # type: ignore[arg-type]
                loss = F.mse_loss(batch.returns, values.flatten())
                self.policy.optimizer.zero_grad(set_to_none=True)
                (self.vf_coef * loss).backward()
                torch.nn.utils.clip_grad_norm_(self.policy.critic_parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                losses.append(loss.item())
        return losses


# ---------------------------------------------------------------------------- callbacks
class RewardTermLogger(BaseCallback):
    """``reward/<term>``: each term's mean weighted value per decision over the rollout."""

    def _on_rollout_start(self) -> None:
        self.sums = dict.fromkeys(TERMS, 0.0)
        self.n = 0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            for name, value in info.get("reward_terms", {}).items():
                self.sums[name] += value
            self.n += 1
        return True

    def _on_rollout_end(self) -> None:
        for name, total in self.sums.items():
            self.logger.record(f"reward/{name}", total / max(self.n, 1))


class SaveAndEvaluate(BaseCallback):
    """After each rollout (before the update that follows it): export the actor, every
    ``eval_every`` iterations score it closed-loop on the eval split; after each update the
    trainer saves ``ppo.zip`` (see ``finetune``)."""

    def __init__(self, out: Path, cfg: FinetuneConfig) -> None:
        super().__init__()
        self.out, self.cfg = out, cfg

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        model: RegularisedPPO = self.model  # type: ignore[assignment]
        it = model.iterations_trained
        export(model.policy, self.out / "model.pt", {"iteration": it, "decisions": model.num_timesteps})
        if self.cfg.eval_every and it % self.cfg.eval_every == 0:
            summary = evaluate_policy_file(
                self.out, it, self.cfg.suite, self.cfg.eval_split, self.cfg.eval_routes, self.cfg.eval_workers
            )
            self.logger.record("eval/ds", summary["ds"])
            self.logger.record("eval/rc", summary["rc"])
            self.logger.record("eval/collisions_per_km", summary["collisions_per_km"]["all"])
            self.logger.record("eval/post_crash_m", summary["post_crash_m"])
            row = {
                "iteration": it,
                "decisions": model.num_timesteps,
                **{k: summary[k] for k in ("ds", "rc", "success_rate", "post_crash_m")},
                "collisions_per_km": summary["collisions_per_km"]["all"],
            }
            history = self.out / "eval_history.jsonl"
            done = history.read_text().splitlines() if history.exists() else []
            if not any(json.loads(line)["iteration"] == it for line in done):  # a resume redoes it
                with open(history, "a") as f:
                    f.write(json.dumps(row) + "\n")


def export(policy: PlanTPolicy, path: Path, meta: dict[str, Any]) -> Path:
    """The actor as a PlanT checkpoint with the BC model's own config (the policy runs it
    without dropout; evaluation runs in eval mode either way)."""
    model = PlanT(ModelConfig(**policy.plant_config))
    model.load_state_dict(policy.actor.state_dict())
    return checkpoint.save(path, model, meta)


def evaluate_policy_file(
    out: Path, iteration: int, suite: str, split: str, routes: int, workers: int
) -> dict[str, Any]:
    ckpt = out / "checkpoints" / f"iter_{iteration:04d}.pt"
    ckpt.parent.mkdir(parents=True, exist_ok=True)
    atomic.write_bytes(ckpt, (out / "model.pt").read_bytes())
    return evaluate(f"ppo:{ckpt}", suite, split, out / "eval" / f"iter_{iteration:04d}", workers, routes)


# ---------------------------------------------------------------------------- entry


def make_vec_env(cfg: FinetuneConfig) -> VecEnv:
    def factory(i: int):
        return lambda: Monitor(
            make_env(
                cfg.suite,
                cfg.split,
                cfg.seed * 1000 + i,
                cfg.reward,
                cfg.gamma,
                crash_injection=cfg.crash_injection,
                pose_injection=cfg.pose_injection,
                focus=cfg.focus,
                focus_share=cfg.focus_share,
                focus_weights=cfg.focus_weights,
            )
        )

    fns = [factory(i) for i in range(cfg.n_envs)]
    if cfg.vec_env == "ray":  # the envs in Ray actors, on the cluster RAY_ADDRESS names
        return RayVecEnv(fns)
    if cfg.vec_env == "subproc" and cfg.n_envs > 1:
        return SubprocVecEnv(fns, start_method="spawn")
    return DummyVecEnv(fns)


def start_run_folder(init: Path, out: Path, cfg: FinetuneConfig) -> Path:
    """Checks ``init`` and a config already in ``out``, writes ``out/config.json``; returns
    the resolved checkpoint. A resumed run may be given a longer budget; anything else must
    match (a config.json written before ``seeds`` existed reads as its one seed, one without a
    field added since as that field's default); the soup of several runs may change too
    (``soup.py`` remakes ``model.pt`` from the same runs)."""
    out.mkdir(parents=True, exist_ok=True)
    ckpt = checkpoint.resolve(init)
    if checkpoint.load(ckpt)[0].cfg.map_token:
        raise ValueError(
            f"{ckpt}: a model with the map token; fine-tuning renders no map rasters yet, "
            "so it takes models without it only"
        )
    config_path = out / "config.json"
    resolved = json.loads(json.dumps({"init": str(ckpt), "finetune": cfg.to_dict()}))
    if config_path.exists():
        saved = json.loads(config_path.read_text())
        saved_cfg, mine = dict(saved.get("finetune", {})), dict(resolved["finetune"])
        # read back as today's config, fields added since at their defaults; one this code
        # cannot read stays as it is, differs, and the check below says so
        with contextlib.suppress(ValueError, TypeError):
            saved_cfg = json.loads(json.dumps(FinetuneConfig.from_dict(saved_cfg).to_dict()))
        for d in (saved_cfg, mine):  # what may change on a resume: more decisions, another soup
            d.pop("total_decisions", None)
            d.pop("soup", None)
        if (saved.get("init"), saved_cfg) != (resolved["init"], mine):
            raise ValueError(f"{out}: a run with another config or init is there; use a new --out")
    atomic.write_json(config_path, resolved)
    return ckpt


def finetune_run(
    init: Path,
    out: Path,
    cfg: FinetuneConfig,
    progress_bar: bool = True,
    bar_position: int = 0,
    device: str = "cpu",
    torch_threads: int | None = None,
) -> dict[str, Any]:
    """Run (or resume) one PPO run (``cfg`` with one seed) into ``out``; returns its summary.
    ``device``: where the learner sits (``auto``, ``cpu`` or ``cuda``, as ``train-bc`` takes it).
    ``torch_threads``: the learner's threads in place of ``cfg.torch_threads``, for runs that
    share the cores (``soup.learner_threads``); not part of the config, so a resume may
    change it."""
    torch.set_num_threads(torch_threads or cfg.torch_threads)
    learner_device = resolve_device(device)
    out = Path(out)
    with atomic.hold(out):
        ckpt = start_run_folder(init, out, cfg)
        done = out / "finetune.json"
        if done.exists() and (out / "model.pt").exists():
            summary = json.loads(done.read_text())
            if summary["decisions"] >= cfg.total_decisions:  # finished: keep its record (its timing)
                return summary
        zip_path = out / "ppo.zip"
        venv = make_vec_env(cfg)
        try:
            if zip_path.exists():
                model = RegularisedPPO.load(zip_path, env=venv, device=learner_device)
            else:
                model = RegularisedPPO(
                    PlanTPolicy,
                    venv,
                    learning_rate=lambda progress: cfg.lr * progress,
                    n_steps=cfg.n_steps,
                    batch_size=cfg.batch_size,
                    n_epochs=cfg.n_epochs,
                    gamma=cfg.gamma,
                    gae_lambda=cfg.gae_lambda,
                    clip_range=cfg.clip_range,
                    ent_coef=cfg.ent_coef,
                    vf_coef=cfg.vf_coef,
                    max_grad_norm=cfg.max_grad_norm,
                    target_kl=cfg.target_kl,
                    tensorboard_log=str(out / "tb"),
                    policy_kwargs=cfg.policy_kwargs(ckpt),
                    critic_warmup_iters=cfg.critic_warmup_iters,
                    bc_coef=cfg.bc_coef,
                    bc_decay_iters=cfg.resolved_bc_decay_iters,
                    bc_lateral_coef=cfg.bc_lateral_coef,
                    lateral_shift_coef=cfg.lateral_shift_coef,
                    lateral_mirror_coef=cfg.lateral_mirror_coef,
                    critic_lr_scale=cfg.critic_lr_scale,
                    value_epochs=cfg.value_epochs,
                    crash_lr_scale=cfg.crash_lr / cfg.lr,
                    hold_crash_lr=cfg.hold_crash_lr,
                    crash_baseline=cfg.crash_baseline,
                    crash_brake_only=cfg.crash_brake_only,
                    train_planner=cfg.train_planner,
                    seed=cfg.seed,
                    device=learner_device,
                    verbose=0,
                )
                model.policy_kwargs["bc_state"] = None  # the weights live in the policy; not twice in ppo.zip
            remaining = cfg.total_decisions - model.num_timesteps
            start = time.perf_counter()
            start_decisions = model.num_timesteps
            if remaining > 0:
                callbacks = [RewardTermLogger(), SaveAndEvaluate(out, cfg), _SaveZip(zip_path)]
                if progress_bar:
                    callbacks.append(
                        _Progress(cfg.total_decisions, model.num_timesteps, cfg.seed, bar_position)
                    )
                model.learn(
                    remaining, callback=CallbackList(callbacks), reset_num_timesteps=False, tb_log_name="ppo"
                )
            elapsed = time.perf_counter() - start
            save_zip(model, zip_path)
            export(
                model.policy,
                out / "model.pt",
                {"iteration": model.iterations_trained, "decisions": model.num_timesteps},
            )
            drift = parameter_drift(model.policy)
            atomic.write_json(out / "param_drift.json", drift)
            summary = {
                "decisions": int(model.num_timesteps),
                "iterations": int(model.iterations_trained),
                "seconds": elapsed,
                "decisions_per_s": (model.num_timesteps - start_decisions) / max(elapsed, 1e-9),
                "torch_threads": torch.get_num_threads(),  # the learner's, as this session ran
                "param_drift": drift,
            }
            atomic.write_json(out / "finetune.json", summary)
            return summary
        finally:
            venv.close()


class _Progress(BaseCallback):
    """A tqdm bar over decisions (SB3's own bar needs ``rich``, which we do not install)."""

    def __init__(self, total: int, done: int, seed: int, position: int) -> None:
        super().__init__()
        self.total, self.done, self.seed, self.position = total, done, seed, position

    def _on_training_start(self) -> None:
        self.bar = tqdm(
            total=self.total,
            initial=self.done,
            desc=f"finetune seed {self.seed}",
            unit="decision",
            position=self.position,  # runs trained at once keep a line each
        )

    def _on_step(self) -> bool:
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()


class _SaveZip(BaseCallback):
    """Saves the algorithm after each update: SB3 calls ``_on_rollout_start`` right after
    ``train``, so the file always holds a finished iteration."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps == 0:
            return
        save_zip(self.model, self.path)


def save_zip(model: Any, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")  # a suffix, so SB3 does not append ".zip"
    model.save(tmp)
    os.replace(tmp, path)
