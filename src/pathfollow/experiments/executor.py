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
import os
import pickle
import time
import traceback
from typing import Any, Callable, Iterator, NamedTuple, Sequence

from pathfollow.experiments.case import Case, RunOutput, run_case

Reduce = Callable[[RunOutput], Any]


class CaseError(RuntimeError):
    """An exception raised by a case whose own object could not be pickled."""

    def __init__(self, kind: str, message: str, trace: str = "") -> None:
        self.kind, self.message, self.trace = kind, message, trace
        super().__init__(f"{kind}: {message}")

    def __reduce__(self):
        return (type(self), (self.kind, self.message, self.trace))


class WorkerDied(RuntimeError):
    """The process running a case died (killed, out of memory, crashed) on every attempt."""

    def __init__(self, attempts: int, detail: str = "") -> None:
        self.attempts, self.detail = attempts, detail
        super().__init__(f"worker process died on {attempts} attempt(s){': ' + detail if detail else ''}")

    def __reduce__(self):
        return (type(self), (self.attempts, self.detail))


INFRASTRUCTURE_ERRORS = (WorkerDied,)  # never a property of the case: a re-run tries again


class Outcome(NamedTuple):
    index: int  # position of the case in the list given
    result: Any  # RunOutput, reduce(output), or an exception
    wall_s: float  # wall time of the case in its worker
    attempts: int  # 1, or 2 where the first worker died


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def transportable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling, else a :class:`CaseError` with its type, message and traceback."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        trace = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return CaseError(type(exc).__name__, str(exc), trace)


def run_one(case: Case, reduce: Reduce | None = None) -> tuple[Any, float]:
    """(result, wall seconds) of one case; an exception raised by the case is its result."""
    t0 = time.perf_counter()
    try:
        out = run_case(case)
        result = reduce(out) if reduce is not None else out
    except Exception as exc:  # reported per case; the batch goes on
        result = exc
    return result, time.perf_counter() - t0


def worker_stats() -> dict[str, Any]:
    """What this process has built: compiled plant kernels and loaded MPC solver libraries."""
    from pathfollow.controllers import mpc_codegen
    from pathfollow.sim import kernel

    return {"pid": os.getpid(), "kernels": sorted("/".join(k) for k in kernel._KERNELS), "solvers": sorted(mpc_codegen._LOADED)}


def precompile(cases: Sequence[Case]) -> None:
    """Build (or load from the disk cache) the plant kernels ``cases`` need, in this process."""
    from pathfollow.errors import ValidationError
    from pathfollow.models.registry import get_model
    from pathfollow.sim.kernel import precompile as compile_kernel

    for plant in dict.fromkeys(c.plant for c in cases):
        try:
            compile_kernel(get_model(plant))
        except ValidationError:  # an unknown plant is that case's error, reported by its worker
            pass


def _runtime_controllers(cases: Sequence[Case]) -> dict[str, type]:
    """Controllers the cases name that were registered at run time (a class, not a lazy target)."""
    from pathfollow.controllers.registry import CONTROLLERS

    names = {c.controller for c in cases if c.controller in CONTROLLERS}
    return {n: CONTROLLERS.target(n) for n in names if not isinstance(CONTROLLERS.target(n), str)}


def register_in_worker(classes: dict[str, type]) -> None:
    """Start of a spawned worker: the parent's run-time registrations (imported by reference)."""
    from pathfollow.controllers.registry import CONTROLLERS

    for name, cls in classes.items():
        if name not in CONTROLLERS:
            CONTROLLERS.register(name, cls)


def _spawnable(classes: dict[str, type]) -> dict[str, type]:
    """Forked workers inherit the registry; spawned ones import each class by module and name, so a
    class defined inside a function cannot reach them: refused before any work starts."""
    import pickle

    from pathfollow.errors import ValidationError

    for name, cls in classes.items():
        try:
            pickle.dumps(cls)
        except (pickle.PicklingError, AttributeError, TypeError):
            raise ValidationError("controller", name, f"registered from {cls.__module__}.{cls.__qualname__}, which a spawned worker "
                                  "cannot import (defined inside a function?): define it at module level, or use workers=1") from None
    return classes


_precompile = precompile  # the name other modules used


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
