"""Focus sampling: a share of PPO's training episodes drawn from named scenarios."""

from __future__ import annotations

import pytest

from plantrl.rl_finetune.finetune_config import FinetuneConfig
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
