"""Run independent jobs in worker processes or on a Ray cluster, yielding results as they
finish.

Two backends: ``local`` (a spawned multiprocessing pool, the default) and ``ray`` (Ray
tasks, on a local Ray instance or the cluster that ``RAY_ADDRESS`` names; the ``[ray]``
extra). Setting ``RAY_ADDRESS`` makes ``ray`` the default. Results come back in completion
order either way; the caller keys them by what they are (scenario and seed), never by which
worker ran them, so both backends give the same rows.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import socket
from collections.abc import Callable, Iterator, Sequence
from typing import Any

BACKENDS = ("local", "ray")
# Jobs per Ray task. A route takes 0.35 s (expert) to 1 s (PlanT) on one core and a Ray call
# costs milliseconds, but a task's results arrive only when all its routes are done: small
# chunks keep what a kill loses small and the workers evenly loaded.
RAY_CHUNK = 8
# The object store of a local Ray instance: results are small dicts and index entries, no
# large arrays travel through it (collection workers write their shards themselves).
RAY_OBJECT_STORE_BYTES = 256 * 1024**2


def default_backend() -> str:
    return "ray" if os.environ.get("RAY_ADDRESS") else "local"


def resolve_backend(backend: str | None, workers: int) -> str:
    """The backend to use (``None``: ``default_backend``), checked before any work starts:
    an unknown name, or ``ray`` without Ray or its cluster, is one clear error here."""
    backend = backend or default_backend()
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; known: {list(BACKENDS)}")
    if backend == "ray":
        connect_ray(workers)
    return backend


def run_jobs(
    fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int, backend: str | None = None
) -> Iterator[Any]:
    """``fn(job)`` for every job, in completion order; in-process when one local worker
    suffices.

    Local workers are spawned, not forked: a fork after torch has started its thread pool can
    hang the child. ``fn`` must be a module-level function (both backends pickle it by name).
    """
    if resolve_backend(backend, workers) == "ray":
        yield from _ray_jobs(fn, jobs, workers)
    elif workers > 1 and len(jobs) > 1:
        with mp.get_context("spawn").Pool(workers) as pool:
            yield from pool.imap_unordered(fn, jobs)
    else:
        for job in jobs:
            yield fn(job)


def connect_ray(workers: int) -> Any:
    """The ``ray`` module, connected: to ``RAY_ADDRESS`` if set, else to a local instance of
    ``workers`` CPUs (started once per process)."""
    try:
        import ray  # the optional [ray] extra, loaded only when asked for
    except ImportError:
        raise ValueError("--backend ray needs Ray: pip install -e '.[ray]' (or unset RAY_ADDRESS)") from None
    if not ray.is_initialized():
        address = os.environ.get("RAY_ADDRESS")
        if address:
            _check_reachable(address)
            ray.init(address=address, log_to_driver=False)
        else:  # a local instance of this machine's cores
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                object_store_memory=RAY_OBJECT_STORE_BYTES,
            )
    return ray


def _check_reachable(address: str) -> None:
    """A quick look at ``host:port`` before ``ray.init``, which waits minutes on a wrong one."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except (OSError, ValueError) as exc:
        raise ValueError(
            f"no Ray cluster reachable at RAY_ADDRESS={address} ({exc}); start one there with "
            "`ray start --head`, or unset RAY_ADDRESS"
        ) from None


def _run_chunk(fn: Callable[[Any], Any], jobs: list[Any]) -> list[Any]:
    return [fn(job) for job in jobs]


def _ray_jobs(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int) -> Iterator[Any]:
    if not jobs:
        return
    ray = connect_ray(workers)
    # a task whose worker dies is run again elsewhere: a killed worker costs only its chunk
    task = ray.remote(num_cpus=1, max_retries=3)(_run_chunk)
    size = max(1, min(RAY_CHUNK, math.ceil(len(jobs) / (2 * max(workers, 1)))))
    pending = [task.remote(fn, list(jobs[i : i + size])) for i in range(0, len(jobs), size)]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            yield from ray.get(ref)
