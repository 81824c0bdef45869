"""DAgger rounds: the learner drives, the expert labels, training resumes on the union."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from plantrl.il_pretrain.bc import BCConfig
from plantrl.il_pretrain.collect import collect, read_index, recorded_split
from plantrl.il_pretrain.dagger import DAggerConfig, train_dagger


@pytest.mark.slow
def test_a_dagger_round_collects_with_the_last_model_and_fine_tunes_it(tmp_path: Path) -> None:
    collect("short", "train", tmp_path / "expert", workers=1, limit=3)
    cfg = DAggerConfig(rounds=1, budget_min=0.1, first_share=0.5, routes=2, workers=1)
    log = train_dagger(
        tmp_path / "expert", tmp_path / "run", BCConfig(model_preset="tiny", batch_size=32), cfg
    )
    run = tmp_path / "run"
    assert [s["round"] for s in log["stages"]] == [0, 1]
    # round 1's budget is its share of what BC left of the 0.1 minutes
    left = cfg.stage_budget(1, log["stages"][0]["train_s"] / 60)
    assert log["stages"][1]["budget_min"] == pytest.approx(left, abs=1e-3)
    index = read_index(run / "data_round_1")
    assert len(index["routes"]) == 2
    assert {r["learner"] for r in index["routes"].values()} == {str(run / "round_0" / "model.pt")}
    resolved = json.loads((run / "round_1" / "config.json").read_text())
    assert resolved["init"] == str(run / "round_0" / "model.pt")
    assert resolved["data"] == f"{tmp_path / 'expert'} {run / 'data_round_1'}"
    final = torch.load(run / "model.pt", weights_only=True)["state_dict"]
    last = torch.load(run / "round_1" / "model.pt", weights_only=True)["state_dict"]
    first = torch.load(run / "round_0" / "model.pt", weights_only=True)["state_dict"]
    assert all(torch.equal(final[k], last[k]) for k in final)
    assert any(not torch.equal(first[k], last[k]) for k in first)  # round 1 trained on
    # a rerun finds every stage done: nothing is collected or trained again
    again = train_dagger(tmp_path / "expert", run, BCConfig(model_preset="tiny", batch_size=32), cfg)
    assert again["stages"][1]["collect"]["new_samples"] == 0
    assert again["stages"][1]["train"]["steps"] == log["stages"][1]["train"]["steps"]
    for before, after in zip(log["stages"], again["stages"], strict=True):  # time spent is kept
        assert after["train_s"] >= before["train_s"]
    assert again["stages"][1]["collect_s"] >= log["stages"][1]["collect_s"]
    # fixed step counts instead of the timed budget
    fixed = DAggerConfig(rounds=0, stage_steps=(5,), workers=1)
    log = train_dagger(
        tmp_path / "expert", tmp_path / "fixed", BCConfig(model_preset="tiny", batch_size=32), fixed
    )
    assert log["stages"][0]["train"]["steps"] == 5


def test_a_stage_gets_its_share_of_what_the_earlier_stages_left() -> None:
    cfg = DAggerConfig(rounds=2, budget_min=30, first_share=0.4)
    assert cfg.stage_budget(0, 0.0) == pytest.approx(12)
    assert cfg.stage_budget(1, 13.1) == pytest.approx(8.45)  # round 0 overran by 1.1 min
    assert cfg.stage_budget(2, 13.1 + 7.5) == pytest.approx(9.4)  # round 1 left 1.5 min
    assert cfg.stage_budget(2, 45.0) == pytest.approx(2.25)  # a quarter of its 9, not nothing
    assert DAggerConfig(rounds=0).stage_budget(0, 0.0) == 30.0


def test_stage_budgets_add_up_and_bad_configs_are_refused() -> None:
    assert DAggerConfig(rounds=2, budget_min=30, first_share=0.4).stage_budgets() == pytest.approx([12, 9, 9])
    assert DAggerConfig(rounds=0).stage_budgets() == [30.0]  # BC alone gets the whole budget
    with pytest.raises(ValueError):
        DAggerConfig(first_share=0)
    with pytest.raises(ValueError, match="stage_steps needs 3 counts"):
        DAggerConfig(rounds=2, stage_steps=(1760, 1084))
    for bad in ({"steps": 0}, {"epochs": 0}):
        with pytest.raises(ValueError, match="must be >= 1"):
            BCConfig(**bad)  # type: ignore[arg-type]


def test_the_rounds_drive_the_suite_the_expert_data_comes_from(tmp_path: Path) -> None:
    collect("wide", "train", tmp_path / "expert", workers=1, limit=1)
    assert recorded_split(tmp_path / "expert") == ("wide", "train")
    with pytest.raises(ValueError, match="holds routes of wide/train, not short/train"):
        collect("short", "train", tmp_path / "expert", workers=1, limit=1)
    with pytest.raises(ValueError, match="expert data of wide/train.*drive short/train"):
        train_dagger(
            tmp_path / "expert", tmp_path / "run", BCConfig(model_preset="tiny"), DAggerConfig(rounds=0)
        )
    assert not (tmp_path / "run").exists()  # refused before anything was written
