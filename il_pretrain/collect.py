"""Expert data collection: drive the expert over a suite split and record, per decision,
PlanT's inputs and the labels behaviour cloning needs.

Per sample (arrays in one ``.npz`` shard per route, ``N`` = max objects):

- inputs: ``objects`` (N, 6), ``object_class`` (N,), ``route`` (20, 2), ``speed_limit`` (1,)
  exactly as the env observes them;
- ``map`` (128, 128) uint8, only with ``map_raster`` (``collect --map-raster``): the SD-map
  raster of ``observation.map_raster``, for models with the map token. About 16 kB a sample
  before compression, and 4 to 60 ms of rendering a decision, so it is off by default;
- ``waypoints`` (8, 2): the ego's actual future positions 0.25 .. 2.0 s later, in the ego
  frame of the sample (so the last 8 decisions of a route give no sample);
- ``path`` (20, 2): the expert's path (its possibly shifted route, 0 .. 19 m), ego frame;
- ``target_speed`` (): the expert's target speed;
- ``forecast`` (N, 4) and ``forecast_mask`` (N,): each token's object 0.25 s later (x, y,
  yaw in the sample's ego frame, speed), matched by actor id; mask 0 where it is gone;
- what recovery augmentation needs (it is applied in the loader): the tokens are in the ego
  frame, so a shift and a rotation of the frame transform inputs and labels together;
- metadata: ``step``, and per shard the scenario, seed and a hash of the env config.

Filtering as in the paper: a route the expert did not solve (``success`` false) keeps no
samples, and samples whose decision had a collision while the ego stood are dropped.
One filter of ours: the launch from rest at a route's start (every decision before the ego
first reaches 90 % of the expert's target speed) is dropped. Ego speed is not an input, so a
launch frame and a cruising frame of the same scene look alike while their driven waypoints
differ by metres; no function fits both, and the averaged label teaches a slow cruise. The
model learns the cruising waypoints instead, and the speed controller does the launching.

DAgger rounds (``learner``: a PlanT checkpoint): the learner drives and a shadow expert
labels every state it reaches (``ExpertConfig(recheck_bypass=True)``). Its labels are the
expert's path, target speed and planned waypoints, so a route's last decisions are kept and
a route the learner failed keeps its samples: those states are what the round is for. The
launch filter and the standing-collision filter apply as above. One dataset folder holds
one learner's routes (or the expert's).

Storage: each route's shard is written to a temporary file and renamed, and ``index.json``
(also atomic) lists every route done, kept or not. A killed collection resumes with the
routes not in the index; a shard without an index entry is redone, so no sample is lost or
doubled.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from plantrl import atomic
from plantrl.envs.controllers import N_WAYPOINTS
from plantrl.envs.env import PlanTDrivingEnv
from plantrl.envs.geometry import to_ego, wrap_angle
from plantrl.envs.observation import map_raster as render_map
from plantrl.envs.observation import token_rows
from plantrl.envs.scenario import load
from plantrl.envs.scoring import route_result
from plantrl.envs.suites import get_suite
from plantrl.parallel import resolve_backend, run_jobs
from plantrl.policies.drivers import PlanTDriver
from plantrl.policies.expert import Expert, ExpertConfig

FORMAT_VERSION = 2  # 2: launch frames dropped
LAUNCH_FRACTION = 0.9
INPUT_KEYS = ("objects", "object_class", "route", "speed_limit")


def config_hash(config: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:12]


def collect_route(
    scenario: str, seed: int, learner: str | None = None, map_raster: bool = False
) -> dict[str, Any]:
    """Drive one route and record it; returns its arrays (empty if filtered) and a summary.

    Without ``learner`` the expert drives. With ``learner`` (a PlanT checkpoint) the learner
    drives and the expert labels the states it reaches (DAgger). ``map_raster`` also records
    each sample's map raster."""

    config = {"scenario": scenario}
    env = PlanTDrivingEnv(config)
    obs, _ = env.reset(seed=seed)
    expert = Expert(ExpertConfig(recheck_bypass=learner is not None))
    driver = PlanTDriver(f"bc:{learner}", Path(learner)) if learner is not None else None
    world = env.world
    assert world is not None and world.ego is not None
    input_keys = (*INPUT_KEYS, "map") if map_raster else INPUT_KEYS
    rec: dict[str, list] = {
        k: [] for k in (*input_keys, "path", "target_speed", "planned_waypoints", "standing_hit")
    }
    launched = False
    launch_end = 0
    poses, token_ids, id_pose = [], [], []
    steps: list[dict[str, Any]] = []
    while True:
        a, e = world.actors, world.ego
        rows, _ = token_rows(world, env.cfg.observation)
        token_ids.append(a.id[rows].copy())
        id_pose.append(
            {
                int(a.id[r]): (a.position[r].copy(), float(a.heading[r]), float(a.speed[r]))
                for r in np.flatnonzero(a.alive)
            }
        )
        poses.append((a.position[e].copy(), float(a.heading[e])))
        plan = expert.plan(world)
        if not launched:
            launched = float(a.speed[e]) >= LAUNCH_FRACTION * plan.target_speed
            launch_end = len(steps) + (0 if launched else 1)
        for k in INPUT_KEYS:
            rec[k].append(obs[k])
        if map_raster:  # rendered here, not by the env: the raster then costs only data runs
            rec["map"].append(render_map(world))
        rec["path"].append(plan.path.astype(np.float32))
        rec["target_speed"].append(np.float32(plan.target_speed))
        rec["planned_waypoints"].append(plan.waypoints.astype(np.float32))
        action = plan.to_action() if driver is None else driver.act(env, obs)
        obs, _, terminated, truncated, info = env.step(action)
        steps.append(info["events"])
        rec["standing_hit"].append(any(c["ego_standing"] for c in info["events"]["collisions"]))
        if terminated or truncated:
            break
    assert world.tracker is not None
    result = route_result(scenario, load(scenario).family, seed, steps, world.tracker.unstopped_crashes())
    n_obj = env.cfg.observation.max_objects
    # The expert's own waypoint labels are where it then drove; a learner's states get the
    # expert's planned waypoints (where the learner drove is not what we want it to learn),
    # so those samples need no future and the route's end is kept.
    last = len(steps) - N_WAYPOINTS if driver is None else len(steps) - 1
    keep = [i for i in range(launch_end, last) if not rec["standing_hit"][i]]
    arrays: dict[str, np.ndarray] = {}
    if (result.success or driver is not None) and keep:
        wps, fc, mask = [], [], []
        for i in keep:
            pos, heading = poses[i]
            if driver is None:
                future = np.array([poses[i + k][0] for k in range(1, N_WAYPOINTS + 1)])
                wps.append(to_ego(future, pos, heading).astype(np.float32))
            else:
                wps.append(rec["planned_waypoints"][i])
            f = np.zeros((n_obj, 4), np.float32)
            m = np.zeros(n_obj, np.float32)
            for slot, actor in enumerate(token_ids[i]):
                nxt = id_pose[i + 1].get(int(actor))
                if nxt is not None:
                    f[slot, :2] = to_ego(nxt[0], pos, heading)
                    f[slot, 2] = wrap_angle(nxt[1] - heading)
                    f[slot, 3] = nxt[2]
                    m[slot] = 1.0
            fc.append(f)
            mask.append(m)
        for k in input_keys:
            arrays[k] = np.stack([rec[k][i] for i in keep])
        arrays["path"] = np.stack([rec["path"][i] for i in keep])
        arrays["target_speed"] = np.array([rec["target_speed"][i] for i in keep], np.float32)
        arrays["waypoints"] = np.stack(wps)
        arrays["forecast"] = np.stack(fc)
        arrays["forecast_mask"] = np.stack(mask)
        arrays["step"] = np.array(keep, np.int32)
    summary = {
        "scenario": scenario,
        "family": result.family,
        "seed": seed,
        "success": result.success,
        "ds": result.ds,
        "decisions": len(steps),
        "samples": int(len(arrays.get("step", []))),
        "config_hash": config_hash(dataclasses.asdict(env.cfg)),
        "learner": learner,
        "map_raster": map_raster,
    }
    return {"arrays": arrays, "summary": summary}


