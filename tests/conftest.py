"""Shared fixtures: small hand-built worlds, and an untrained tiny PlanT run folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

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
