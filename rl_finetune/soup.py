"""Several PPO runs from one BC model and a mean of their weights.

Why: PPO runs from one starting model end far apart (docs/ppo.md), while each moves the
BC weights by about 0.1 %, so their mean is a model near all of them: a "model soup".
``finetune`` (``finetune.py``) comes here when ``FinetuneConfig.seeds`` holds more than one
seed; ``finetune_several(init, out, cfg)``

- trains one whole run per seed into ``out/seed_<n>/`` (``ppo.finetune_run``: resumable,
  with its own ``ppo.zip``, TensorBoard, eval history and exports), each in a process of its
  own (the spawn start method: its envs are processes again), all at once, their learners
  sharing the cores (``learner_threads``), or, with the ``ray`` backend, in a Ray task of
  its own;
- then writes to ``out``: ``config.json`` (the config with all seeds); ``model.pt``, the
  mean of the weights of some or all of the runs' final ``model.pt`` (what ``evaluate
  --driver ppo:OUT`` reads), chosen by ``FinetuneConfig.soup``: "greedy" (the default),
  ``greedy_soup`` on the validation split, its evaluations in ``out/soup/``; "uniform", all
  runs; ``param_drift.json``, how far that mean moved from the BC weights;
  ``finetune.json``.

A killed or failed run leaves the others' folders as they are; the same command again
resumes each run where it stopped and writes the mean when all are done. The runs end with
the command, however it is killed (``die_with_parent``). On a finished folder the same
command with another ``soup`` remakes ``model.pt`` from the same runs.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import multiprocessing
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from plantrl import atomic
from plantrl.eval.closed_loop import evaluate
from plantrl.parallel import connect_ray, resolve_backend
from plantrl.policies import checkpoint
from plantrl.policies.sb3_policy import weight_drift
from plantrl.rl_finetune.finetune_config import FinetuneConfig
from plantrl.rl_finetune.ppo import finetune_run, start_run_folder


class RunsFailed(RuntimeError):
    """One or more of the runs trained at once ended with an error."""


def member_folder(out: Path, seed: int) -> Path:
    return Path(out) / f"seed_{seed}"


def member_summaries(out: Path, seeds: tuple[int, ...]) -> dict[int, dict[str, Any]]:
    """Each finished run's ``finetune.json`` in ``out``, by seed."""
    return {s: json.loads((member_folder(out, s) / "finetune.json").read_text()) for s in seeds}


def die_with_parent(parent: int) -> None:
    """Asks Linux to send this process SIGTERM when its parent dies, however the parent dies:
    a ``finetune`` killed by a signal runs no clean-up, and its runs would train on as
    orphans. (Their own env workers end by themselves when their pipes close.)"""
    if sys.platform.startswith("linux"):
        pr_set_pdeathsig = 1  # <linux/prctl.h>
        ctypes.CDLL(None).prctl(pr_set_pdeathsig, int(signal.SIGTERM))
    if os.getppid() != parent:  # it died before the request took effect
        raise SystemExit(1)


def _train_member(
    init: str,
    out: str,
    cfg: FinetuneConfig,
    position: int,
    progress_bar: bool,
    parent: int,
    device: str,
    threads: int,
) -> None:
    die_with_parent(parent)
    finetune_run(
        Path(init),
        Path(out),
        cfg,
        progress_bar=progress_bar,
        bar_position=position,
        device=device,
        torch_threads=threads,
    )


