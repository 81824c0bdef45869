"""``scripts/default_models.sh`` runs every step of the report on the default models once, in
order, names each evaluation folder by role and IL seed, and skips what is done on a rerun.
A stand-in ``plantrl`` on PATH records each call and writes the file the real step would."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "default_models.sh"

# the stand-in: log the arguments, then create what the step's completion check looks for
FAKE_PLANTRL = r"""#!/usr/bin/env bash
echo "$*" >> "$CALLS"
out=""; prev=""
for a in "$@"; do [ "$prev" = "--out" ] && out="$a"; prev="$a"; done
case "$1" in
  collect) mkdir -p "$out" && touch "$out/index.json" ;;
  dagger|finetune) mkdir -p "$out" && touch "$out/model.pt" ;;
  evaluate) mkdir -p "$out" && touch "$out/summary.json" ;;
  probe) mkdir -p "$out" ;;
  report) touch "$out" ;;
esac
"""


def _run(tmp_path: Path) -> list[str]:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    fake = bin_dir / "plantrl"
    fake.write_text(FAKE_PLANTRL)
    fake.chmod(0o755)
    calls = tmp_path / "calls.txt"
    calls.unlink(missing_ok=True)
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "CALLS": str(calls)}
    subprocess.run(["bash", str(SCRIPT), str(tmp_path / "out")], env=env, check=True, capture_output=True)
    return calls.read_text().splitlines()


def test_every_step_runs_once_in_order_and_a_rerun_only_rewrites_the_report(tmp_path: Path) -> None:
    out = tmp_path / "out"
    calls = _run(tmp_path)
    verbs = [c.split()[0] for c in calls]
    assert verbs == ["collect"] + ["dagger", "finetune"] * 3 + ["evaluate"] * 22 + ["probe", "report"]
    assert f"dagger --data {out}/data --out {out}/il-s2 --model-preset cpu --seed 2" in calls[5]
    assert calls[5].endswith("--stage-steps 886,1091,1614")
    evaluated = {c.split("--out ")[1] for c in calls if c.startswith("evaluate")}
    names = {"expert", "lane-follower"} | {f"{r}-s{s}" for r in ("bc", "ppo", "ppo-nomap") for s in (0, 1, 2)}
    assert evaluated == {f"{out}/eval/{suite}/{n}" for suite in ("short", "wide") for n in names}
    assert f"evaluate --driver ppo-nomap:{out}/rl-s1 --suite wide --split test" in " ".join(calls)
    probe = next(c for c in calls if c.startswith("probe"))
    assert probe.count("--driver ") == 11 and f"--driver bc:{out}/il-s0" in probe
    assert "--baseline bc-s0" in calls[-1]

    assert [c.split()[0] for c in _run(tmp_path)] == ["report"]
