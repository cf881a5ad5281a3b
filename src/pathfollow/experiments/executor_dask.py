"""Run cases on a Dask distributed cluster (``--scheduler tcp://HOST:PORT``) or a new LocalCluster.

Every case is one task. The task returns its result with any exception raised by the
case converted to a picklable one, so a task only fails for the infrastructure: a worker
that dies while running it. The scheduler then retries the task on another worker
(``distributed.scheduler.allowed-failures``; a LocalCluster started here allows one retry),
and a task that still fails is a :class:`WorkerDied` result. Worker processes live for the
whole sweep, so each compiles its kernels and loads its MPC solvers once, on its first case.

Files a case names (``path_file``, ``cones_file``, ``fmu:FILE.fmu``) are made absolute here, on
the client, and checked before anything is submitted: a worker runs in its own folder, often on
another machine (its cluster must share the file system). The case's key is the one given, so
a resumed sweep finds what it committed. A lost scheduler ends the sweep with
:class:`SchedulerLost` (the cases committed so far stay committed; the same command resumes),
not with every case left reported as a dead worker.

Interrupted (Ctrl-C, also while the LocalCluster starts), a LocalCluster started here is torn down
at once: Dask's shutdown messages are silenced and the worker processes it started are killed
(psutil, a dependency of distributed), then the cluster is closed with short timeouts. A graceful
close took 4-6 s and printed Dask's tracebacks (``Nanny failed to start``, ``Status.init``).
Dask's ``sync`` has a race of its own on Ctrl-C: the interrupt schedules its ``cancel`` on the event loop
thread, which raises ``NameError`` there when the call had not started yet, and tornado logs that with a
traceback before this thread can silence anything (1 interrupt in about 20 here). That one record is dropped
by a logging filter installed before the first Dask call (:class:`SyncCancelRace`); every other is kept.
"""

from __future__ import annotations

import contextlib
import logging
import time
from typing import Any, Iterator, Sequence

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case
from pathfollow.experiments.executor_base import Outcome, Reduce, WorkerDied, run_one, transportable


class SchedulerLost(ConnectionError):
    """The Dask scheduler went away during a sweep: an infrastructure failure of the whole run."""


RETRIES_ON_DEATH = 1  # allowed-failures of a LocalCluster started here: a dying case is retried once


def _task(case: Case, reduce: Reduce | None) -> tuple[Any, float]:
    result, wall = run_one(case, reduce)
    if isinstance(result, BaseException):
        result = transportable(result)
    return result, wall


def _absolute(field: str, name: str) -> str:
    import os

    full = os.path.abspath(os.path.expanduser(name))
    if not os.path.isfile(full):
        raise ValidationError(field, name, f"no such file ({full}, resolved on the client before the cases go to the workers)")
    return full


def client_paths(case: Case) -> Case:
    """``case`` with its files as absolute paths of this (the client's) folder, each checked to exist."""
    import dataclasses

    from pathfollow.models.registry import FMU_PREFIX

    changes: dict[str, Any] = {}
    for field in ("path_file", "cones_file"):
        name = getattr(case, field)
        if name is not None:
            changes[field] = _absolute(f"case.{field}", str(name))
    if case.plant.startswith(FMU_PREFIX):
        changes["plant"] = FMU_PREFIX + _absolute("--plant", case.plant[len(FMU_PREFIX):])
    return dataclasses.replace(case, **changes) if changes else case


def scheduler_lost(client, exc: BaseException) -> bool:
    """Whether a task's failure is the client's connection to the scheduler going away, not its worker dying."""
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        return False
    return client.status != "running" or "scheduler-connection-lost" in str(exc) or type(exc).__name__ in ("CommClosedError", "FutureCancelledError", "CancelledError")


SCHEDULER_SCHEMES = ("tcp", "tls")  # a scheduler other processes reach (inproc is one process's own; ws/ucx need extras)


def check_scheduler(address: str) -> str:
    """``address`` as SCHEME://HOST:PORT with a scheme and a port a worker can reach, or a ValidationError
    (``tcp://127.0.0.1`` without a port, ``http://...``, ``inproc://x`` were ValueErrors from distributed, exit 1)."""
    what = "must be a Dask scheduler address such as tcp://HOST:PORT"
    if not isinstance(address, str) or "://" not in address or not address.split("://", 1)[1]:
        raise ValidationError("--scheduler", address, what)
    scheme, rest = address.split("://", 1)
    if scheme not in SCHEDULER_SCHEMES:
        raise ValidationError("--scheduler", address, f"{what}: scheme {scheme!r} is not one of {', '.join(SCHEDULER_SCHEMES)}")
    host, sep, port = rest.rstrip("/").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValidationError("--scheduler", address, f"{what}: give the port (1-65535)")
    return address


def probe_scheduler(address: str) -> str:
    """``address`` if a Dask scheduler answers there (checked before a sweep writes anything)."""
    client, _ = _connect(address, None)
    client.close(timeout=2)
    return address


