"""Behaviour cloning of PlanT 2.0 on expert data, with the PlanT 2.0 recipe (FACTS.md):

- losses: L1 on waypoints x1, L1 on the path x5, two-hot cross-entropy on target speed x1
  (PATH representation), forecasting cross-entropy x1 (each object's binned pose and speed
  0.25 s later, masked where the object is gone);
- AdamW (betas 0.9 / 0.95, weight decay 0.1), batch 128, gradient clip 1.0, the learning
  rate x0.1 over the last 1/30 of the steps. The lr is 1e-3, not the paper's 1e-4: that is
  set for about 117k steps, and 30 minutes on 2 cores give about 4k. At 1e-4 the `cpu` model
  underfits (docs/plant.md);
- recovery augmentation in the loader: with probability 0.5 the ego frame is shifted
  laterally (uniform +-1 m) and rotated (uniform +-5 deg); tokens and labels move with it,
  and so does the map raster of a map-token model (resampled, nearest pixel; what the shift
  brings in from beyond the raster's edge is background);
- validation on a held-out 10 % of the routes (whole (scenario, seed) episodes).

The paper's 30 epochs over 500k samples do not fit 2 cores, so the number of steps follows
a time budget that counts loading too: the first steps are timed and the whole epochs that
fit in what is left (or, if not one fits, the part of an epoch) are fixed in the run's
config before training starts, so a resumed run follows the same curve. Nothing else
should run on the machine meanwhile: two processes sharing 2 cores slow torch's threads
more than twofold.

A run folder holds ``config.json`` (resolved), ``tb/`` (TensorBoard: ``bc/`` per loss term,
learning rate, samples/s, validation), ``state.pt`` (resume: model, optimizer, step, RNG),
``model.pt`` (the PlanT checkpoint that ``evaluate --driver bc:RUN`` reads) after every epoch.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from plantrl import atomic
from plantrl.envs.observation import MAP_RESOLUTION
from plantrl.il_pretrain.collect import load_shards
from plantrl.il_pretrain.distributed import Ranks
from plantrl.policies import checkpoint
from plantrl.policies.plant import (
    FORECAST_BINS,
    SPEED_BINS,
    PlanT,
    model_preset,
    resolve_device,
    trim_padding,
)

INPUTS = ("objects", "object_class", "route", "speed_limit")
MAP = "map"  # an optional input: datasets collected with --map-raster
LABELS = ("waypoints", "path", "target_speed", "forecast", "forecast_mask")


@dataclass(frozen=True)
class BCConfig:
    """Behaviour cloning of PlanT 2.0; "the paper's" marks the PlanT 2.0 recipe's values."""

    model_preset: str = "cpu"  # policies.plant.MODEL_PRESETS: the size meant for a 2-core CPU
    lr: float = 1e-3  # the paper's 1e-4 underfits the steps a 30-minute budget allows
    betas: tuple[float, float] = (0.9, 0.95)  # the paper's AdamW
    weight_decay: float = 0.1  # the paper's
    batch_size: int = 128  # the paper's
    grad_clip: float = 1.0  # the paper's
    epochs: int | None = None  # None: as many as fit in the time budget
    budget_min: float = 25.0  # wall minutes, loading included (``steps`` fixes the count instead)
    # Exact optimizer steps, over epochs and the budget. The budget's step count comes from
    # timing a few steps, so the same run may get 3 epochs or 4; fixed steps compare runs.
    steps: int | None = None
    augment_prob: float = 0.5  # the paper's recovery augmentation: half the samples moved
    shift_m: float = 1.0  # lateral shift, uniform in +-1 m (the paper's)
    yaw_deg: float = 5.0  # rotation, uniform in +-5 deg (the paper's)
    w_waypoints: float = 1.0  # loss weights: the paper's L1 x1 waypoints, x5 path, CE x1
    w_path: float = 5.0
    w_speed: float = 1.0
    w_forecast: float = 1.0
    val_fraction: float = 0.1  # of the routes (not samples), so validation frames are unseen scenes
    seed: int = 0
    threads: int = 2  # torch threads: the machine's 2 cores

    def __post_init__(self) -> None:
        counts = [self.batch_size] + [n for n in (self.epochs, self.steps) if n is not None]
        if min(counts) < 1 or self.budget_min <= 0 or self.lr <= 0:
            raise ValueError("BCConfig: batch_size, epochs and steps must be >= 1, budget_min and lr > 0")
        if not 0 <= self.augment_prob <= 1 or not 0 < self.val_fraction < 1:
            raise ValueError("BCConfig: augment_prob must be in [0, 1] and val_fraction in (0, 1)")