def finetune_several(
    init: Path,
    out: Path,
    cfg: FinetuneConfig,
    progress_bar: bool = True,
    backend: str | None = None,
    device: str = "cpu",
) -> dict[str, Any]:
    """Train (or resume) one run per seed of ``cfg.seeds``; write a weight mean of them
    (``cfg.soup``). Returns the summary: the runs' budget, wall time, each run's throughput,
    the soup, the mean's drift from BC and each run's own summary.

    ``backend`` (``plantrl/parallel.py``): ``local`` trains the runs as processes of this
    machine; ``ray`` as one Ray task each, on whichever node has room for its envs and its
    learner, and scores the greedy soup's candidates with Ray tasks too. Every node must see
    ``out``."""
    out = Path(out)
    backend = resolve_backend(backend, os.cpu_count() or 1)
    with atomic.hold(out):
        ckpt = start_run_folder(init, out, cfg)
        start = time.perf_counter()
        if backend == "ray":
            _train_on_ray(ckpt, out, cfg, device)
        else:
            train_at_once(ckpt, out, cfg, learner_threads(cfg, os.cpu_count() or 1), progress_bar, device)
        train_seconds = time.perf_counter() - start
        members = member_summaries(out, cfg.seeds)
        soup_start = time.perf_counter()
        if cfg.soup == "greedy":
            soup = greedy_soup(out, cfg, backend)
            kept = soup["kept"]
        else:
            soup, kept = {"soup": "uniform"}, list(cfg.seeds)
        mean = checkpoint.save_average(out / "model.pt", [member_folder(out, s) / "model.pt" for s in kept])
        drift = weight_drift(mean, checkpoint.load(ckpt)[0])
        atomic.write_json(out / "param_drift.json", drift)
        first = members[cfg.seeds[0]]
        summary = {
            "runs": len(cfg.seeds),
            "seeds": list(cfg.seeds),
            "decisions": int(first["decisions"]),  # per run
            "iterations": int(first["iterations"]),
            # this command's wall time (training, if any was left, and the soup), and the soup's
            # part of it; each run's own training time is in members
            "seconds": time.perf_counter() - start,
            "train_seconds": train_seconds,
            "soup_seconds": time.perf_counter() - soup_start,
            # each run's own, while it trained (with the others that shared the cores then)
            "run_decisions_per_s": {str(s): m["decisions_per_s"] for s, m in members.items()},
            "soup": soup,
            "param_drift": drift,
            "members": {
                str(s): {k: v for k, v in m.items() if k != "param_drift"} for s, m in members.items()
            },
        }
        atomic.write_json(out / "finetune.json", summary)
        return summary


def run_cores(cfg: FinetuneConfig, available: int) -> int:
    """The CPUs a Ray task asks for to hold one run, out of ``available``: its env processes
    step while its learner waits, then the learner computes on ``torch_threads`` while they
    wait."""
    envs = cfg.n_envs if cfg.vec_env == "subproc" else 1  # "ray": the actors claim their own
    return max(1, min(available, max(envs, cfg.torch_threads)))


