"""Atomic result files: write to a temporary file beside the target, then rename.

A crash or an interrupt never leaves a truncated file that looks complete.
Non-finite numbers never reach a results file: JSON gets null, CSV an empty cell.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


# mkstemp creates files 0600; results get the usual mode of new files instead
_UMASK = os.umask(0)
os.umask(_UMASK)


def _atomic_write(path: Path, write) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)  # pid: pathfollow.outputs.clean_stale
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes(path: Path, data: bytes) -> None:
    _atomic_write(path, lambda fh: fh.write(data))


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def clean_json(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, NaN/inf to None, tuples to lists."""
    if isinstance(value, dict):
        return {str(k): clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return [clean_json(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def write_json(path: Path, data: Any) -> None:
    write_text(path, json.dumps(clean_json(data), indent=2, allow_nan=False) + "\n")


def write_frame_csv(path: Path, frame, *, float_format: str = "%.10g") -> None:
    """Write a pandas DataFrame as CSV with non-finite numbers as empty cells (``%.17g``: doubles exactly)."""
    frame = frame.replace([np.inf, -np.inf], np.nan)
    text = frame.to_csv(index=False, float_format=float_format, na_rep="")
    write_text(path, text)


def write_frame_parquet(path: Path, frame) -> None:
    import io as _io

    buf = _io.BytesIO()
    frame.to_parquet(buf, index=False)
    write_bytes(path, buf.getvalue())


# ---------------------------------------------------------------------- traces
def trace_csv_lines(columns: dict[str, np.ndarray]) -> list[str]:
    """Rows of a trace chunk as CSV lines: ``%.10g``, non-finite values as empty cells (no header)."""
    isfinite = math.isfinite
    return [",".join(["%.10g" % v if isfinite(v) else "" for v in row]) for row in zip(*(np.asarray(c).tolist() for c in columns.values()))]


class TraceWriter:
    """Appends trace chunks (dicts of equal-length column arrays, same names each time) to a CSV file.

    The one way traces reach disk: :func:`write_trace` for a whole in-memory trace, the
    simulator's streaming sink for long runs. The file is written where it is asked to be
    (a run's staging directory, :class:`pathfollow.outputs.RunStaging`); ``close`` flushes and fsyncs.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "w", encoding="utf-8", newline="")
        self._header: tuple[str, ...] | None = None
        self.rows = 0

    def write(self, columns: dict[str, np.ndarray]) -> None:
        names = tuple(columns)
        if self._header is None:
            self._header = names
            self._fh.write(",".join(names) + "\n")
        elif names != self._header:
            raise ValueError(f"trace chunk columns {names} differ from the header {self._header}")
        lines = trace_csv_lines(columns)
        if lines:
            self._fh.write("\n".join(lines) + "\n")
        self.rows += len(lines)

    def close(self) -> None:
        if self._fh.closed:
            return
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        os.chmod(self.path, 0o666 & ~_UMASK)

    def abort(self) -> None:
        self._fh.close()


def write_trace(path: Path, columns: dict[str, np.ndarray], *, chunk_rows: int = 65536) -> None:
    """A whole trace to ``path`` (CSV) in chunks, atomically (temporary file beside, then rename)."""
    path = Path(path)
    n = len(next(iter(columns.values()))) if columns else 0

    def write(fh) -> None:
        fh.write((",".join(columns) + "\n").encode("utf-8"))
        for start in range(0, n, chunk_rows):
            lines = trace_csv_lines({k: v[start:start + chunk_rows] for k, v in columns.items()})
            fh.write(("\n".join(lines) + "\n").encode("utf-8"))

    _atomic_write(path, write)
