"""Run many cases, in this process or across a pool of worker processes.

Cases are plain picklable configurations, so a worker rebuilds each run from
its case alone. Results come back in the order of the cases; ``on_done`` is
called as each finishes (for a progress display). A case that raises inside a
worker becomes a result with status ``error`` rather than stopping the batch.

Before starting workers, the parent loads (or compiles once, into numba's disk
cache) the plant kernels the cases need, so no worker compiles anything: forked
workers inherit them, spawned ones load them from the cache.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence

from pathfollow.experiments.case import Case, RunOutput, run_case


def default_workers() -> int:
    return max(1, min(2, os.cpu_count() or 1))


def _run(case: Case) -> RunOutput | BaseException:
    try:
        return run_case(case)
    except Exception as exc:  # reported per case; the batch goes on
        return exc


def _precompile(cases: Sequence[Case]) -> None:
    from pathfollow.errors import ValidationError
    from pathfollow.models.registry import get_model
    from pathfollow.sim.kernel import precompile

    for plant in dict.fromkeys(c.plant for c in cases):
        try:
            precompile(get_model(plant))
        except ValidationError:  # an unknown plant is that case's error, reported by its worker
            pass


def _runtime_controllers(cases: Sequence[Case]) -> dict[str, type]:
    """Controllers the cases name that were registered at run time (a class, not a lazy target)."""
    from pathfollow.controllers.registry import CONTROLLERS

    names = {c.controller for c in cases if c.controller in CONTROLLERS}
    return {n: CONTROLLERS.target(n) for n in names if not isinstance(CONTROLLERS.target(n), str)}


def _register_in_worker(classes: dict[str, type]) -> None:
    """Pool initializer of spawned workers: the parent's run-time registrations (imported by reference)."""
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


def run_cases(cases: Sequence[Case], *, workers: int = 1, on_done: Callable[[int, Case, object], None] | None = None,
              start_method: str | None = None) -> list[RunOutput | BaseException]:
    """``start_method`` picks the worker start ("fork" where there is one, else "spawn")."""
    results: list[RunOutput | BaseException | None] = [None] * len(cases)
    if workers <= 1 or len(cases) <= 1:
        for i, case in enumerate(cases):
            results[i] = _run(case)
            if on_done:
                on_done(i, case, results[i])
        return results  # type: ignore[return-value]
    import multiprocessing as mp

    method = start_method or ("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    ctx = mp.get_context(method)
    user = _runtime_controllers(cases) if method != "fork" else {}
    init = {"initializer": _register_in_worker, "initargs": (_spawnable(user),)} if user else {}
    _precompile(cases)  # forked workers inherit the code, spawned ones find it in the disk cache
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, **init) as pool:
        futures = {pool.submit(_run, case): i for i, case in enumerate(cases)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                results[i] = fut.result()
            except Exception as exc:  # a worker died
                results[i] = exc
            if on_done:
                on_done(i, cases[i], results[i])
    return results  # type: ignore[return-value]
