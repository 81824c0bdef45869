"""The per-decision trace agrees with the benchmark's own scoring of the same episode."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from plantrl.cli import main
from plantrl.eval.closed_loop import run_route
from plantrl.eval.trace import COLUMNS, table, trace_route

ROUTE = ("parked_obstacle", 300_000)


def test_the_trace_is_the_scored_episode() -> None:
    rows = trace_route("lane-follower", *ROUTE)
    scored = run_route("lane-follower", *ROUTE)
    assert len(rows) > 10 and list(rows[0]) == list(COLUMNS)
    assert rows[-1]["t"] == pytest.approx(scored["sim_time_s"], abs=0.26)
    assert [r["t"] for r in rows] == sorted({r["t"] for r in rows})  # one row per decision
    assert rows[-1]["progress_m"] == pytest.approx(scored["rc"] / 100 * scored["route_length_m"], abs=0.5)
    # the IDM lane follower keeps its lane and never reverses
    assert max(abs(r["offset_m"]) for r in rows) < 0.5
    assert min(r["speed"] for r in rows) >= 0.0
    assert "static@" in table(rows, every=1)  # the obstacle it stops behind is a token
    assert len(table(rows, every=4).splitlines()) < len(table(rows, every=1).splitlines())


def test_the_command_writes_every_decision(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "trace.csv"
    argv = ["trace", ROUTE[0], "--driver", "lane-follower", "--seed", str(ROUTE[1]), "--csv", str(out)]
    assert main(argv) == 0
    with out.open() as f:
        written = list(csv.DictReader(f))
    printed = capsys.readouterr().out
    assert f"{len(written)} decisions, " in printed  # the summary line counts the same episode
    assert list(written[0]) == list(COLUMNS)
    with pytest.raises(SystemExit, match="--every must be >= 1"):
        main(["trace", ROUTE[0], "--driver", "lane-follower", "--every", "0"])
