"""One PlanT checkpoint format for BC, PPO exports and evaluation.

A checkpoint is a ``torch.save`` of ``{"format_version", "model_config", "state_dict",
"meta"}``, written atomically. Loading checks the format version and, when the caller
expects a config, that it matches; a truncated or foreign file gets one clear error.
"""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path
from typing import Any

import torch

from plantrl import atomic
from plantrl.policies.plant import ModelConfig, PlanT

FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint cannot be used: unreadable, another format, or another model config."""


def save(path: Path, model: PlanT, meta: dict[str, Any] | None = None) -> Path:
    buf = io.BytesIO()
    torch.save(
        {
            "format_version": FORMAT_VERSION,
            "model_config": dataclasses.asdict(model.cfg),
            "state_dict": model.state_dict(),
            "meta": meta or {},
        },
        buf,
    )
    return atomic.write_bytes(Path(path), buf.getvalue())


def resolve(path: Path) -> Path:
    """A run folder (its ``model.pt``) or a checkpoint file, which must exist."""
    path = Path(path)
    ckpt = path / "model.pt" if path.is_dir() else path
    if not ckpt.exists():
        raise FileNotFoundError(f"{ckpt}: no PlanT checkpoint (train one with plantrl train-bc --out {path})")
    return ckpt


def load(path: Path, expect: ModelConfig | None = None) -> tuple[PlanT, dict[str, Any]]:
    path = Path(path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except Exception as exc:  # a truncated zip, a pickle from elsewhere, ...
        raise CheckpointError(
            f"{path}: not a readable PlanT checkpoint ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(blob, dict) or blob.get("format_version") != FORMAT_VERSION:
        version = blob.get("format_version") if isinstance(blob, dict) else None
        raise CheckpointError(f"{path}: checkpoint format {version!r}, this plantrl reads {FORMAT_VERSION}")
    try:
        cfg = ModelConfig(**blob["model_config"])
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: its model config is not valid here: {exc}") from None
    if expect is not None and cfg != expect:
        diff = {
            k: (getattr(cfg, k), getattr(expect, k))
            for k in dataclasses.asdict(cfg)
            if getattr(cfg, k) != getattr(expect, k)
        }
        raise CheckpointError(f"{path}: saved with another model config; (saved, expected): {diff}")
    model = PlanT(cfg)
    model.load_state_dict(blob["state_dict"])
    return model, blob.get("meta", {})


def average(paths: list[Path]) -> PlanT:
    """The PlanT whose weights are the mean of these checkpoints' (a "model soup"): all
    must share one model config; integer tensors, if any, must be equal. Meant for PPO runs
    from one starting model, which stay within about 0.1 % of its weights (docs/ppo.md)."""
    if not paths:
        raise ValueError("average: no checkpoints given")
    first, _ = load(paths[0])
    states = [first.state_dict()] + [load(p, expect=first.cfg)[0].state_dict() for p in paths[1:]]
    mean = {}
    for key, value in states[0].items():
        if value.is_floating_point():
            mean[key] = torch.stack([s[key] for s in states]).mean(dim=0)
        elif any(not torch.equal(s[key], value) for s in states[1:]):
            raise CheckpointError(f"{key}: an integer tensor differs between {paths[0]} and the others")
        else:
            mean[key] = value
    first.load_state_dict(mean)
    return first


def save_average(out: Path, paths: list[Path]) -> PlanT:
    """Writes ``average(paths)`` to ``out``, its ``meta`` naming the checkpoints it came from
    relative to ``out``'s folder (so the same runs give the same file wherever they lie)."""
    mean = average(paths)
    save(out, mean, meta={"averaged_from": [os.path.relpath(p, Path(out).parent) for p in paths]})
    return mean
