"""Run many cases: in this process, on a pool of worker processes, or on a Dask cluster.

Cases are plain picklable configurations, so a worker rebuilds each run from its case
alone. :func:`iter_cases` yields each :class:`Outcome` as it finishes; :func:`run_cases`
collects them in the order of the cases and calls ``on_done`` as each finishes.

What comes back: the case's :class:`RunOutput` (physical failures are a status inside it),
or ``reduce(output)`` where one is given (a sweep keeps only its metrics and never ships a
trace between processes), or an exception where the case raised. An exception always
comes back: one that cannot be pickled travels as a :class:`CaseError` carrying its type,
message and traceback. A worker process that dies is replaced and its case retried once
on a fresh worker; a second death is a :class:`WorkerDied` result.

Compiled code is built once per worker, never per case: the parent loads (or compiles
once, into numba's disk cache) the plant kernels before forking, forked workers inherit
them, and each worker keeps its kernels and MPC solver libraries for every case it runs
(:func:`worker_stats` reports what a process holds).
"""

from __future__ import annotations

import multiprocessing as mp
from typing import Any, Callable, Iterator, Sequence

from pathfollow.experiments.case import Case
from pathfollow.experiments.executor_base import (  # noqa: F401 - the executors' shared names, re-exported
    INFRASTRUCTURE_ERRORS, CaseError, Outcome, Reduce, WorkerDied, _runtime_controllers, _spawnable, default_workers, precompile,
    register_in_worker, run_one, transportable, worker_stats)

def iter_cases(cases: Sequence[Case], *, workers: int = 1, reduce: Reduce | None = None, scheduler: str | None = None,
               dask_local: int | None = None, start_method: str | None = None) -> Iterator[Outcome]:
    """Yield one :class:`Outcome` per case as each finishes (any order).

    ``scheduler`` (``tcp://HOST:PORT``) runs on that Dask cluster, ``dask_local`` on a new
    ``LocalCluster`` of that many worker processes; otherwise ``workers`` local processes
    (1: in this process), started by ``start_method`` ("fork" where there is one, else
    "spawn"). Stopping the iteration (or Ctrl-C) stops the workers.
    """
    cases = list(cases)
    if scheduler is not None or dask_local is not None:
        from pathfollow.experiments.executor_dask import iter_dask

        yield from iter_dask(cases, reduce=reduce, scheduler=scheduler, n_workers=dask_local)
        return
    if workers <= 1 or len(cases) <= 1:
        for i, case in enumerate(cases):
            result, wall = run_one(case, reduce)
            yield Outcome(i, result, wall, 1)
        return
    from pathfollow.experiments.executor_pool import iter_pool

    method = start_method or ("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    registrations = _spawnable(_runtime_controllers(cases)) if method != "fork" else {}
    precompile(cases)  # forked workers inherit the code, spawned ones find it in the disk cache
    yield from iter_pool(cases, workers=workers, reduce=reduce, start_method=method, registrations=registrations)


def run_cases(cases: Sequence[Case], *, workers: int = 1, on_done: Callable[[int, Case, object], None] | None = None,
              reduce: Reduce | None = None, scheduler: str | None = None, dask_local: int | None = None,
              start_method: str | None = None) -> list[Any]:
    """Every case's result, in the order of ``cases``; ``on_done(i, case, result)`` as each finishes.

    The one entry point for batches of cases (compare, robustness, sweeps, tuning): same
    arguments as :func:`iter_cases`.
    """
    cases = list(cases)
    results: list[Any] = [None] * len(cases)
    for outcome in iter_cases(cases, workers=workers, reduce=reduce, scheduler=scheduler, dask_local=dask_local, start_method=start_method):
        results[outcome.index] = outcome.result
        if on_done:
            on_done(outcome.index, cases[outcome.index], outcome.result)
    return results
