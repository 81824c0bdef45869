"""The Ray backend gives what the local worker pool gives, row for row and shard for shard,
resumes like it, and says how to get Ray where it is missing."""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

import pytest

from plantrl.cli import main
from plantrl.eval.closed_loop import evaluate
from plantrl.eval.probes import run_probe
from plantrl.il_pretrain.collect import collect
from plantrl.parallel import run_jobs

ray = pytest.importorskip("ray")  # the [ray] extra; scripts/test.sh installs it


def _sorted_rows(folder: Path) -> list[str]:
    return sorted((folder / "routes.jsonl").read_text().splitlines())


def _square(x: int) -> int:
    return x * x


def test_ray_runs_every_job_once_in_chunks(ray_address: str) -> None:
    assert sorted(run_jobs(_square, list(range(37)), workers=2, backend="ray")) == [x * x for x in range(37)]
    assert list(run_jobs(_square, [], workers=2, backend="ray")) == []


def _square_but_die_once(job: tuple[int, str]) -> int:
    """Job 5 kills its worker process the first time it runs, as a dying node would."""
    x, marker = job
    if x == 5 and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    return x * x


def test_a_killed_ray_worker_costs_only_its_chunk(tmp_path: Path, ray_address: str) -> None:
    marker = str(tmp_path / "died")
    jobs = [(x, marker) for x in range(20)]
    got = list(run_jobs(_square_but_die_once, jobs, workers=2, backend="ray"))
    assert os.path.exists(marker), "the worker must have died once"
    assert sorted(got) == [x * x for x in range(20)]  # every job once: the chunk ran again


def test_probes_on_ray_give_the_sequential_rows(tmp_path: Path, ray_address: str) -> None:
    # one open-loop and one closed-loop probe, two drivers, two seeds: four jobs each
    drivers = ["expert", "lane-follower"]
    for name in ("obstacle_position", "post_crash"):
        one = run_probe(name, drivers, tmp_path / "one", seeds=2, workers=1)
        on_ray = run_probe(name, drivers, tmp_path / "ray", seeds=2, workers=2, backend="ray")
        assert one == on_ray
        rows = (tmp_path / "one" / name / "rows.csv").read_text()
        assert rows == (tmp_path / "ray" / name / "rows.csv").read_text() and rows.count("\n") > 2
        frames = sorted(p.name for p in (tmp_path / "ray" / name / "frames").iterdir())
        assert frames and frames == sorted(p.name for p in (tmp_path / "one" / name / "frames").iterdir())


@pytest.mark.slow
def test_evaluate_on_ray_gives_the_local_rows(tmp_path: Path, ray_address: str) -> None:
    local = evaluate("expert", "short", "val", tmp_path / "local", workers=2, limit=20, backend="local")
    on_ray = evaluate("expert", "short", "val", tmp_path / "ray", workers=2, limit=20, backend="ray")
    assert _sorted_rows(tmp_path / "local") == _sorted_rows(tmp_path / "ray")
    assert local["ds"] == on_ray["ds"] and on_ray["routes"] == 20


@pytest.mark.slow
def test_collect_on_ray_writes_the_local_shards(tmp_path: Path, ray_address: str) -> None:
    collect("short", "train", tmp_path / "local", workers=2, limit=10, backend="local")
    collect("short", "train", tmp_path / "ray", workers=2, limit=10, backend="ray")

    def digests(folder: Path) -> dict[str, str]:
        return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (folder / "shards").glob("*.npz")}

    assert digests(tmp_path / "local") == digests(tmp_path / "ray") and len(digests(tmp_path / "ray")) >= 8
    index = [json.loads((tmp_path / d / "index.json").read_text())["routes"] for d in ("local", "ray")]
    assert index[0] == index[1]


def test_evaluate_on_ray_resumes_after_a_torn_write(tmp_path: Path, ray_address: str) -> None:
    out = tmp_path / "lf"
    first = evaluate("lane-follower", "short", "val", out, workers=2, limit=4, backend="ray")
    lines = (out / "routes.jsonl").read_text().splitlines()
    (out / "routes.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])  # a kill mid-write
    again = evaluate("lane-follower", "short", "val", out, workers=2, limit=4, backend="ray")
    assert again["ds"] == first["ds"] and len(_sorted_rows(out)) == 4


def test_ray_backend_without_ray_names_the_fix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    args = [
        "evaluate",
        "--driver",
        "expert",
        "--limit",
        "1",
        "--backend",
        "ray",
        "--out",
        str(tmp_path / "e"),
    ]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "plantrl evaluate: error: --backend ray needs Ray: pip install -e '.[ray]' (or unset RAY_ADDRESS)"
    ]
