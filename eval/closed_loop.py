"""Closed-loop benchmark: run a driver over a suite split in worker processes and score it.

``evaluate`` writes to its output folder:

- ``routes.jsonl``: one scored route per line, appended as each finishes, so a killed run
  resumes where it stopped (a torn last line is dropped and that route run again);
- ``summary.json``: the suite metrics (``eval.metrics.summarise``), written atomically;
- ``results.md``: the same as markdown tables, overall and per family.

``compare`` pairs two result folders over their shared (scenario, seed) routes and gives the
mean DS difference with a bootstrap 95 % interval.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tqdm import tqdm

from plantrl import atomic
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.scenario import load
from plantrl.envs.scoring import RouteResult, route_result
from plantrl.envs.suites import Suite, get_suite
from plantrl.eval.metrics import paired_bootstrap, summarise
from plantrl.parallel import resolve_backend, run_jobs
from plantrl.policies.drivers import make_driver


def episode(driver_spec: str, scenario: str, seed: int) -> Iterator[tuple[PlanTDrivingEnv, dict, dict]]:
    """One episode of one driver: ``(env, obs, info)`` after each decision, the last one
    where it ended. ``run_route`` scores it; ``eval.trace`` prints it."""
    driver = make_driver(driver_spec)
    env = PlanTDrivingEnv({"scenario": scenario})
    obs, _ = env.reset(seed=seed)
    driver.reset(env)
    while True:
        obs, _, terminated, truncated, info = env.step(driver.act(env, obs))
        yield env, obs, info
        if terminated or truncated:
            return


def run_route(driver_spec: str, scenario: str, seed: int) -> dict[str, Any]:
    """One episode of one driver, scored."""
    steps, offsets = [], []
    for env, _, info in episode(driver_spec, scenario, seed):
        world = env.world
        assert world is not None and world.route is not None
        steps.append(info["events"])
        offsets.append(
            world.route.lateral_offset(world.actors.position[world.ego], info["events"]["progress_m"])
        )
    assert world is not None and world.tracker is not None
    family = load(scenario).family
    unstopped = world.tracker.unstopped_crashes()
    return route_result(scenario, family, seed, steps, unstopped, lateral_offsets=offsets).to_dict()


def _worker(job: tuple[str, str, int]) -> dict[str, Any]:
    return run_route(*job)


def read_routes(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line torn by a kill: that route runs again
    return out


def evaluate(
    driver_spec: str,
    suite: str | Suite,
    split: str,
    out_dir: Path,
    workers: int = 2,
    limit: int | None = None,
    backend: str | None = None,
) -> dict[str, Any]:
    """Scores ``driver_spec`` on a suite split (a packaged suite's name, a suite file, or a
    ``Suite``, e.g. ``envs.suites.scenario_suite`` of scenario files) into ``out_dir``.
    ``backend``: ``local`` worker processes or ``ray`` tasks (``plantrl/parallel.py``); this
    process alone writes the folder, so a kill and resume work the same on both."""
    make_driver(driver_spec)  # fail now, not in a worker, on an unknown driver
    backend = resolve_backend(backend, workers)
    suite = get_suite(suite) if isinstance(suite, str) else suite
    pairs = suite.pairs(split)
    if limit is not None:
        pairs = pairs[:limit]
    out_dir = Path(out_dir)
    with atomic.hold(out_dir):  # creates it
        routes_path = out_dir / "routes.jsonl"
        done = {(r["scenario"], r["seed"]): r for r in read_routes(routes_path)}
        # rewrite the file without a torn tail before appending to it
        atomic.write_text(routes_path, "".join(json.dumps(r) + "\n" for r in done.values()))
        todo = [(driver_spec, s, seed) for s, seed in pairs if (s, seed) not in done]
        with (
            open(routes_path, "a") as f,
            tqdm(
                total=len(pairs), initial=len(pairs) - len(todo), desc=f"evaluate {driver_spec}", unit="route"
            ) as bar,
        ):

            def record(r: dict[str, Any]) -> None:
                done[(r["scenario"], r["seed"])] = r
                f.write(json.dumps(r) + "\n")
                f.flush()
                os.fsync(f.fileno())
                bar.update(1)

            for r in run_jobs(_worker, todo, workers, backend):
                record(r)
        results = [RouteResult.from_dict(done[p]) for p in pairs]
        summary = summarise(results)
        summary.update({"driver": driver_spec, "suite": suite.name, "split": split})
        if not suite.packaged:  # a suite file of the user's, or scenario files: name them
            summary.update({"suite_file": suite.source, "scenarios": list(suite.scenarios)})
        atomic.write_json(out_dir / "summary.json", summary)
        atomic.write_text(out_dir / "results.md", results_table(summary))
        return summary


def results_table(summary: dict[str, Any]) -> str:
    head = (
        "| family | routes | DS | DS w/o min-speed | RC | IS | NDS | SR % | min-speed factor | "
        "min-speed % | short checkpoints | coll/km veh | ped | static | into standing vehicles | "
        "post-crash m |"
    )
    rule = "|" + " --- |" * (head.count("|") - 1)

    def row(name: str, s: dict[str, Any]) -> str:
        c = s["collisions_per_km"]
        standing = s["into_standing_vehicles"]
        return (
            f"| {name} | {s['routes']} | {s['ds']:.1f} | {s['ds_without_min_speed']:.1f} | {s['rc']:.1f} | "
            f"{s['is']:.3f} | {s['nds']:.1f} | {s['success_rate']:.1f} | {s['min_speed_factor']:.3f} | "
            f"{s['min_speed_pct']:.1f} | {s['min_speed_infractions']} | "
            f"{c['vehicle']:.2f} | {c['pedestrian']:.2f} | {c['static']:.2f} | "
            f"{'-' if standing is None else standing} | {s['post_crash_m']:.2f} |"
        )

    lines = [
        f"# {summary.get('driver', '?')} on {summary.get('suite', '?')}/{summary.get('split', '?')}",
        "",
        head,
        rule,
        row("**all**", summary),
    ]
    lines += [row(f, s) for f, s in summary["per_family"].items()]
    return "\n".join(lines) + "\n"


def compare(a_dir: Path, b_dir: Path, samples: int = 10_000) -> dict[str, Any]:
    """DS of A minus DS of B over their shared routes, with a paired bootstrap interval."""
    runs = []
    for d in (a_dir, b_dir):
        path = Path(d) / "routes.jsonl"
        if not path.exists():
            raise FileNotFoundError(f"{path}: no results there (run plantrl evaluate --out {d} first)")
        runs.append({(r["scenario"], r["seed"]): float(r["ds"]) for r in read_routes(path)})
    result = paired_bootstrap(runs[0], runs[1], samples=samples)
    result.update({"a": str(a_dir), "b": str(b_dir)})
    return result