def learner_threads(cfg: FinetuneConfig, available: int) -> int:
    """The torch threads of each learner when all of ``cfg.seeds`` train at once on
    ``available`` cores: at most ``cfg.torch_threads``, and no more in all than the cores.
    Learners that ask for more threads than the cores hold spin against each other: on 2
    cores three ``quick`` runs at 2 threads each took 460 s, at 1 thread 129 s, one after
    another at 2 threads 174 s (docs/ppo.md)."""
    return max(1, min(cfg.torch_threads, available // len(cfg.seeds)))


def train_at_once(
    ckpt: Path, out: Path, cfg: FinetuneConfig, threads: int, progress_bar: bool = True, device: str = "cpu"
) -> None:
    """Train (or resume) the run of every seed of ``cfg.seeds`` into ``out/seed_<n>/``, all at
    once, each in a process of its own with a learner on ``threads`` torch threads; raises
    ``RunsFailed`` naming the runs that failed once all have ended."""
    context = multiprocessing.get_context("spawn")  # no forked torch threads or open pipes
    runs = []
    try:
        for position, seed in enumerate(cfg.seeds):
            process = context.Process(
                target=_train_member,
                args=(
                    str(ckpt),
                    str(member_folder(out, seed)),
                    cfg.member(seed),
                    position,
                    progress_bar,
                    os.getpid(),
                    device,
                    threads,
                ),
                name=f"finetune-seed-{seed}",
            )
            process.start()
            runs.append((seed, process))
        for _, process in runs:
            process.join()
    finally:  # interrupted: stop the others too; each resumes from its last finished iteration
        for _, process in runs:
            if process.is_alive():
                process.terminate()
                process.join()
    _raise_for([seed for seed, process in runs if process.exitcode != 0], out)


def _train_member_task(init: str, out: str, cfg: FinetuneConfig, device: str, threads: int) -> None:
    finetune_run(Path(init), Path(out), cfg, progress_bar=False, device=device, torch_threads=threads)


def _train_on_ray(ckpt: Path, out: Path, cfg: FinetuneConfig, device: str) -> None:
    ray = connect_ray(os.cpu_count() or 1)
    # a run's CPUs as on one machine, as far as the cluster has them; a task whose worker
    # dies runs again and resumes from the run folder
    cpus = run_cores(cfg, int(ray.cluster_resources().get("CPU", 1)))
    # a learner on more threads than its task claimed would spin against the tasks beside it
    threads = min(cfg.torch_threads, cpus)
    task = ray.remote(num_cpus=cpus, max_retries=3)(_train_member_task)
    refs = {
        seed: task.remote(str(ckpt), str(member_folder(out, seed)), cfg.member(seed), device, threads)
        for seed in cfg.seeds
    }
    failed = []
    for seed, ref in refs.items():
        try:
            ray.get(ref)
        except ray.exceptions.RayError as err:
            print(f"finetune seed {seed}: {err}", file=sys.stderr)
            failed.append(seed)
    _raise_for(failed, out)


def _raise_for(failed: list[int], out: Path) -> None:
    if failed:
        raise RunsFailed(
            f"{out}: the runs with seeds {failed} failed (their errors are above); "
            "the same command again resumes every run where it stopped"
        )


def greedy_soup(out: Path, cfg: FinetuneConfig, backend: str | None = None) -> dict[str, Any]:
    """The greedy soup of Wortsman et al. (2022) over the finished runs in ``out``: each run
    scored closed-loop on all routes of ``cfg.eval_split``, then, best first, a run joins the
    weight mean if the mean with it scores at least the DS of the mean without it. Returns
    the seeds kept and every score; the evaluations and candidate means stay in
    ``out/soup/``, where a killed evaluation resumes."""

    folder = out / "soup"

    def score(name: str, model: Path) -> float:
        # the folder is named by the weights too: an evaluation resumes only for the same model
        # (a run resumed with more decisions has another)
        digest = hashlib.sha256(model.read_bytes()).hexdigest()[:12]
        result = evaluate(
            f"ppo:{model}",
            cfg.suite,
            cfg.eval_split,
            folder / f"{name}_{digest}",
            cfg.eval_workers,
            backend=backend,
        )
        return float(result["ds"])

    runs = {seed: score(f"seed_{seed}", member_folder(out, seed) / "model.pt") for seed in cfg.seeds}
    order = sorted(cfg.seeds, key=lambda seed: -runs[seed])  # stable: ties keep the seeds' order
    kept, best = [order[0]], runs[order[0]]
    steps = []
    for seed in order[1:]:
        candidate = [*kept, seed]
        name = "mean_" + "_".join(map(str, candidate))
        path = folder / f"{name}.pt"
        checkpoint.save_average(path, [member_folder(out, s) / "model.pt" for s in candidate])
        ds = score(name, path)
        steps.append({"seeds": candidate, "ds": ds, "kept": ds >= best})
        if ds >= best:
            kept, best = candidate, ds
    summary = {
        "soup": "greedy",
        "split": cfg.eval_split,
        "runs": {str(seed): ds for seed, ds in runs.items()},
        "steps": steps,
        "kept": kept,
        "ds": best,
    }
    atomic.write_json(folder / "soup.json", summary)
    return summary