def _worker(job: tuple[str, int, str | None, bool, str]) -> dict[str, Any]:
    """One route, its shard written here (atomically), so that only its index entry travels
    back to the process that owns the folder: no large arrays through a pool or Ray."""
    scenario, seed, learner, map_raster, out_dir = job
    out = collect_route(scenario, seed, learner, map_raster)
    s = out["summary"]
    if out["arrays"]:
        atomic.write_bytes(
            Path(out_dir) / "shards" / shard_name(scenario, seed), _npz_bytes(out["arrays"], s)
        )
    return s


def shard_name(scenario: str, seed: int) -> str:
    return f"{scenario}__{seed}.npz"


def _npz_bytes(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> bytes:
    buf = io.BytesIO()
    payload: dict[str, Any] = {**arrays, "meta": np.array(json.dumps(meta))}
    np.savez_compressed(buf, **payload)
    return buf.getvalue()


def read_index(out_dir: Path) -> dict[str, Any]:
    path = Path(out_dir) / "index.json"
    if not path.exists():
        return {"format_version": FORMAT_VERSION, "routes": {}}
    index = json.loads(path.read_text())
    if index.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{path}: dataset format {index.get('format_version')}, this plantrl reads {FORMAT_VERSION}"
        )
    return index


def recorded_split(out_dir: Path) -> tuple[str, str] | None:
    """The (suite, split) a dataset's routes come from, as ``collect`` recorded them; None
    for a dataset written before plantrl recorded them."""
    index = read_index(out_dir)
    if "suite" not in index:
        return None
    return index["suite"], index["split"]


