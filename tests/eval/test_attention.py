"""The attention view is faithful: masking the most attended object moves the plan more than
masking the least attended one, on average over probe frames, once the model has learnt."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from plantrl.eval.attention import faithfulness, probe_frames
from plantrl.il_pretrain.bc import BCConfig, _train_step, to_tensors
from plantrl.il_pretrain.collect import collect, load_shards
from plantrl.policies.plant import PlanT, model_preset


@pytest.mark.slow
def test_masking_the_most_attended_object_changes_the_plan_more(tmp_path: Path) -> None:
    collect("short", "train", tmp_path / "data", workers=2, limit=22)
    data = to_tensors(load_shards(tmp_path / "data"))
    torch.manual_seed(0)
    model = PlanT(model_preset("tiny"))
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(0)
    for _ in range(300):
        _train_step(
            model,
            model,
            opt,
            data,
            torch.randint(0, data["objects"].shape[0], (128,), generator=gen),
            BCConfig(),
            gen,
        )
    result = faithfulness(model, probe_frames([400_000]))
    assert result["frames"] >= 20
    assert result["most_attended"] > result["least_attended"]