class SyncCancelRace(logging.Filter):
    """Drops tornado's log of distributed's ``sync.<locals>.cancel`` failing with ``NameError`` (its ``future``
    not assigned yet: the interrupt came before the call started). A bug of distributed (2026.11), harmless:
    there is nothing to cancel. Any other record passes."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not (isinstance(exc, NameError) and "sync.<locals>.cancel" in record.getMessage())


def _filter_sync_cancel_race() -> None:
    logger = logging.getLogger("tornado.application")
    if not any(isinstance(f, SyncCancelRace) for f in logger.filters):
        logger.addFilter(SyncCancelRace())


def _connect(scheduler: str | None, n_workers: int | None):
    _filter_sync_cancel_race()  # before the first Dask call: the race's record comes from the loop's thread
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValidationError("--scheduler" if scheduler else "--dask-local", scheduler or n_workers,
                              "needs Dask distributed (pip install 'pathfollow[dask]')") from None
    if scheduler is not None:
        check_scheduler(scheduler)
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise ValidationError("--scheduler", scheduler, f"no Dask scheduler answers there ({exc})") from None
    if not isinstance(n_workers, int) or isinstance(n_workers, bool) or not 1 <= n_workers <= 256:
        raise ValidationError("--dask-local", n_workers, "must be an integer in [1, 256]")
    # worker-saturation 1.0: a worker holds only the case it runs, so a dying worker takes only that
    # case's retry with it (at the default 1.1 a queued case is counted as killed too)
    before = _child_pids()
    cluster = None
    try:
        with dask.config.set({"distributed.scheduler.allowed-failures": RETRIES_ON_DEATH, "distributed.worker.daemon": False,
                              "distributed.scheduler.worker-saturation": 1.0}):
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, dashboard_address=None)
            cluster.pathfollow_children = before  # type: ignore[attr-defined]  # what _stop_local spares
            return Client(cluster), cluster
    except KeyboardInterrupt:  # while the cluster starts: its workers die with it, and so does Dask's
        if cluster is not None:  # (started, the client still connecting)
            _no_restarts(cluster)
        _kill_children_since(before)  # exit-time close of a cluster that never started (an AssertionError traceback)
        import atexit

        from distributed.deploy import spec

        atexit.unregister(spec.close_clusters)
        raise


def _child_pids() -> set[int]:
    import psutil

    return {p.pid for p in psutil.Process().children(recursive=True)}


def _silence_dask() -> None:
    for name in ("distributed", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _no_restarts(cluster) -> None:
    """Tell a LocalCluster's nannies that their workers are about to die for good. A nanny whose worker
    process exits starts a new one unless it is closing (its ``_on_worker_exit``): killed on an interrupt,
    the workers were restarted whenever the nanny saw the exit before ``cluster.close`` reached it (1 in
    10-20 interrupts here, more under load); the 0.5 s close then timed out on the new workers and Dask's
    close at exit waited out its 10 s, and their semaphores were reported leaked after our last line.
    ``close_gracefully`` is Dask's own "do not restart" mark (a plain status change, safe from this thread)."""
    _silence_dask()  # (close_gracefully logs at INFO)
    for nanny in list(getattr(cluster, "workers", {}).values()):
        with contextlib.suppress(Exception):
            nanny.close_gracefully()


def _kill_children_since(before: set[int]) -> None:
    """Kill this process's children that were not there before (the LocalCluster's), silencing Dask first."""
    import psutil

    _silence_dask()
    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            # multiprocessing's resource tracker stays: it frees the workers' semaphores once they are gone
            if child.pid not in before and not any("resource_tracker" in part for part in child.cmdline()):
                child.kill()


def _stop(client, cluster, interrupted: bool) -> None:
    """Close the client and a LocalCluster started here: at once, killing its workers, when interrupted."""
    if interrupted and cluster is not None:
        _no_restarts(cluster)  # before the kill: a nanny that sees its worker die must not start another
        _kill_children_since(getattr(cluster, "pathfollow_children", set()))
        with contextlib.suppress(Exception):
            client.close(timeout=0.5)
        with contextlib.suppress(Exception):
            cluster.close(timeout=0.5)
        return
    try:
        client.close(timeout=2)
        if cluster is not None:
            cluster.close(timeout=5)
    except KeyboardInterrupt:  # during the graceful close (every case done): it waited out Dask's 10 s close at exit
        if cluster is not None:
            _stop(client, cluster, True)
            import atexit

            from distributed.deploy import spec

            atexit.unregister(spec.close_clusters)
        raise


def iter_dask(cases: Sequence[Case], *, reduce: Reduce | None = None, scheduler: str | None = None,
              n_workers: int | None = None) -> Iterator[Outcome]:
    from distributed import as_completed

    sent = [client_paths(case) for case in cases]  # before the client: a missing file is exit 2 with nothing started
    client, cluster = _connect(scheduler, n_workers)
    futures: dict[Any, int] = {}
    interrupted = False
    try:
        stamp = time.time_ns()
        for i, case in enumerate(sent):  # unique keys: a second sweep never reuses a finished task
            futures[client.submit(_task, case, reduce, key=f"pathfollow-case-{stamp}-{i}", pure=False)] = i
        for fut in as_completed(list(futures)):
            i = futures.pop(fut)
            try:
                result, wall = fut.result()
            except Exception as exc:  # KilledWorker: the case's worker died twice; else the scheduler may be gone
                if scheduler_lost(client, exc):
                    raise SchedulerLost(f"the Dask scheduler {scheduler or 'of the LocalCluster'} was lost ({type(exc).__name__}: {exc}); "
                                        f"{len(futures) + 1} case(s) unfinished") from None
                yield Outcome(i, WorkerDied(RETRIES_ON_DEATH + 1, f"{type(exc).__name__}: {exc}"), 0.0, RETRIES_ON_DEATH + 1)
                continue
            yield Outcome(i, result, wall, 1)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        if futures and client.status == "running" and not interrupted:
            client.cancel(list(futures), force=True)
        _stop(client, cluster, interrupted)
