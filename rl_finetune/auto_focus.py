"""``resolve_auto_focus``: the focus of PPO's episodes, measured on the model to be fine-tuned.

With ``FinetuneConfig.auto_focus = k`` the IL model first drives the first k routes of each
scenario of the training split, into ``OUT/auto_focus/`` (an evaluation folder: a killed run
resumes it, a finished one is read back). Each scenario gets a weight by
``FinetuneConfig.auto_focus_by``, so the ``focus_share`` of the episodes goes where this model
fails, in proportion, without a family named by hand:

- ``"shortfall"``: 100 minus its mean DS there. This also weighs the minimum-speed factor,
  which costs DS on scenes without any collision;
- ``"collisions"``: its collisions per route there, what the reward penalises.

Scenarios without a failure get no extra share. The measured scenarios and weights replace
``focus`` and ``focus_weights`` in the run's config.json, where a reader finds them.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

from plantrl.envs.suites import get_suite
from plantrl.eval.closed_loop import evaluate, read_routes
from plantrl.policies import checkpoint
from plantrl.rl_finetune.finetune_config import FinetuneConfig

FOLDER = "auto_focus"


def _scenario_means(
    routes: list[dict[str, Any]], value: Callable[[dict[str, Any]], float]
) -> dict[str, float]:
    """Scenario -> the mean of ``value`` over its routes, sorted by scenario, so the config
    reads the same on every resume."""
    values: dict[str, list[float]] = defaultdict(list)
    for route in routes:
        values[route["scenario"]].append(value(route))
    return {s: sum(v) / len(v) for s, v in sorted(values.items())}


def _positive(weights: dict[str, float]) -> dict[str, float]:
    """``weights`` rounded to 0.01, those that round to 0 or below left out."""
    rounded = {s: round(w, 2) for s, w in weights.items()}
    return {s: w for s, w in rounded.items() if w > 0}


def shortfall_weights(routes: list[dict[str, Any]]) -> dict[str, float]:
    """Scenario -> 100 minus its mean DS over ``routes`` (evaluation records), rounded to
    0.01; scenarios at 100 are left out."""
    means = _scenario_means(routes, lambda route: float(route["ds"]))
    return _positive({s: 100.0 - ds for s, ds in means.items()})


def collision_weights(routes: list[dict[str, Any]]) -> dict[str, float]:
    """Scenario -> its mean count of collisions per route over ``routes``, rounded to 0.01;
    scenarios without a collision are left out."""
    return _positive(_scenario_means(routes, lambda route: float(sum(route["collisions"].values()))))


WEIGHTS = {"shortfall": shortfall_weights, "collisions": collision_weights}


def resolve_auto_focus(init: Path, out: Path, cfg: FinetuneConfig) -> FinetuneConfig:
    """``cfg`` with ``focus`` and ``focus_weights`` measured from ``init`` (module doc); as
    it is when ``cfg.auto_focus`` is 0. A model without any failure there keeps no focus."""
    if not cfg.auto_focus:
        return cfg
    suite = get_suite(cfg.suite)
    folder = Path(out) / FOLDER
    limit = cfg.auto_focus * len(suite.scenarios)
    evaluate(f"bc:{checkpoint.resolve(init)}", suite, cfg.split, folder, cfg.eval_workers, limit=limit)
    # routes left in the folder by an earlier, larger k must not weigh in
    driven = set(suite.pairs(cfg.split)[:limit])
    routes = [r for r in read_routes(folder / "routes.jsonl") if (r["scenario"], r["seed"]) in driven]
    weights = WEIGHTS[cfg.auto_focus_by](routes)
    if not weights:
        print(f"auto_focus: {init} has no {cfg.auto_focus_by} on {cfg.suite}/{cfg.split}; no focus")
        return dataclasses.replace(cfg, focus=(), focus_weights=(), focus_share=0.0, auto_focus=0)
    print(
        f"auto_focus weights ({cfg.auto_focus_by}): " + ", ".join(f"{s} {w:.2f}" for s, w in weights.items())
    )
    return dataclasses.replace(cfg, focus=tuple(weights), focus_weights=tuple(weights.values()))
