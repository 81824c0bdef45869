"""Plot eval DS over PPO iterations for every run folder under a directory, and print each
run's last approx_kl and clip fraction from its TensorBoard log.

Usage: python scripts/experiments/plot_ppo.py RUNS_DIR OUT.png
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402


def scalars(run: Path, tag: str) -> list[float]:
    values: list[float] = []
    for events in sorted((run / "tb").iterdir()):
        acc = EventAccumulator(str(events))
        acc.Reload()
        if tag in acc.Tags()["scalars"]:
            values += [e.value for e in acc.Scalars(tag)]
    return values


def main(root: Path, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for run in sorted(p for p in root.iterdir() if (p / "eval_history.jsonl").exists()):
        rows = [json.loads(line) for line in (run / "eval_history.jsonl").read_text().splitlines()]
        ax.plot([r["iteration"] for r in rows], [r["ds"] for r in rows], "o-", label=run.name)
        kl, clip = scalars(run, "train/approx_kl"), scalars(run, "train/clip_fraction")
        print(
            f"{run.name}: eval DS {[round(r['ds'], 1) for r in rows]}, "
            f"approx_kl mean {np.mean(kl):.4f} last {kl[-1]:.4f}, clip_fraction mean {np.mean(clip):.3f}"
        )
    ax.set_xlabel("PPO iteration (512 decisions each)")
    ax.set_ylabel("eval DS (short/val, 22 routes)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