def collect(
    suite: str,
    split: str,
    out_dir: Path,
    workers: int = 2,
    limit: int | None = None,
    learner: Path | None = None,
    map_raster: bool = False,
    backend: str | None = None,
) -> dict[str, Any]:
    """Record a suite split into ``out_dir``; with ``learner`` (a PlanT checkpoint or BC run
    folder) the learner drives and the expert labels (one DAgger round). ``map_raster``
    records the map raster too; one dataset folder holds routes of one setting. ``backend``:
    ``local`` worker processes or ``ray`` tasks (``plantrl/parallel.py``)."""
    learner_key = None
    if learner is not None:
        from plantrl.policies import checkpoint  # torch: only when a model drives

        learner_key = str(checkpoint.resolve(learner))
    if split == "probe":
        raise ValueError("probe seeds are for the insight probes only, never for data collection")
    backend = resolve_backend(backend, workers)
    pairs = get_suite(suite).pairs(split)
    if limit is not None:
        pairs = pairs[:limit]
    out_dir = Path(out_dir)
    with atomic.hold(out_dir):
        (out_dir / "shards").mkdir(parents=True, exist_ok=True)
        for tmp in (out_dir / "shards").glob(".*.tmp"):
            tmp.unlink()  # left by a kill mid-write
        index = read_index(out_dir)
        done = {r.get("learner") for r in index["routes"].values()}
        if done and done != {learner_key}:
            raise ValueError(f"{out_dir}: holds routes driven by {sorted(map(str, done))}; use a new --out")
        origin = (index.get("suite", suite), index.get("split", split))
        if index["routes"] and origin != (suite, split):
            raise ValueError(
                f"{out_dir}: holds routes of {origin[0]}/{origin[1]}, not {suite}/{split}; use a new --out"
            )
        index["suite"], index["split"] = suite, split
        rasters = {bool(r.get("map_raster", False)) for r in index["routes"].values()}
        if rasters and rasters != {map_raster}:
            have = "with" if rasters == {True} else "without"
            raise ValueError(f"{out_dir}: holds routes recorded {have} map rasters; use a new --out")
        todo = [
            (s, seed, learner_key, map_raster, str(out_dir))
            for s, seed in pairs
            if shard_name(s, seed) not in index["routes"]
        ]
        start = time.perf_counter()
        new_samples = 0
        with tqdm(total=len(pairs), initial=len(pairs) - len(todo), desc="collect", unit="route") as bar:

            def record(s: dict[str, Any]) -> None:
                nonlocal new_samples
                index["routes"][shard_name(s["scenario"], s["seed"])] = s
                atomic.write_json(out_dir / "index.json", index)
                new_samples += s["samples"]
                bar.update(1)
                bar.set_postfix(samples=sum(r["samples"] for r in index["routes"].values()))

            for summary in run_jobs(_worker, todo, workers, backend):
                record(summary)
        elapsed = time.perf_counter() - start
        routes = index["routes"].values()
        return {
            "routes": len(index["routes"]),
            "kept_routes": sum(1 for r in routes if r["samples"]),
            "samples": sum(r["samples"] for r in routes),
            "new_samples": new_samples,
            "seconds": elapsed,
            "samples_per_s": new_samples / elapsed if elapsed > 0 else 0.0,
        }


