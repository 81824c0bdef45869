"""Benchmark suites: lists of (scenario, seed) pairs with disjoint train, validation, test
and probe seeds.

A suite is data, a YAML file; the packaged ones are ``envs/suites/*.yaml``:

    name: short
    description: ...
    scenarios: [construction_obstacle, accident]  # packaged families or scenario files
    seeds: {train: 60, val: 6, test: 19, probe: 5}  # pairs per scenario and split
    base: {test: 300000}  # optional: the first seed of a split (default SPLIT_BASE)

A scenario file named in a suite file is read relative to the suite file. Seeds of split
``x`` are ``base[x] + i``; the default bases are 100 000 apart and no split holds that many
pairs per scenario, so the splits never share a seed. Probe seeds are for the insight
probes only: never for data collection or RL training. ``scenario_suite`` makes a suite of
scenario files on the fly (``plantrl evaluate --scenarios``), its seeds from ``USER_BASE``,
where no packaged split has any.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from plantrl.envs.scenario import ScenarioError, load

SPLITS = ("train", "val", "test", "probe")
SPLIT_BASE = {"train": 100_000, "val": 200_000, "test": 300_000, "probe": 400_000}
USER_BASE = 900_000
SUITE_DIR = Path(__file__).parent / "suites"
SUITE_KEYS = {"name", "description", "scenarios", "seeds", "base"}


class SuiteError(ValueError):
    """A suite file is malformed. The message is ``FILE: field: reason``."""

    def __init__(self, source: str, field_path: str, reason: str) -> None:
        super().__init__(f"{source}: {field_path}: {reason}")
        self.source, self.field_path, self.reason = source, field_path, reason

    def __reduce__(self):  # a worker's error reaches the parent (the default pickles the message)
        return type(self), (self.source, self.field_path, self.reason)


@dataclass(frozen=True)
class Suite:
    name: str
    scenarios: tuple[str, ...]
    per_scenario: dict[str, int]  # pairs per scenario and split
    base: dict[str, int] = field(default_factory=lambda: dict(SPLIT_BASE))
    source: str = ""

    @property
    def packaged(self) -> bool:
        return bool(self.source) and Path(self.source).parent == SUITE_DIR

    def seeds(self, split: str) -> list[int]:
        """The seeds every scenario of the suite runs in ``split``."""
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; known: {list(SPLITS)}")
        n = self.per_scenario.get(split, 0)
        if n == 0:
            raise ValueError(f"suite {self.name!r} has no {split} seeds")
        return [self.base[split] + i for i in range(n)]

    def pairs(self, split: str) -> list[tuple[str, int]]:
        # round robin over the scenarios, so the first k pairs mix every family
        return [(scenario, seed) for seed in self.seeds(split) for scenario in self.scenarios]


def packaged_suites() -> dict[str, Suite]:
    return {p.stem: load_suite(p) for p in sorted(SUITE_DIR.glob("*.yaml"))}


def get_suite(name: str) -> Suite:
    """A packaged suite by name (``short``, ``long``) or a suite file by path."""
    packaged = SUITE_DIR / f"{name}.yaml"
    if packaged.exists():
        return load_suite(packaged)
    if Path(name).suffix in (".yaml", ".yml"):
        return load_suite(Path(name))
    known = sorted(p.stem for p in SUITE_DIR.glob("*.yaml"))
    raise ValueError(f"unknown suite {name!r}; known: {known}, or the path of a suite file (.yaml)")


def load_suite(path: Path) -> Suite:
    source = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise SuiteError(source, "(file)", f"cannot read: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise SuiteError(source, "(file)", f"not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise SuiteError(source, "(top level)", "expected a mapping")
    unknown = sorted(set(data) - SUITE_KEYS)
    if unknown:
        raise SuiteError(source, unknown[0], f"unknown key; known: {sorted(SUITE_KEYS)}")
    name = data.get("name", Path(path).stem)
    if not isinstance(name, str) or not name:
        raise SuiteError(source, "name", "expected a non-empty string")
    scenarios = data.get("scenarios")
    if not isinstance(scenarios, list) or not scenarios or not all(isinstance(s, str) for s in scenarios):
        raise SuiteError(source, "scenarios", "expected a non-empty list of family names or scenario files")
    resolved = tuple(_scenario(source, Path(path).parent, s, k) for k, s in enumerate(scenarios))
    seeds = _split_counts(source, "seeds", data.get("seeds"), minimum=0)
    base = {**SPLIT_BASE, **_split_counts(source, "base", data.get("base", {}), minimum=0)}
    return Suite(name, resolved, seeds, base, source)


def scenario_suite(paths: Sequence[str], seeds: int, split: str = "test", base: int = USER_BASE) -> Suite:
    """A suite of scenario files or folders of them (every ``*.yaml`` inside), ``seeds``
    seeds each from ``base``, as split ``split``."""
    if seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {seeds}")
    files: list[str] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.yaml")) + sorted(p.glob("*.yml"))
            if not found:
                raise FileNotFoundError(f"{p}: a folder without scenario files (*.yaml)")
            files += [str(f) for f in found]
        elif p.exists():
            files.append(str(p))
        else:
            raise FileNotFoundError(f"{p}: no such scenario file or folder")
    for f in files:
        load(f)  # one clear error for a malformed file, before any worker starts
    return Suite("scenarios", tuple(files), {split: seeds}, {**SPLIT_BASE, split: base}, "")


def _scenario(source: str, folder: Path, entry: str, k: int) -> str:
    """A family name as it is; a scenario file relative to the suite file's folder."""
    candidate = folder / entry
    target = str(candidate) if Path(entry).suffix in (".yaml", ".yml") else entry
    try:
        load(target)
    except ScenarioError as exc:
        raise SuiteError(source, f"scenarios[{k}]", str(exc)) from None
    return target


def _split_counts(source: str, key: str, value: Any, minimum: int) -> dict[str, int]:
    if not isinstance(value, dict):
        raise SuiteError(source, key, f"expected a mapping of splits {list(SPLITS)} to integers")
    out = {}
    for split, n in value.items():
        if split not in SPLITS:
            raise SuiteError(source, f"{key}.{split}", f"unknown split; known: {list(SPLITS)}")
        if isinstance(n, bool) or not isinstance(n, int) or n < minimum:
            raise SuiteError(source, f"{key}.{split}", f"expected an integer >= {minimum}, got {n!r}")
        out[split] = n
    return out
