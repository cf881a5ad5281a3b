"""A Dask evaluator for :func:`pathfollow.experiments.tuning.tune` (``tune --scheduler`` / ``--dask-local``).

Each case of a batch is one Dask task; results come back in the order of the cases, an
exception per case that raised (the batch goes on), as with the process pool. Tuning asks and
tells trials in batch order, so the gains do not depend on the evaluator (tests).
"""

from __future__ import annotations

import contextlib
from typing import Iterator, Sequence

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, RunOutput


def _evaluate(case: Case) -> RunOutput | BaseException:
    from pathfollow.experiments.case import run_case

    try:
        return run_case(case)
    except Exception as exc:  # reported per case, like the pool's
        return exc


class DaskEvaluator:
    """Evaluate cases on a ``distributed.Client``."""

    def __init__(self, client) -> None:
        self.client = client

    def __call__(self, cases: Sequence[Case]) -> list[RunOutput | BaseException]:
        from pathfollow.experiments.executor_dask import SchedulerLost, client_paths, scheduler_lost

        futures = self.client.map(_evaluate, [client_paths(c) for c in cases], pure=False)
        out: list[RunOutput | BaseException] = []
        for fut in futures:
            try:
                out.append(fut.result())
            except Exception as exc:  # a worker died: that case scores the worst; a lost scheduler stops the tuning
                if scheduler_lost(self.client, exc):
                    raise SchedulerLost(f"the Dask scheduler was lost ({type(exc).__name__}: {exc})") from None
                out.append(exc)
        return out


def check_dask_options(scheduler: str | None, local_workers: int | None) -> None:
    """What :func:`dask_evaluator` refuses before it connects (``tune`` checks it before it claims its folder)."""
    if (scheduler is None) == (local_workers is None):
        raise ValidationError("--scheduler/--dask-local", (scheduler, local_workers), "give exactly one")
    if local_workers is not None and local_workers < 1:
        raise ValidationError("--dask-local", local_workers, "must be >= 1")
    if scheduler is not None and "://" not in scheduler:
        raise ValidationError("--scheduler", scheduler, "must be an address such as tcp://HOST:PORT")


@contextlib.contextmanager
def dask_evaluator(scheduler: str | None = None, local_workers: int | None = None) -> Iterator[DaskEvaluator]:
    """A client on ``scheduler`` (``tcp://HOST:PORT``) or on a ``LocalCluster`` of ``local_workers`` processes."""
    check_dask_options(scheduler, local_workers)
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ValidationError("--scheduler", scheduler, f"cannot connect: {exc}") from None
        with client:
            yield DaskEvaluator(client)
        return
    with LocalCluster(n_workers=local_workers, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, Client(cluster) as client:
        yield DaskEvaluator(client)
