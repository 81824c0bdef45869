"""Mean and sample standard deviation over seeds, as markdown table rows.

Usage: python scripts/experiments/seed_table.py LABEL EVAL_DIR [EVAL_DIR ...]

Each EVAL_DIR is a ``plantrl evaluate --out`` folder (its ``summary.json``). Prints one row
of the headline metrics (DS, RC, SR, collisions per km by kind, post-crash metres), then a
per-family DS table with one column per seed and their mean.
"""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path


def _load(folder: str) -> dict:
    path = Path(folder) / "summary.json"
    if not path.is_file():
        sys.exit(f"seed_table: {path} not found (is {folder} a plantrl evaluate folder?)")
    return json.loads(path.read_text())


def _spread(values: list[float], digits: int) -> str:
    mean = statistics.fmean(values)
    if len(values) < 2:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {statistics.stdev(values):.{digits}f}"


def main(argv: list[str]) -> None:
    if len(argv) < 2:
        sys.exit(__doc__)
    label, folders = argv[0], argv[1:]
    runs = [_load(f) for f in folders]
    columns = [
        (lambda r: r["ds"], 1),
        (lambda r: r["rc"], 1),
        (lambda r: r["success_rate"], 1),
        (lambda r: r["collisions_per_km"]["vehicle"], 2),
        (lambda r: r["collisions_per_km"]["pedestrian"], 2),
        (lambda r: r["collisions_per_km"]["static"], 2),
        (lambda r: r["post_crash_m"], 1),
    ]
    cells = [_spread([get(r) for r in runs], digits) for get, digits in columns]
    print("| model | DS | RC | SR % | coll/km veh | ped | static | post-crash m |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    print(f"| {label} | " + " | ".join(cells) + " |")
    print("\nDS per run: " + ", ".join(f"{r['ds']:.1f}" for r in runs))
    print("\n| family | " + " | ".join(Path(f).name for f in folders) + " | mean |")
    print("| --- |" + " --- |" * (len(folders) + 1))
    for family in sorted(runs[0]["per_family"]):
        scores = [r["per_family"][family]["ds"] for r in runs]
        row = " | ".join(f"{s:.1f}" for s in scores)
        print(f"| {family} | {row} | {statistics.fmean(scores):.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
