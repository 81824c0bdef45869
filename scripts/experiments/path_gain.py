"""How far back to its route a PlanT model steers when the ego is off it.

Takes frames of one scenario from an expert dataset, moves the ego frame sideways by dy
(every input and label moves with it, as in the recovery augmentation, without rotation)
and compares the predicted path's lateral offset 5 m ahead with the label's. A model that
follows the route changes its prediction by -dy, like the label; the slope of prediction
against label is printed as the gain.

Usage: python scripts/experiments/path_gain.py RUN DATA_DIR [SCENARIO]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from plantrl.il_pretrain.bc import to_tensors
from plantrl.il_pretrain.collect import read_index, read_shard
from plantrl.policies import checkpoint

SHIFTS_M = (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)
POINT = 5  # path point 5 m ahead


def frames(data_dir: Path, scenario: str, routes: int = 6, every: int = 7, most: int = 300):
    index = read_index(data_dir)
    names = [
        n
        for n, r in sorted(index["routes"].items())
        if r["scenario"] == scenario and r["samples"] and (data_dir / "shards" / n).exists()
    ][:routes]
    if not names:
        raise SystemExit(f"{data_dir}: no samples of scenario {scenario!r}")
    parts: dict[str, list[np.ndarray]] = {}
    for name in names:
        for key, value in read_shard(data_dir / "shards" / name).items():
            parts.setdefault(key, []).append(value)
    data = {k: np.concatenate(v) for k, v in parts.items()}
    pick = np.arange(0, data["step"].shape[0], every)[:most]
    return to_tensors({k: v[pick] for k, v in data.items()})


def shifted(batch: dict[str, torch.Tensor], dy: float) -> dict[str, torch.Tensor]:
    """The same frames seen from an ego dy metres to the left."""
    out = dict(batch)
    for key in ("route", "path", "waypoints"):
        out[key] = batch[key] - torch.tensor([0.0, dy])
    objects = batch["objects"].clone()
    real = batch["object_class"] > 0
    objects[..., 1] = torch.where(real, objects[..., 1] - dy, objects[..., 1])
    out["objects"] = objects
    return out


def main() -> None:
    run, data_dir = Path(sys.argv[1]), Path(sys.argv[2])
    scenario = sys.argv[3] if len(sys.argv) > 3 else "invading_turn"
    torch.set_num_threads(1)
    model, _ = checkpoint.load(checkpoint.resolve(run))
    model.eval()
    batch = frames(data_dir, scenario)
    labels, preds = [], []
    print(f"{run}, {batch['objects'].shape[0]} frames of {scenario}")
    print("| dy m | label y m | predicted y m | mean abs error m |\n| --- | --- | --- | --- |")
    for dy in SHIFTS_M:
        b = shifted(batch, dy)
        with torch.no_grad():
            pred = model(b)["path"][:, POINT, 1]
        label = b["path"][:, POINT, 1]
        labels.append(float(label.mean()))
        preds.append(float(pred.mean()))
        print(f"| {dy:+.1f} | {label.mean():+.2f} | {pred.mean():+.2f} | {(pred - label).abs().mean():.2f} |")
    gain = np.polyfit(labels, preds, 1)[0]
    print(f"gain (slope of predicted on label): {gain:.2f}")


if __name__ == "__main__":
    main()
