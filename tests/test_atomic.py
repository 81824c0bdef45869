"""atomic.hold: one writing process per run folder, and no stale lock after a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from plantrl import atomic

HOLDER = """
import sys, time
from plantrl import atomic
with atomic.hold(sys.argv[1]):
    print("held", flush=True)
    time.sleep(60)
"""


def test_a_second_holder_is_refused_while_the_first_holds(tmp_path: Path) -> None:
    busy = pytest.raises(atomic.FolderBusy, match=f"pid {os.getpid()}")
    with atomic.hold(tmp_path / "run"), busy, atomic.hold(tmp_path / "run"):
        pass
    with atomic.hold(tmp_path / "run"):  # released at the end of the block
        pass


@pytest.mark.slow
def test_a_killed_holder_leaves_no_stale_lock(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        with pytest.raises(atomic.FolderBusy, match=f"pid {holder.pid}"), atomic.hold(folder):
            pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    time.sleep(0.05)
    with atomic.hold(folder):  # the kernel dropped the dead holder's lock
        assert (folder / ".lock").read_text().strip() == str(os.getpid())


def _writers(folder: Path) -> dict[str, Callable[[], object]]:
    from plantrl.eval.closed_loop import evaluate
    from plantrl.il_pretrain.bc import BCConfig, train_bc
    from plantrl.il_pretrain.collect import collect
    from plantrl.il_pretrain.dagger import DAggerConfig, train_dagger
    from plantrl.rl_finetune.finetune_config import FinetuneConfig
    from plantrl.rl_finetune.ppo import finetune_run
    from plantrl.rl_finetune.soup import finetune_several

    missing = folder.parent / "missing"  # every writer must refuse before it reads its inputs
    return {
        "evaluate": lambda: evaluate("expert", "short", "test", folder, limit=1),
        "collect": lambda: collect("short", "train", folder, limit=1),
        "train_bc": lambda: train_bc(missing, folder, BCConfig(model_preset="tiny")),
        "train_dagger": lambda: train_dagger(missing, folder, BCConfig(model_preset="tiny"), DAggerConfig()),
        "finetune_run": lambda: finetune_run(missing, folder, FinetuneConfig(seeds=(0,))),
        "finetune_several": lambda: finetune_several(missing, folder, FinetuneConfig(seeds=(0, 1))),
    }


@pytest.mark.parametrize(
    "writer", ["evaluate", "collect", "train_bc", "train_dagger", "finetune_run", "finetune_several"]
)
def test_every_run_writer_refuses_a_held_folder(tmp_path: Path, writer: str) -> None:
    folder = tmp_path / "run"
    with atomic.hold(folder), pytest.raises(atomic.FolderBusy, match=str(folder)):
        _writers(folder)[writer]()
    assert sorted(p.name for p in folder.iterdir()) == [".lock"]  # nothing written beside it


def test_the_cli_names_a_held_folder_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from plantrl.cli import main

    with atomic.hold(tmp_path / "ev"):
        code = main(
            [
                "evaluate",
                "--driver",
                "expert",
                "--split",
                "test",
                "--limit",
                "1",
                "--out",
                str(tmp_path / "ev"),
            ]
        )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "another process" in err
