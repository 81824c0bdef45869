"""Routes per second of ``plantrl evaluate`` on the local worker pool and on Ray, each run a
whole fresh process (Ray's start included), alternating so that a drift of the machine's
speed hits both alike; medians over the runs (``plantrl bench backends``)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from plantrl.parallel import BACKENDS


def time_evaluate(driver: str, routes: int, workers: int, backend: str) -> float:
    """Wall seconds of one ``plantrl evaluate`` of the first ``routes`` short/test routes."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "plantrl.cli", "evaluate", "--driver", driver, "--split", "test"]
        cmd += ["--limit", str(routes), "--workers", str(workers), "--backend", backend]
        cmd += ["--out", str(Path(tmp) / "eval")]
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - start


def run(driver: str = "expert", routes: int = 200, workers: int = 2, runs: int = 3) -> dict[str, Any]:
    seconds: dict[str, list[float]] = {b: [] for b in BACKENDS}
    for _ in range(runs):
        for backend in BACKENDS:
            seconds[backend].append(time_evaluate(driver, routes, workers, backend))
    out: dict[str, Any] = {"driver": driver, "routes": routes, "workers": workers, "runs": runs}
    for backend, s in seconds.items():
        out[f"{backend}_seconds"] = [round(x, 2) for x in s]
        out[f"{backend}_routes_per_s"] = round(routes / statistics.median(s), 3)
    out["ray_over_local"] = round(out["ray_routes_per_s"] / out["local_routes_per_s"], 3)
    return out
