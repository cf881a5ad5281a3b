"""A committed case record is trusted on resume only if it verifies (issue 29 item 2).

A record read back from ``cases/<key>.json`` (or the pack) counts as done only if it is the
record of that case: its ``key`` is the file's key, its ``config`` hashes to that key
(:func:`pathfollow.experiments.case.config_key`), its status is a non-error string, and every
table metric is present and a finite number, a bool or None (what :func:`sweep_run._commit`
writes: NaN is stored as null). Anything else (another case's file copied over, a hand-written
``{"status": "completed"}``, a NaN or string metric) runs again, and one warning names the files.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Sequence

from pathfollow.experiments.case import config_key


class ResumeWarning(UserWarning):
    """Case records found on resume that do not verify: they run again."""


def _metric_ok(value: Any) -> bool:
    if value is None or isinstance(value, bool):
        return True
    return isinstance(value, (int, float)) and math.isfinite(value)


def record_problem(record: Any, key: str, required: Sequence[str], optional: Sequence[str] = ()) -> str | None:
    """Why ``record`` is not the committed result of the case ``key`` (None: it is).

    ``required``: metrics every record has (the sweep table's); ``optional``: metrics a record
    may have (``metrics_of`` figures, which some cells leave out)."""
    if not isinstance(record, dict):
        return "not a record"
    missing = [f for f in ("key", "status", "config") if f not in record]
    if missing:
        return f"no {', '.join(missing)}"
    if record["key"] != key:
        return f"key {record['key']!r} is another case's"
    status = record["status"]
    if not isinstance(status, str) or status in ("", "error"):
        return f"status {status!r} is not a result"
    config = record["config"]
    try:
        if not isinstance(config, dict) or config_key(config) != key:
            return "its config is another case's"
    except (KeyError, TypeError, AttributeError):
        return "its config is not a case's"
    for field in ("verdict", "verdict_reason"):
        if record.get(field) is not None and not isinstance(record[field], str):
            return f"{field} {record[field]!r} is not text"
    absent = [m for m in required if m not in record]
    if absent:
        return f"no {absent[0]}" + (f" (and {len(absent) - 1} more metrics)" if len(absent) > 1 else "")
    for m in (*required, *optional):
        if m in record and not _metric_ok(record[m]):
            return f"{m}={record[m]!r} is not a number"
    return None


def warn_rejected(rejected: Sequence[tuple[str, str]]) -> None:
    """One warning line naming every record that did not verify and why."""
    if rejected:
        shown = "; ".join(f"{name} ({why})" for name, why in rejected[:10])
        more = f"; and {len(rejected) - 10} more" if len(rejected) > 10 else ""
        warnings.warn(ResumeWarning(f"{len(rejected)} case record(s) do not verify and run again: {shown}{more}"), stacklevel=3)
