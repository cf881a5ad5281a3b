"""What the executors share: the result types, one case run in a worker, compiled-code set-up.

:mod:`pathfollow.experiments.executor` (the entry points), :mod:`executor_pool` (local
processes) and :mod:`executor_dask` (a Dask cluster) build on these; the entry points
re-export them.
"""


from __future__ import annotations

import os
import pickle
import time
import traceback
from typing import Any, Callable, NamedTuple, Sequence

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
    index: int  # type: ignore[assignment]  # a field, not tuple.index (mypy's NamedTuple rule); position of the case in the list given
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
    from pathfollow.controllers.mpc import codegen as mpc_codegen
    from pathfollow.sim import kernel

    return {"pid": os.getpid(), "kernels": ["/".join(k) for k in kernel.compiled_kernels()], "solvers": mpc_codegen.loaded_solvers()}


def precompile(cases: Sequence[Case], *, lanes: int = 1) -> None:
    """Build (or load from the disk cache) the plant kernels ``cases`` need and the metrics' compiled
    code, in this process; the compiled loop's code too: the lockstep one (``lanes`` > 1) for the
    cases that go to a lockstep block, else the single-case one."""
    from pathfollow.errors import ValidationError
    from pathfollow.metrics.summary import warm_compiled
    from pathfollow.models import dual_track
    from pathfollow.models.registry import get_model
    from pathfollow.sim.kernel import precompile as compile_kernel
    from pathfollow.sim.kernel_lanes import make_step_lanes

    warm_compiled()  # every case is scored
    for plant, integrator, plant_kernel in dict.fromkeys((c.plant, c.sim.integrator, c.sim.plant_kernel) for c in cases):
        try:
            model = get_model(plant)
            # ('auto' resolves per run, on the packed plant: the warm-up run below builds what it picks)
            compile_kernel(model, integrator, make_step_lanes if plant_kernel == "lanes" and model is dual_track.MODEL else None)
        except ValidationError:  # an unknown plant is that case's error, reported by its worker
            pass
    # the compiled loop's code per plant, controller and observer: a two-sample run of the first such case
    # the first case of each kind: what its reset computes (a path, sta-rate's reference plan) is the first
    # worker's first group's (executor_affinity), inherited by the forked workers, not a plan nobody reuses
    compiled: dict = {}
    for c in cases:
        if c.sim.loop != "python" and not c.faults:
            compiled.setdefault((c.plant, c.controller, c.observer, c.sim.use_true_beta, c.sim.plant_kernel), c)
    for case in compiled.values():
        _warm_compiled_loop(case, lanes)


def _warm_compiled_loop(case: Case, lanes: int = 1) -> None:
    import dataclasses

    from pathfollow.experiments.case import resolve
    from pathfollow.models.registry import get_model
    from pathfollow.sim.compiled_loop import takes_compiled
    from pathfollow.sim.simulator import simulate

    try:
        r = resolve(dataclasses.replace(case, sim=case.sim.replace(duration=2 * case.sim.control_dt)))
        if r.controller is not None and takes_compiled(case.sim.loop, r.controller, r.observer, r.faults, bool(getattr(get_model(case.plant), "external", False))):
            if lanes > 1:  # the lockstep loop's code (the blocks run it), from a one-run batch
                from pathfollow.sim.lockstep import BatchRun, simulate_batch

                list(simulate_batch([BatchRun(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle)],
                                    lanes=lanes))
            else:
                simulate(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle)
        # (a case that runs the Python loop has nothing to warm: an MPC's solver would be built for nothing)
    except Exception:  # noqa: BLE001 - a case that cannot run says so in its own run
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
