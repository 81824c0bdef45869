"""Draw map rasters of a dataset recorded with ``collect --map-raster``: for a few scenarios,
the sample's raster with its route tokens and waypoint label on top, and the same sample
after the recovery augmentation (frame 1 m to the left, turned 5 degrees to the left), which
moves raster, route and label together.

Usage: python scripts/experiments/plot_map_rasters.py DATA_DIR OUT.png
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from plantrl.envs.observation import MAP_RESOLUTION, MAP_SIZE  # noqa: E402
from plantrl.il_pretrain.bc import move_frame, to_tensors  # noqa: E402
from plantrl.il_pretrain.collect import load_shards, read_index  # noqa: E402

SCENARIOS = ("accident", "invading_turn", "signalized_junction")
COLOURS = ListedColormap(["#f4f4f4", "#bdbdbd", "#212121", "#f9a825"])  # background, road, solid, broken


def pixel(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ego-frame points (x forward, y left) -> raster (column, row)."""
    half = MAP_SIZE * MAP_RESOLUTION / 2
    return (half - points[:, 1]) / MAP_RESOLUTION - 0.5, (half - points[:, 0]) / MAP_RESOLUTION - 0.5


def main(data_dir: Path, out: Path) -> None:
    raw = load_shards(data_dir)
    if "map" not in raw:
        raise SystemExit(f"{data_dir}: holds no map rasters; record it with plantrl collect --map-raster")
    data = to_tensors(raw)
    scenarios = sorted({r["scenario"] for r in read_index(data_dir)["routes"].values()})
    fig, axes = plt.subplots(2, len(SCENARIOS), figsize=(4 * len(SCENARIOS), 8))
    for col, name in enumerate(SCENARIOS):
        rows = np.flatnonzero(raw["scenario_id"] == scenarios.index(name))
        i = int(rows[len(rows) // 2])  # a sample from the middle of the family's routes
        batch = {k: v[i : i + 1] for k, v in data.items()}
        moved = move_frame(batch, torch.tensor([1.0]), torch.tensor([math.radians(5.0)]))  # augment's limits
        for row, (sample, title) in enumerate(((batch, name), (moved, f"{name}, augmented"))):
            ax = axes[row, col]
            ax.imshow(sample["map"][0].numpy(), cmap=COLOURS, vmin=0, vmax=3, interpolation="nearest")
            for key, style in (("route", "b."), ("waypoints", "r-")):
                u, v = pixel(sample[key][0].numpy())
                ax.plot(u, v, style, ms=3, lw=2, label=key)
            ax.plot(*pixel(np.zeros((1, 2))), "k^", ms=8, label="ego")
            ax.set_title(title)
            ax.set_xticks([])
            ax.set_yticks([])
    axes[0, 0].legend(loc="lower left", fontsize=8)
    fig.suptitle("map rasters (0.5 m/px, 64 m across, ahead is up) with route tokens and waypoint labels")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    print(f"wrote {out}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]))