def read_shard(path: Path) -> dict[str, np.ndarray]:
    """One route's sample arrays (its ``meta`` left out)."""
    with np.load(path) as z:
        return {key: z[key] for key in z.files if key != "meta"}


def load_shards(out_dir: Path | list[Path]) -> dict[str, np.ndarray]:
    """Every kept sample of one dataset or several (an expert set and its DAgger rounds),
    concatenated, with ``seed`` and ``scenario_id`` (numbered over all of them)."""
    dirs = [Path(d) for d in (out_dir if isinstance(out_dir, list) else [out_dir])]
    indices = []
    for d in dirs:
        if not (d / "index.json").exists():
            raise FileNotFoundError(
                f"{d}: not a plantrl dataset (no index.json); run plantrl collect --out {d}"
            )
        indices.append(read_index(d))
    scenarios = sorted({r["scenario"] for index in indices for r in index["routes"].values()})
    parts: dict[str, list[np.ndarray]] = {}
    first: tuple[Path, set[str]] | None = None
    for d, index in zip(dirs, indices, strict=True):
        for name, r in sorted(index["routes"].items()):
            if not r["samples"]:
                continue
            shard = read_shard(d / "shards" / name)
            if first is None:
                first = (d / "shards" / name, set(shard))
            elif set(shard) != first[1]:  # e.g. one set recorded with map rasters, one without
                raise ValueError(
                    f"{d / 'shards' / name}: holds the arrays {sorted(shard)}, but {first[0]} holds "
                    f"{sorted(first[1])}; datasets recorded with and without --map-raster do not mix"
                )
            n = int(shard["step"].shape[0])
            for key, value in shard.items():
                parts.setdefault(key, []).append(value)
            parts.setdefault("seed", []).append(np.full(n, r["seed"], np.int64))
            scenario_id = scenarios.index(r["scenario"])
            parts.setdefault("scenario_id", []).append(np.full(n, scenario_id, np.int64))
    if not parts:
        raise ValueError(f"{', '.join(map(str, dirs))}: the dataset holds no samples")
    return {k: np.concatenate(v) for k, v in parts.items()}


def dataset_info(out_dir: Path) -> str:
    index = read_index(Path(out_dir))
    routes = list(index["routes"].values())
    if not routes:
        return f"{out_dir}: empty dataset"
    data = load_shards(Path(out_dir))
    n = data["step"].shape[0]
    mix: dict[str, int] = {}
    for r in routes:
        mix[r["family"]] = mix.get(r["family"], 0) + r["samples"]
    size = sum(p.stat().st_size for p in (Path(out_dir) / "shards").glob("*.npz"))
    ts = data["target_speed"]
    wp_end = np.linalg.norm(data["waypoints"][:, -1], axis=1)
    lines = [
        f"dataset {out_dir}: {n} samples from {sum(1 for r in routes if r['samples'])} of {len(routes)} "
        f"routes ({size / 2**20:.1f} MiB)",
        f"target speed m/s: mean {ts.mean():.2f}, p10 {np.percentile(ts, 10):.2f}, "
        f"p90 {np.percentile(ts, 90):.2f}, stopped (< 0.5) {100 * np.mean(ts < 0.5):.1f} %",
        f"distance to the last waypoint m: mean {wp_end.mean():.2f}, max {wp_end.max():.2f}",
        f"path lateral offset at 19 m: mean |y| {np.abs(data['path'][:, -1, 1]).mean():.2f} m",
        f"objects per sample: mean {(data['object_class'] > 0).sum(axis=1).mean():.1f}",
        "map rasters: " + ("yes (128 x 128)" if "map" in data else "no (collect --map-raster records them)"),
        "scenario mix (samples):",
    ]
    lines += [f"  {fam:32s} {count:7d}" for fam, count in sorted(mix.items())]
    dropped = [r for r in routes if not r["samples"]]
    if dropped:
        lines.append(f"routes dropped (expert did not solve them): {len(dropped)}")
    return "\n".join(lines)
