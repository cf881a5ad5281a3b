"""Reductions for checking executors (a process pool, a Dask cluster): importable by their workers.

Each takes a finished run's output, as ``run_cases(..., reduce=...)`` passes it, in the worker.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def built(output) -> dict[str, Any]:
    """Which process ran the case, what it holds compiled, and where the MPC solver came from."""
    from pathfollow.experiments.executor_base import worker_stats

    stats = worker_stats()
    stats["solver_source"] = output.metrics.get("controller_stats", {}).get("solver_source", "")
    stats["status"] = output.metrics["status"]
    return stats


def die_on(output, label: str, marker: str | None = None) -> dict[str, Any]:
    """Kill the worker (as an out-of-memory kill would) when the case is ``label``; with ``marker``
    (a file path) only the first time, so the retry succeeds."""
    if output.case.label == label:
        if marker is None or not Path(marker).exists():
            if marker is not None:
                Path(marker).write_text("died once")
            os._exit(9)
    return {"status": output.metrics["status"], "iwpei": output.metrics.get("iwpei")}


class _Unpicklable(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.handle = lambda: None  # a lambda does not pickle


def raise_unpicklable(output) -> dict[str, Any]:
    raise _Unpicklable(f"cannot travel ({output.case.label})")
