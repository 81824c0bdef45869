"""Benchmark suites: lists of (scenario, seed) pairs with disjoint train, validation, test
and probe seeds.

Seeds of split ``x`` are ``SPLIT_BASE[x] + i``; the bases are 100 000 apart and no split
holds that many pairs per scenario, so the splits never share a seed. Probe seeds are for the
insight probes only: never for data collection or RL training.
"""

from __future__ import annotations

from dataclasses import dataclass

SPLITS = ("train", "val", "test", "probe")
SPLIT_BASE = {"train": 100_000, "val": 200_000, "test": 300_000, "probe": 400_000}

SHORT_FAMILIES = (
    "construction_obstacle",
    "accident",
    "parked_obstacle",
    "parking_cut_in",
    "pedestrian_crossing",
    "signalized_junction",
    "stop_sign",
    "emergency_vehicle_behind",
    "opposite_vehicle_taking_priority",
    "invading_turn",
    "dense_traffic",
)


@dataclass(frozen=True)
class Suite:
    name: str
    scenarios: tuple[str, ...]
    per_scenario: dict[str, int]  # pairs per scenario and split

    def pairs(self, split: str) -> list[tuple[str, int]]:
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; known: {list(SPLITS)}")
        n = self.per_scenario[split]
        # round robin over the scenarios, so the first k pairs mix every family
        return [(scenario, SPLIT_BASE[split] + i) for i in range(n) for scenario in self.scenarios]


SUITES = {
    # Bench2Drive-like: every family, routes of 150 to 300 m; 11 x 19 = 209 test pairs
    "short": Suite("short", SHORT_FAMILIES, {"train": 60, "val": 6, "test": 19, "probe": 5}),
    # chained routes of about 1.35 km
    "long": Suite("long", ("long_route",), {"train": 20, "val": 3, "test": 10, "probe": 3}),
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; known: {sorted(SUITES)}")
    return SUITES[name]
