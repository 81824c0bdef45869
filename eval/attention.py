"""Is the attention view faithful? Mask the object the plan queries attend to most, and the
one they attend to least, and see which changes the plan more.

``faithfulness(model, frames)`` returns the mean plan change (mean absolute difference of
the 56 plan numbers, metres) for both maskings over the frames with at least two objects.
A faithful view changes the plan more when its most attended object goes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.perturb import SWEEPS
from plantrl.policies.plant import INPUT_KEYS, PlanT, plan_vector


def _batch(obs: dict[str, Any]) -> dict[str, torch.Tensor]:
    return {k: torch.as_tensor(np.asarray(obs[k]))[None] for k in INPUT_KEYS if k in obs}


def _masked(batch: dict[str, torch.Tensor], slot: int) -> dict[str, torch.Tensor]:
    out = dict(batch)
    cls = batch["object_class"].clone()
    cls[0, slot] = 0  # a padding slot: attention masks it out
    out["object_class"] = cls
    return out


@torch.no_grad()
def faithfulness(model: PlanT, frames: list[dict[str, Any]]) -> dict[str, float]:
    model.eval()
    most: list[float] = []
    least: list[float] = []
    for obs in frames:
        batch = _batch(obs)
        real = int((batch["object_class"][0] > 0).sum())
        if real < 2:
            continue
        out = model(batch, need_attention=True)
        plan = plan_vector(out)
        weights = out["object_attention"][0, :real]
        for slot, bucket in ((int(weights.argmax()), most), (int(weights.argmin()), least)):
            changed = plan_vector(model(_masked(batch, slot)))
            bucket.append(float((changed - plan).abs().mean()))
    if not most:
        raise ValueError("faithfulness needs frames with at least two objects")
    return {
        "frames": len(most),
        "most_attended": float(np.mean(most)),
        "least_attended": float(np.mean(least)),
    }


def probe_frames(seeds: list[int]) -> list[dict[str, Any]]:
    """Observations of the open-loop probe sweeps (insights 1, 2, 4, 5) on ``seeds``."""

    frames = []
    for name in ("obstacle_position", "obstacle_distance", "ego_rotation", "cut_in_distance"):
        family, variants = SWEEPS[name]
        env = PlanTDrivingEnv({"scenario": family})
        for seed in seeds:
            for _, variant in variants:
                obs, _ = env.reset(seed=seed, options={"perturbation": variant})
                frames.append(obs)
    return frames
