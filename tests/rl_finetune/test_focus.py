"""Focus sampling: a share of PPO's training episodes drawn from named scenarios, or from the
scenarios the IL fails on (auto_focus)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from plantrl.envs.suites import get_suite
from plantrl.rl_finetune.auto_focus import WEIGHTS, collision_weights, resolve_auto_focus, shortfall_weights
from plantrl.rl_finetune.finetune_config import AUTO_FOCUS_BY, FinetuneConfig
from plantrl.rl_finetune.suite_env import SuiteEnv

FOCUS = ("invading_turn",)


def _routes(env: SuiteEnv, resets: int) -> list[tuple[str, int]]:
    out = []
    for _ in range(resets):
        _, info = env.reset()
        out.append(info["route"])
    return out


def test_no_focus_share_keeps_the_shuffled_order_of_the_split() -> None:
    plain = _routes(SuiteEnv("short", "train", shuffle_seed=3), 12)
    assert plain == _routes(SuiteEnv("short", "train", shuffle_seed=3, focus=FOCUS, focus_share=0.0), 12)
    # a split of 11 families, shuffled: not all of the first 12 routes from one scenario
    assert len({scenario for scenario, _ in plain}) > 3


def test_the_focus_share_draws_that_share_from_the_focus_scenarios_without_repeats() -> None:
    routes = _routes(SuiteEnv("short", "train", shuffle_seed=3, focus=FOCUS, focus_share=0.5), 30)
    focused = [route for route in routes if route[0] in FOCUS]
    # 0.5 of the draws, plus the other half's 1 in 11: about 16 of 30; uniform sampling gives about 3
    assert 10 <= len(focused) <= 24
    assert len(set(focused)) == len(focused)  # the focus order runs through distinct seeds


def test_bad_focus_is_one_clear_error() -> None:
    with pytest.raises(ValueError, match=r"focus \['invading_tunr'\] not in short/train"):
        SuiteEnv("short", "train", focus=("invading_tunr",), focus_share=0.3)
    with pytest.raises(ValueError, match="focus_share > 0 needs focus"):
        FinetuneConfig(focus_share=0.3)
    with pytest.raises(ValueError, match="focus_share must be in"):
        FinetuneConfig(focus=FOCUS, focus_share=1.5)
    assert FinetuneConfig(focus="invading_turn", focus_share=0.3).focus == FOCUS  # as --set gives it


def test_focus_weights_draw_the_focus_scenarios_in_their_proportion() -> None:
    focus = ("invading_turn", "accident")
    env = SuiteEnv("short", "train", shuffle_seed=3, focus=focus, focus_share=1.0, focus_weights=(3.0, 1.0))
    drawn = [scenario for scenario, _ in _routes(env, 200)]
    assert set(drawn) == set(focus)
    # 150 of 200 expected; a binomial's 4 standard deviations either way is about 24
    assert 126 <= drawn.count("invading_turn") <= 174
    with pytest.raises(ValueError, match="one weight >= 0 per focus scenario"):
        SuiteEnv("short", "train", focus=focus, focus_share=0.5, focus_weights=(1.0,))
    with pytest.raises(ValueError, match="one weight >= 0 per focus scenario"):
        SuiteEnv("short", "train", focus=focus, focus_share=0.5, focus_weights=(0.0, 0.0))
    with pytest.raises(ValueError, match="one weight per focus scenario"):
        FinetuneConfig(focus=focus, focus_share=0.5, focus_weights=(1.0,))


def test_shortfall_weights_are_100_minus_mean_ds_and_leave_out_perfect_scenarios() -> None:
    routes = [
        {"scenario": "invading_turn", "ds": 60.0},
        {"scenario": "invading_turn", "ds": 80.0},
        {"scenario": "accident", "ds": 95.0},
        {"scenario": "stop_sign", "ds": 100.0},
    ]
    assert shortfall_weights(routes) == {"accident": 5.0, "invading_turn": 30.0}
    with pytest.raises(ValueError, match="auto_focus > 0 needs focus_share > 0"):
        FinetuneConfig(auto_focus=2)
    assert FinetuneConfig(auto_focus=2, focus_share=0.3).focus == ()  # focus comes from the IL


def test_collision_weights_are_collisions_per_route_and_leave_out_clean_scenarios() -> None:
    routes = [
        {"scenario": "invading_turn", "collisions": {"vehicle": 3}},
        {"scenario": "invading_turn", "collisions": {}},
        {"scenario": "accident", "collisions": {"static": 1, "vehicle": 1}},
        {"scenario": "parking_cut_in", "collisions": {}},  # slow, but no collision: no weight
    ]
    assert collision_weights(routes) == {"accident": 2.0, "invading_turn": 1.5}
    with pytest.raises(ValueError, match="auto_focus_by must be one of"):
        FinetuneConfig(auto_focus=2, focus_share=0.3, auto_focus_by="ds")
    assert tuple(WEIGHTS) == AUTO_FOCUS_BY  # every value the config accepts has its weighting


def test_auto_focus_drives_the_il_once_and_sets_focus_from_its_shortfall(
    tiny_plant_run: Path, tmp_path: Path
) -> None:
    suite = tmp_path / "suite.yaml"
    suite.write_text("scenarios: [construction_obstacle, parking_cut_in]\nseeds: {train: 4, val: 1}\n")
    cfg = FinetuneConfig(suite=str(suite), auto_focus=1, focus_share=0.5, eval_workers=1)
    resolved = resolve_auto_focus(tiny_plant_run, tmp_path / "ppo", cfg)
    routes_file = tmp_path / "ppo" / "auto_focus" / "routes.jsonl"
    routes = [json.loads(line) for line in routes_file.read_text().splitlines()]
    first_two = get_suite(str(suite)).pairs("train")[:2]
    assert sorted((r["scenario"], r["seed"]) for r in routes) == sorted(first_two)
    expected = {r["scenario"]: round(100.0 - r["ds"], 2) for r in routes if r["ds"] < 100.0}
    assert dict(zip(resolved.focus, resolved.focus_weights, strict=True)) == expected
    assert resolved.focus_share == (0.5 if expected else 0.0)
    before = routes_file.read_bytes()
    assert resolve_auto_focus(tiny_plant_run, tmp_path / "ppo", cfg) == resolved  # a resume: read back
    assert routes_file.read_bytes() == before  # and not driven again
    by_collisions = resolve_auto_focus(
        tiny_plant_run, tmp_path / "ppo", dataclasses.replace(cfg, auto_focus_by="collisions")
    )
    counts = {r["scenario"]: float(sum(r["collisions"].values())) for r in routes}
    assert dict(zip(by_collisions.focus, by_collisions.focus_weights, strict=True)) == {
        s: c for s, c in counts.items() if c > 0
    }
    assert routes_file.read_bytes() == before
    assert resolve_auto_focus(tiny_plant_run, tmp_path / "other", FinetuneConfig()) == FinetuneConfig()
    assert not (tmp_path / "other").exists()
