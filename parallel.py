"""Run independent jobs in worker processes, yielding results as they finish."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Iterator, Sequence
from typing import Any


def run_jobs(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int) -> Iterator[Any]:
    """``fn(job)`` for every job, in completion order; in-process when one worker suffices.

    Workers are spawned, not forked: a fork after torch has started its thread pool can
    hang the child. ``fn`` must be a module-level function."""
    if workers > 1 and len(jobs) > 1:
        with mp.get_context("spawn").Pool(workers) as pool:
            yield from pool.imap_unordered(fn, jobs)
    else:
        for job in jobs:
            yield fn(job)
