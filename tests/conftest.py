"""Shared fixtures: an untrained tiny PlanT run folder, and one local Ray instance."""

from __future__ import annotations

import os
from collections.abc import Iterator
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
