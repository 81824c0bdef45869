"""Suites and the difficulty of the construction site."""

from __future__ import annotations

import pytest

from plantrl.envs.difficulty import construction_needs_wait
from plantrl.envs.suites import SPLITS, SUITES, get_suite


def test_splits_are_disjoint_and_short_has_every_family_and_200_test_pairs() -> None:
    for suite in SUITES.values():
        seen: dict[tuple[str, int], str] = {}
        for split in SPLITS:
            for pair in suite.pairs(split):
                assert pair not in seen, f"{pair} in both {seen.get(pair)} and {split}"
                seen[pair] = split
    test = get_suite("short").pairs("test")
    assert len(test) >= 200
    assert len({name for name, _ in test}) == 11
    with pytest.raises(ValueError, match="unknown split"):
        get_suite("short").pairs("holdout")
    with pytest.raises(ValueError, match="unknown suite"):
        get_suite("medium")


def test_construction_site_needs_waiting_for_a_gap_in_at_least_30_percent_of_test_seeds() -> None:
    seeds = [seed for name, seed in get_suite("short").pairs("test") if name == "construction_obstacle"]
    share = sum(construction_needs_wait(seed) for seed in seeds) / len(seeds)
    assert share >= 0.30
