"""Shared fixtures: an untrained tiny PlanT run folder, one local Ray instance, and a poll for
the tests that kill a command mid-run."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from plantrl.parallel import RAY_OBJECT_STORE_BYTES

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def tiny_plant_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder whose ``model.pt`` is a randomly initialised ``tiny`` PlanT (seed 0)."""
    import torch

    from plantrl.policies import checkpoint
    from plantrl.policies.plant import PlanT, model_preset

    torch.manual_seed(0)
    run = tmp_path_factory.mktemp("tiny_plant")
    checkpoint.save(run / "model.pt", PlanT(model_preset("tiny")))
    return run


@pytest.fixture(scope="session")
def ray_address() -> Iterator[str]:
    """One local Ray instance for the whole session (it takes seconds to start); its address,
    for subprocesses to join it through RAY_ADDRESS."""
    ray = pytest.importorskip("ray")  # the [ray] extra; scripts/test.sh installs it
    if not ray.is_initialized():
        ray.init(
            num_cpus=2,
            include_dashboard=False,
            log_to_driver=False,
            object_store_memory=RAY_OBJECT_STORE_BYTES,
        )
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


# The deadline only stops a hung command: on a loaded 2-core machine Ray's start and a
# command's first routes took over a minute.
STARTUP_TIMEOUT_S = 600.0


@pytest.fixture
def wait_for() -> Callable[..., bool]:
    """``wait_for(condition, proc=None, timeout_s=STARTUP_TIMEOUT_S, poll_s=0.05)``: polls
    ``condition()`` until it holds (True), or until ``proc`` has ended or the time is up (False)."""

    def wait(
        condition: Callable[[], bool],
        proc: subprocess.Popen | None = None,
        timeout_s: float = STARTUP_TIMEOUT_S,
        poll_s: float = 0.05,
    ) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if (proc is not None and proc.poll() is not None) or time.monotonic() >= deadline:
                return False
            time.sleep(poll_s)
        return True

    return wait