# ---------------------------------------------------------------------------- data
def to_tensors(data: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    out = {}
    for k in (*INPUTS, *LABELS):
        v = torch.from_numpy(np.ascontiguousarray(data[k]))
        out[k] = v.long() if k in ("object_class", "speed_limit") else v.float()
    if MAP in data:  # kept as uint8: 16 kB a sample, a gigabyte for 60k samples
        out[MAP] = torch.from_numpy(np.ascontiguousarray(data[MAP]))
    return out


def augment(
    batch: dict[str, torch.Tensor], prob: float, shift_m: float, yaw_deg: float, gen: torch.Generator
) -> dict[str, torch.Tensor]:
    """Recovery augmentation: move the ego frame by a lateral shift and a rotation, for a
    random part of the batch; every input and label is re-expressed in the new frame."""
    dy, phi = augment_draws(batch["objects"].shape[0], prob, shift_m, yaw_deg, gen)
    return move_frame(batch, dy, phi)


def augment_draws(
    b: int, prob: float, shift_m: float, yaw_deg: float, gen: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """``augment``'s random shift (m) and turn (rad) for ``b`` samples, 0 for those it leaves."""
    on = torch.rand(b, generator=gen) < prob
    dy = (torch.rand(b, generator=gen) * 2 - 1) * shift_m * on
    phi = (torch.rand(b, generator=gen) * 2 - 1) * math.radians(yaw_deg) * on
    return dy, phi


def move_frame(
    batch: dict[str, torch.Tensor], dy: torch.Tensor, phi: torch.Tensor
) -> dict[str, torch.Tensor]:
    """Every input and label of a batch re-expressed in the ego frame moved ``dy`` (B,) m
    to the left and turned ``phi`` (B,) rad to the left."""
    b = batch["objects"].shape[0]
    c, s = torch.cos(phi), torch.sin(phi)

    def move(pts: torch.Tensor) -> torch.Tensor:  # (B, ..., 2): p' = R(-phi) (p - (0, dy))
        x = pts[..., 0]
        y = pts[..., 1] - dy.view(b, *([1] * (pts.dim() - 2)))
        cc, ss = c.view(b, *([1] * (pts.dim() - 2))), s.view(b, *([1] * (pts.dim() - 2)))
        return torch.stack([cc * x + ss * y, -ss * x + cc * y], dim=-1)

    out = dict(batch)
    objects = batch["objects"].clone()
    real = (batch["object_class"] > 0).unsqueeze(-1)
    objects[..., :2] = torch.where(real, move(objects[..., :2]), objects[..., :2])
    objects[..., 2] = torch.where(real[..., 0], _wrap(objects[..., 2] - phi.view(b, 1)), objects[..., 2])
    out["objects"] = objects
    for key in ("route", "waypoints", "path"):
        out[key] = move(batch[key])
    forecast = batch["forecast"].clone()
    forecast[..., :2] = move(forecast[..., :2])
    forecast[..., 2] = _wrap(forecast[..., 2] - phi.view(b, 1))
    out["forecast"] = forecast
    if MAP in batch:
        out[MAP] = warp_map(batch[MAP], dy, phi)
    return out


def warp_map(raster: torch.Tensor, dy: torch.Tensor, phi: torch.Tensor) -> torch.Tensor:
    """Map rasters (B, H, W) re-cut in the frame moved by ``dy`` (m, to the left) and
    rotated by ``phi`` (rad), as ``augment`` moves the tokens: each new pixel takes the class
    of the old pixel nearest to where it lies; beyond the old raster it is background (0)."""
    b, h, _ = raster.shape  # square
    half = h * MAP_RESOLUTION / 2
    centres = half - (torch.arange(h, dtype=torch.float32) + 0.5) * MAP_RESOLUTION  # row/col -> m
    x_new, y_new = torch.meshgrid(centres, centres, indexing="ij")  # forward, left
    c, s = torch.cos(phi).view(b, 1, 1), torch.sin(phi).view(b, 1, 1)
    x_old = c * x_new - s * y_new  # p_old = R(phi) p_new + (0, dy)
    y_old = s * x_new + c * y_new + dy.view(b, 1, 1)
    grid = torch.stack([-y_old / half, -x_old / half], dim=-1)  # grid_sample's (column, row) in [-1, 1]
    out = nn.functional.grid_sample(
        raster.unsqueeze(1).float(), grid, mode="nearest", padding_mode="zeros", align_corners=False
    )
    return out.squeeze(1).round().to(raster.dtype)


def _wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


# ---------------------------------------------------------------------------- losses
def two_hot(speed: torch.Tensor) -> torch.Tensor:
    """Two-hot target over SPEED_BINS for each speed (B,) -> (B, bins)."""
    bins = torch.tensor(SPEED_BINS, dtype=speed.dtype, device=speed.device)
    v = speed.clamp(bins[0], bins[-1])
    hi = torch.searchsorted(bins, v.contiguous()).clamp(1, len(SPEED_BINS) - 1)
    lo = hi - 1
    w = (v - bins[lo]) / (bins[hi] - bins[lo])
    target = torch.zeros(speed.shape[0], len(SPEED_BINS), dtype=speed.dtype, device=speed.device)
    target.scatter_(1, lo.unsqueeze(1), (1 - w).unsqueeze(1))
    target.scatter_add_(1, hi.unsqueeze(1), w.unsqueeze(1))
    return target


def bin_index(x: torch.Tensor, n: int, lo: float, hi: float) -> torch.Tensor:
    return ((x - lo) / (hi - lo) * n).floor().long().clamp(0, n - 1)


def bc_losses(
    model: PlanT,
    out: dict[str, torch.Tensor],
    batch: dict[str, torch.Tensor],
    cfg: BCConfig,
    ranks: Ranks | None = None,
    share: float = 1.0,
) -> dict[str, torch.Tensor]:
    """The loss terms of a batch. Data-parallel (``ranks``), each rank holds a ``share`` =
    world x its samples / all samples of the global batch, and the masked forecast is
    normalised by the mask summed over all ranks: DDP's mean of the ranks' gradients is then
    the gradient of the global batch's loss, as one process would compute it."""
    ranks = ranks or Ranks()
    terms: dict[str, torch.Tensor] = {}
    if model.cfg.has_waypoints:
        terms["waypoints_l1"] = (out["waypoints"] - batch["waypoints"]).abs().mean() * share
    if model.cfg.has_path:
        terms["path_l1"] = (out["path"] - batch["path"]).abs().mean() * share
    if "speed_logits" in out:
        target = two_hot(batch["target_speed"])
        terms["speed_ce"] = -(target * torch.log_softmax(out["speed_logits"], -1)).sum(-1).mean() * share
    if model.cfg.forecast:
        mask = batch["forecast_mask"] * model.object_visible(batch)  # no forecast of unseen objects
        denominator = (ranks.sum(mask.sum()) / ranks.world).clamp_min(1.0 / ranks.world)
        ce = torch.zeros((), dtype=mask.dtype, device=mask.device)
        for k, (name, (n, lo, hi)) in enumerate(FORECAST_BINS.items()):
            target = bin_index(batch["forecast"][..., k], n, lo, hi)
            logits = out[f"forecast_{name}"]
            per = nn.functional.cross_entropy(logits.reshape(-1, n), target.reshape(-1), reduction="none")
            ce = ce + (per * mask.reshape(-1)).sum() / denominator
        terms["forecast_ce"] = ce
    weights = {
        "waypoints_l1": cfg.w_waypoints,
        "path_l1": cfg.w_path,
        "speed_ce": cfg.w_speed,
        "forecast_ce": cfg.w_forecast,
    }
    terms["loss"] = sum(weights[k] * v for k, v in terms.items())  # type: ignore[assignment]
    return terms


# ---------------------------------------------------------------------------- training
def route_keys(raw: dict[str, np.ndarray]) -> np.ndarray:
    """One key per sample naming its route (scenario and seed), for ``split_by_route``."""
    return raw["scenario_id"] * 10_000_000 + raw["seed"]


def split_by_route(route_key: np.ndarray, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of train and validation: whole routes (scenario, seed) held out, so no
    validation sample has a near-twin from the same episode in training."""
    unique = np.unique(route_key)
    if unique.size < 2:
        raise ValueError(f"a train/validation split needs at least 2 routes, the dataset has {unique.size}")
    rng = np.random.default_rng(seed)
    n_val = min(max(1, int(round(fraction * unique.size))), unique.size - 1)
    val = np.isin(route_key, rng.choice(unique, size=n_val, replace=False))
    return np.flatnonzero(~val), np.flatnonzero(val)


def train_bc(
    data_dir: Path | list[Path],
    run_dir: Path,
    cfg: BCConfig,
    model_overrides: dict[str, Any] | None = None,
    log_every: int = 20,
    init: Path | None = None,
    device: str = "cpu",
) -> dict[str, Any]:
    """Train (or resume) a BC run; returns the final validation metrics.

    ``data_dir`` may list several datasets (the expert's and DAgger rounds). ``init``, a
    PlanT checkpoint of the same model config, starts from its weights instead of a fresh
    initialisation (a fresh optimizer; the epochs and lr schedule are this run's).

    Under ``torchrun`` (``WORLD_SIZE`` set) the ranks train one model with DDP: every rank
    draws the same permutation and augmentation and takes its part of each global batch of
    ``cfg.batch_size``; rank 0 fixes the step count (its timing) for all, and alone validates
    and writes the run folder."""
    from torch.utils.tensorboard import SummaryWriter

    dev = resolve_device(device)
    ranks = Ranks.from_env(dev)
    torch.set_num_threads(max(1, cfg.threads // ranks.world))  # the ranks share the cores
    started = time.perf_counter()  # the budget counts loading and the timing probe too
    run_dir = Path(run_dir)
    with atomic.hold(run_dir) if ranks.main else contextlib.nullcontext(run_dir):
        data_dirs = [Path(d) for d in (data_dir if isinstance(data_dir, list) else [data_dir])]
        data_key = " ".join(map(str, data_dirs))
        model_cfg = model_preset(cfg.model_preset, **(model_overrides or {}))
        init_state = None
        if init is not None:
            init_model, _ = checkpoint.load(Path(init), expect=model_cfg)
            init_state = init_model.state_dict()
        raw = load_shards(data_dirs)
        if model_cfg.map_token and MAP not in raw:
            raise ValueError(
                f"{data_key}: the model has the map token, but the dataset holds no map rasters; "
                "collect it with plantrl collect --map-raster"
            )
        if not model_cfg.map_token:
            raw.pop(MAP, None)  # a map-less model: 16 kB a sample not worth holding
        data = to_tensors(raw)
        train_idx, val_idx = split_by_route(route_keys(raw), cfg.val_fraction, cfg.seed)
        steps_per_epoch = max(1, math.ceil(train_idx.size / cfg.batch_size))
        torch.manual_seed(cfg.seed)
        model = PlanT(model_cfg).to(dev)
        opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, betas=cfg.betas, weight_decay=cfg.weight_decay)
        gen = torch.Generator().manual_seed(cfg.seed)
        state_path, config_path = run_dir / "state.pt", run_dir / "config.json"
        start_step = 0
        resume = state_path.exists() and config_path.exists()
        if ranks.distributed:  # every rank resumes, or none does
            resume = bool(ranks.broadcast_int(int(resume)))
        if resume:
            resolved = json.loads(config_path.read_text())
            if resolved["model"] != dataclasses.asdict(model_cfg) or resolved["data"] != data_key:
                raise ValueError(
                    f"{run_dir}: a run with another model config or dataset is there; use a new --out"
                )
            total = int(resolved.get("steps", int(resolved["epochs"]) * steps_per_epoch))
            state = torch.load(state_path, map_location=dev, weights_only=False)
            model.load_state_dict(state["model"])
            opt.load_state_dict(state["optimizer"])
            gen.set_state(state["generator"])
            torch.set_rng_state(state["torch_rng"])
            start_step = int(state["step"])
        else:
            if cfg.steps is not None:
                total = cfg.steps
            elif cfg.epochs is not None:
                total = cfg.epochs * steps_per_epoch
            elif ranks.main:  # the others wait for its count: a budget must not make ranks disagree
                total = _steps_for_budget(model, opt, data, train_idx, cfg, steps_per_epoch, gen, started)
            else:
                total = 0
            total = ranks.broadcast_int(total)
            resolved = {
                "bc": dataclasses.asdict(cfg),
                "model": dataclasses.asdict(model_cfg),
                "data": data_key,
                "init": str(init) if init is not None else None,
                "epochs": round(total / steps_per_epoch, 3),
                "steps": total,
                "train_samples": int(train_idx.size),
                "val_samples": int(val_idx.size),
            }
            if ranks.distributed:
                resolved["ranks"] = ranks.world
            if ranks.main:
                atomic.write_json(config_path, resolved)
            torch.manual_seed(cfg.seed)  # the timing probe must not change the curve
            model = PlanT(model_cfg).to(dev)
            if init_state is not None:
                model.load_state_dict(init_state)
            opt = torch.optim.AdamW(
                model.parameters(), lr=cfg.lr, betas=cfg.betas, weight_decay=cfg.weight_decay
            )
            gen = torch.Generator().manual_seed(cfg.seed)
        # some heads get no gradient from some configs' losses (e.g. the speed head without
        # the PATH representation): DDP must look for them
        net: nn.Module = (
            nn.parallel.DistributedDataParallel(model, find_unused_parameters=True)
            if ranks.distributed
            else model
        )
        drop_at = total - max(1, total // 30)
        writer = SummaryWriter(str(run_dir / "tb"), purge_step=start_step) if ranks.main else None
        val: dict[str, float] = {}
        with tqdm(
            total=total, initial=start_step, desc="train-bc", unit="step", disable=not ranks.main
        ) as bar:
            t0, seen = time.perf_counter(), 0
            for step in range(start_step, total):
                epoch, k = divmod(step, steps_per_epoch)
                if k == 0:
                    perm = torch.randperm(train_idx.size, generator=gen)
                lr = cfg.lr * (0.1 if step >= drop_at else 1.0)
                for group in opt.param_groups:
                    group["lr"] = lr
                idx = torch.from_numpy(train_idx)[perm[k * cfg.batch_size : (k + 1) * cfg.batch_size]]
                terms = _train_step(net, model, opt, data, idx, cfg, gen, ranks)
                seen += idx.numel()
                bar.update(1)
                if writer is not None and step % log_every == 0:
                    for name, value in terms.items():
                        writer.add_scalar(f"bc/{name}", value.item(), step)
                    writer.add_scalar("bc/lr", lr, step)
                    writer.add_scalar("bc/samples_per_s", seen / max(time.perf_counter() - t0, 1e-9), step)
                    bar.set_postfix(loss=f"{float(terms['loss']):.3f}")
                # end of an epoch or of the run: validate, save
                if ranks.main and (k == steps_per_epoch - 1 or step == total - 1):
                    val = evaluate_offline(model, data, val_idx, cfg)
                    if writer is not None:
                        for name, mean in val.items():
                            writer.add_scalar(f"bc/val_{name}", mean, step)
                    checkpoint.save(
                        run_dir / "model.pt", model, {"epoch": epoch + 1, "step": step + 1, "val": val}
                    )
                    _save_state(state_path, model, opt, gen, step + 1)
        if writer is not None:
            writer.close()
        if ranks.main and not val:
            val = evaluate_offline(model, data, val_idx, cfg)
        return {"epochs": round(total / steps_per_epoch, 3), "steps": total, **val}


def _train_step(
    net: nn.Module,
    model: PlanT,
    opt,
    data: dict[str, torch.Tensor],
    idx: torch.Tensor,
    cfg: BCConfig,
    gen: torch.Generator,
    ranks: Ranks | None = None,
) -> dict[str, torch.Tensor]:
    """One optimiser step on the (augmented) global batch ``idx``, of which this rank takes
    its part; returns the global batch's loss terms."""
    ranks = ranks or Ranks()
    dy, phi = augment_draws(idx.numel(), cfg.augment_prob, cfg.shift_m, cfg.yaw_deg, gen)
    part = ranks.shard(torch.arange(idx.numel()))
    batch = trim_padding({key: v[idx[part]] for key, v in data.items()})
    batch = _on_model(model, move_frame(batch, dy[part], phi[part]))
    model.train()
    share = ranks.world * part.numel() / idx.numel()
    terms = bc_losses(model, net(batch), batch, cfg, ranks, share)
    opt.zero_grad()
    terms["loss"].backward()
    nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
    opt.step()
    names = list(terms)
    values = ranks.sum(torch.stack([terms[n].detach() for n in names])) / ranks.world
    return {name: values[i] for i, name in enumerate(names)}


def _steps_for_budget(
    model, opt, data, train_idx, cfg: BCConfig, steps_per_epoch: int, gen, started: float
) -> int:
    """Time a few steps and fit the steps in what is left of ``budget_min`` since ``started``."""
    probe = min(20, steps_per_epoch)
    # Random batches, as training draws them: consecutive samples come from one or two routes
    # with few objects, and trim_padding makes such batches cheaper. On short/train's expert
    # data they kept 6.5 objects against 12.9 and took 0.34 s a step against 0.45
    # (scripts/experiments/probe_bias.py); probing with them, DAgger's stages overran by 7 to 22 %.
    order = torch.randperm(train_idx.size, generator=gen)
    start = time.perf_counter()
    for k in range(probe):
        idx = torch.from_numpy(train_idx)[order[k * cfg.batch_size : (k + 1) * cfg.batch_size]]
        _train_step(model, model, opt, data, idx, cfg, gen)
    now = time.perf_counter()
    return fit_steps(cfg.budget_min * 60 - (now - started), (now - start) / probe, steps_per_epoch)


def fit_steps(left_s: float, step_s: float, steps_per_epoch: int) -> int:
    """The steps that fit in ``left_s`` seconds at ``step_s`` a step: whole epochs when at
    least one fits (each epoch then sees every sample once), else the part of one that fits.

    Each step is counted 15 % dearer: about 3 % for validation, the rest for the probe's
    noise (in DAgger's last stage a 10-step probe timed 0.424 s a step, the stage then ran
    0.454, and with no later stage to absorb it the 30-minute budget overran by 10 s)."""
    steps = max(1, int(left_s / (step_s * 1.15)))
    return steps if steps < steps_per_epoch else steps // steps_per_epoch * steps_per_epoch


def _on_model(model: PlanT, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The batch on the model's device (the data stay on the CPU; ``to`` is a no-op there)."""
    device = next(model.parameters()).device
    return {key: v.to(device) for key, v in batch.items()}


def _save_state(path: Path, model: PlanT, opt, gen: torch.Generator, step: int) -> None:
    buf = io.BytesIO()
    torch.save(
        {
            "model": model.state_dict(),
            "optimizer": opt.state_dict(),
            "generator": gen.get_state(),
            "torch_rng": torch.get_rng_state(),
            "step": step,
        },
        buf,
    )
    atomic.write_bytes(path, buf.getvalue())


@torch.no_grad()
def evaluate_offline(
    model: PlanT, data: dict[str, torch.Tensor], idx: np.ndarray, cfg: BCConfig, batch_size: int = 512
) -> dict[str, float]:
    """Mean validation losses (no augmentation)."""
    model.eval()
    sums: dict[str, float] = {}
    n = 0
    for k in range(0, idx.size, batch_size):
        rows = torch.from_numpy(idx[k : k + batch_size])
        batch = _on_model(model, trim_padding({key: v[rows] for key, v in data.items()}))
        terms = bc_losses(model, model(batch), batch, cfg)
        for name, value in terms.items():
            sums[name] = sums.get(name, 0.0) + float(value) * rows.numel()
        n += rows.numel()
    return {name: value / max(n, 1) for name, value in sums.items()}
