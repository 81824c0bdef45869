"""Plain data and KEY=VALUE overrides to typed configs (plantrl/settings.py)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from plantrl.cli.cmd_rl import finetune_config
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.settings import ConfigError, build, override, parse_assignments


@dataclass(frozen=True)
class Inner:
    weights: dict[str, float] = field(default_factory=lambda: {"a": 1.0, "b": 2.0})


@dataclass(frozen=True)
class Outer:
    seeds: tuple[int, ...] = (1,)
    lr: float = 0.5
    name: str = "x"
    limit: int | None = None
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        if self.lr <= 0:
            raise ValueError(f"Outer.lr must be > 0, got {self.lr}")


def test_assignments_nest_on_dots_and_read_values_as_json() -> None:
    got = parse_assignments(["inner.weights.a=3", "name=plan", "seeds=[4,5]", "limit=null"])
    assert got == {"inner": {"weights": {"a": 3}}, "name": "plan", "seeds": [4, 5], "limit": None}
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_assignments(["lr"])


def test_override_keeps_the_other_values_and_coerces_types() -> None:
    cfg = override(Outer(), ["inner.weights.a=3", "lr=1", "seeds=[4,5]"])
    assert cfg == Outer(seeds=(4, 5), lr=1.0, inner=Inner({"a": 3.0, "b": 2.0}))
    assert isinstance(cfg.lr, float) and isinstance(cfg.inner.weights["a"], float)


@pytest.mark.parametrize(
    ("items", "message"),
    [
        (["lr=x"], r"Outer.lr: expected a number, got 'x'"),
        (["lr=-1"], r"Outer.lr: must be > 0, got -1.0"),
        (["nmae=y"], r"Outer: unknown key\(s\) \['nmae'\]"),
        (["inner.weights.a=[1]"], r"Outer.inner.weights\['a'\]: expected a number"),
        (["seeds=[1,true]"], r"Outer.seeds\[1\]: expected an integer"),
    ],
)
def test_bad_values_name_the_field_path(items: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        override(Outer(), items)


def test_build_needs_a_mapping() -> None:
    with pytest.raises(ConfigError, match="Outer.inner: expected a mapping, got int"):
        build(Outer, {"inner": 3})


def test_the_finetune_command_keeps_its_short_spellings() -> None:
    cfg = finetune_config(["reward.post_crash=-0.5", "seed=3", "sampler=plan"], decisions=64, seeds=None)
    expected_weights = {**FinetuneConfig().reward.weights, "post_crash": -0.5}
    assert cfg.reward.weights == expected_weights
    assert (cfg.seeds, cfg.sampler, cfg.total_decisions) == ((3,), "plan", 64)
    assert finetune_config([], decisions=None, seeds="7,8").seeds == (7, 8)
    assert finetune_config([], decisions=None, seeds=None) == FinetuneConfig()
    # the reward's own fields keep their name; terms take the short spelling beside them
    cfg = finetune_config(["reward.margin_m=2.0", "reward.static_margin=-0.1"], decisions=None, seeds=None)
    assert (cfg.reward.margin_m, cfg.reward.weights["static_margin"]) == (2.0, -0.1)
    cfg = finetune_config(
        ["reward.tolerated_braking=3", "reward.forced_braking=-0.1"], decisions=None, seeds=None
    )
    assert (cfg.reward.tolerated_braking, cfg.reward.weights["forced_braking"]) == (3.0, -0.1)
