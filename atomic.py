"""Atomic file writes: write to a temporary file in the same folder, then rename, so a
killed process never leaves a half-written file where a complete one was; and ``hold``, one
writing process per run folder."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def write_bytes(path: Path, data: bytes) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual permissions
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_text(path: Path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: Path, obj: Any) -> Path:
    return write_text(path, json.dumps(obj, indent=2) + "\n")


class FolderBusy(RuntimeError):
    """Another live process is writing to the run folder."""


@contextlib.contextmanager
def hold(folder: Path) -> Iterator[Path]:
    """Holds ``folder`` (created if missing) for this process while the block runs: a second
    process that asks for the same folder gets ``FolderBusy`` at once instead of writing into
    it beside the first. The lock is ``flock`` on ``folder/.lock``, which the kernel drops
    when the holder exits, however it dies, so a killed run never leaves a stale lock. The
    file holds the holder's pid, for the message."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / ".lock"
    with open(path, "a+") as f:
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "unknown"
            raise FolderBusy(
                f"{folder}: another process (pid {holder}) is writing to it; wait for it to end, "
                "stop it, or use another folder"
            ) from None
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
        try:
            yield folder
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)
