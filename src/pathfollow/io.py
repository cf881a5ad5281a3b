"""Atomic result files: write to a temporary file beside the target, then rename; and the
checks of the files and folders the package reads (:func:`check_input_file`, :func:`check_input_dir`).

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


def _atomic_write(path: Path, write, durable: bool = True) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)  # pid: pathfollow.outputs.clean_stale
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            if durable:  # (derived files rebuilt on a re-run, e.g. a sweep's tables, skip it: fsync can cost more than the write)
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_bytes(path: Path, data: bytes, *, durable: bool = True) -> None:
    _atomic_write(path, lambda fh: fh.write(data), durable)


def write_text(path: Path, text: str, *, durable: bool = True) -> None:
    write_bytes(path, text.encode("utf-8"), durable=durable)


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


def write_frame_csv(path: Path, frame, *, float_format: str = "%.10g", durable: bool = True) -> None:
    """Write a pandas DataFrame as CSV with non-finite numbers as empty cells (``%.17g``: doubles exactly)."""
    frame = frame.replace([np.inf, -np.inf], np.nan)
    text = frame.to_csv(index=False, float_format=float_format, na_rep="")
    write_text(path, text, durable=durable)


def write_frame_parquet(path: Path, frame, *, durable: bool = True) -> None:
    import io as _io

    buf = _io.BytesIO()
    frame.to_parquet(buf, index=False)
    write_bytes(path, buf.getvalue(), durable=durable)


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


# ---------------------------------------------------------------- compressed traces
# trace.parquet (format "pathfollow-float-2"): plain floating-point columns any Parquet reader
# takes as they are (pandas, polars, DuckDB, Arrow): ``t`` in float64, every other column in
# float32 with its low mantissa bits cleared (values rounded to a multiple of the binary quantum
# 2**(floor(log2(peak |value|)) - TRACE_BITS), an absolute error of at most 2**-15 = 3.1e-5 of
# the column's peak: lateral error peaking at 0.2 m, 6 um; steer at 20 deg, 0.0006 deg), which
# BYTE_STREAM_SPLIT and zstd then pack tightly; NaN and inf stay as they are. Each column's unit
# is in its field metadata (``unit``) and in the file's ``pathfollow.units`` (JSON). A full
# reproduce's traces: 28.9 MB (the 0.4.0 fixed-point format's delta-coded integers, 16.2 MB, read
# as nonsense in every other reader; lossless float64: 111 MB). The fixed-point files of 0.4.0
# ("pathfollow-fixed-point-1") are still read.
TRACE_BITS = 14
TRACE_FORMAT = "pathfollow-float-2"
TRACE_FORMAT_FIXED_POINT = "pathfollow-fixed-point-1"
TRACE_FLOAT64 = ("t",)  # columns kept in float64 (time: float32 would blur 10 ms samples past a day)


def _groomed_float32(values: np.ndarray) -> np.ndarray:
    """``values`` rounded to the column's binary quantum (see above), as float32."""
    finite = np.isfinite(values)
    peak = float(np.max(np.abs(values[finite]))) if finite.any() else 0.0
    if peak == 0.0:
        return values.astype(np.float32)
    quantum = 2.0 ** (math.floor(math.log2(peak)) - TRACE_BITS)
    out = values.copy()
    out[finite] = np.rint(values[finite] / quantum) * quantum
    return out.astype(np.float32)


def trace_parquet_bytes(columns: dict[str, Any], units: dict[str, str] | None = None) -> bytes:
    """A trace (column name -> 1-D array) as compressed Parquet bytes (format above); ``units``: column -> unit."""
    import io as _io

    import pyarrow as pa
    import pyarrow.parquet as pq

    units = units or {}
    fields, arrays = [], []
    for name, col in columns.items():
        values = np.asarray(col, dtype=np.float64)
        data = values if name in TRACE_FLOAT64 else _groomed_float32(values)
        arrays.append(pa.array(data))
        fields.append(pa.field(name, arrays[-1].type, metadata={"unit": units.get(name, "-")}))
    meta = {"pathfollow.format": TRACE_FORMAT, "pathfollow.units": json.dumps({f.name: units.get(f.name, "-") for f in fields})}
    table = pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))
    buf = _io.BytesIO()
    pq.write_table(table, buf, compression="zstd", compression_level=9, use_dictionary=False, use_byte_stream_split=True)
    return buf.getvalue()


def write_trace_parquet(path: Path, columns: dict[str, Any], units: dict[str, str] | None = None) -> None:
    """Write ``trace.parquet`` atomically (see :func:`trace_parquet_bytes`)."""
    write_bytes(path, trace_parquet_bytes(columns, units))


def read_trace_parquet(path: Path) -> dict[str, np.ndarray]:
    """Columns of a ``trace.parquet`` as float64 arrays (NaN where a value was not finite)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    if meta.get(b"pathfollow.format") != TRACE_FORMAT_FIXED_POINT.encode():  # plain floats: this format, or any other tool's
        return {name: table.column(name).to_numpy(zero_copy_only=False).astype(np.float64) for name in table.column_names}
    if b"pathfollow.columns" not in meta:
        from pathfollow.errors import ValidationError

        raise ValidationError("trace.parquet", str(path), "has no column layout (written by another version?)")
    layout = json.loads(meta[b"pathfollow.columns"])  # 0.4.0: integers in units of 10**exp, first differences where finite
    out = {}
    for name in table.column_names:
        exp, differenced = (int(v) for v in layout[name])
        column = table.column(name)
        if differenced:
            ints = np.cumsum(column.to_numpy(zero_copy_only=False).astype(np.int64)).astype(np.float64)
        else:
            ints = column.to_numpy(zero_copy_only=False).astype(np.float64)  # NaN where null
        out[name] = ints * 10.0**exp if exp >= 0 else ints / 10.0 ** (-exp)
    return out


def trace_units(path: Path) -> dict[str, str]:
    """Column -> unit of a ``trace.parquet`` (empty for a file without them)."""
    import pyarrow.parquet as pq

    meta = pq.read_schema(path).metadata or {}
    raw = meta.get(b"pathfollow.units")
    return json.loads(raw) if raw else {}


def read_trace(run_dir: Path) -> dict[str, np.ndarray]:
    """A run directory's trace: ``trace.parquet`` if there is one, else ``trace.csv``; a file that is
    empty, not Parquet or not numeric is a ValidationError naming it (not the reader's own exception)."""
    from pathfollow.errors import ValidationError

    run_dir = Path(run_dir)
    if (run_dir / "trace.parquet").is_file():
        try:
            columns = read_trace_parquet(run_dir / "trace.parquet")
        except (OSError, ValueError, KeyError, TypeError) as exc:  # pyarrow's ArrowInvalid is a ValueError
            raise ValidationError(f"{run_dir}/trace.parquet", "unreadable", f"is not a pathfollow trace ({type(exc).__name__}: {exc})") from None
    elif (run_dir / "trace.csv").is_file():
        import pandas as pd

        try:
            frame = pd.read_csv(run_dir / "trace.csv")
            columns = {name: frame[name].to_numpy(dtype=np.float64) for name in frame.columns}
        except (OSError, ValueError, pd.errors.EmptyDataError, pd.errors.ParserError) as exc:
            raise ValidationError(f"{run_dir}/trace.csv", "unreadable", f"is not a pathfollow trace ({type(exc).__name__}: {exc})") from None
    else:
        raise ValidationError("RUN_DIR", str(run_dir), "has no trace.parquet or trace.csv")
    if not columns or "t" not in columns:
        raise ValidationError(f"{run_dir}/trace", sorted(columns), "has no t column: not a pathfollow trace")
    return columns


def read_run_metrics(run_dir: Path) -> dict[str, Any]:
    """A run directory's ``metrics.json`` as a dict, or a ValidationError saying what it is instead (missing,
    empty, not JSON, not an object)."""
    from pathfollow.errors import ValidationError

    path = Path(run_dir) / "metrics.json"
    if not path.is_file():
        raise ValidationError("RUN_DIR", str(run_dir), "has no metrics.json: not a finished run (pathfollow run --out DIR)")
    try:
        metrics = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ValidationError(str(path), "unreadable", f"is not JSON ({type(exc).__name__}: {exc})") from None
    if not isinstance(metrics, dict):
        raise ValidationError(str(path), type(metrics).__name__, "must hold a JSON object (a run's metrics)")
    return metrics


def check_input_file(field: str, filename) -> Path:
    """``filename`` as a readable regular file, or a ValidationError saying what it is instead
    (every input file of the package: paths, cones, specs, plans, gains, plugins, FMUs)."""
    from pathfollow.errors import ValidationError

    if not isinstance(filename, (str, os.PathLike)) or os.fspath(filename) == "":
        raise ValidationError(field, filename, "must be a file name")
    path = Path(filename)
    if "\x00" in os.fspath(filename):
        raise ValidationError(field, str(filename), "must not contain a NUL character")
    try:
        exists = path.exists()
    except OSError as exc:  # a name too long, a loop of links
        raise ValidationError(field, str(filename), f"cannot be read ({exc.strerror or exc})") from None
    if not exists:
        raise ValidationError(field, str(filename), "file does not exist")
    if path.is_dir():
        raise ValidationError(field, str(filename), "is a directory, not a file")
    if not path.is_file():
        kind = "a device" if (path.is_char_device() or path.is_block_device()) else "a pipe" if path.is_fifo() else "not a regular file"
        raise ValidationError(field, str(filename), f"is {kind}, not a regular file")
    return path


def check_input_dir(field: str, name) -> Path:
    """``name`` as an existing directory to read from, or a ValidationError saying what it is instead
    (a name too long or with a NUL byte is bad input, not an OSError)."""
    from pathfollow.errors import ValidationError

    if not isinstance(name, (str, os.PathLike)) or os.fspath(name) == "":
        raise ValidationError(field, name, "must be a directory name")
    if "\x00" in os.fspath(name):
        raise ValidationError(field, str(name), "must not contain a NUL character")
    path = Path(name)
    try:
        exists, is_dir = path.exists(), path.is_dir()
    except OSError as exc:  # a name too long, a loop of links
        raise ValidationError(field, str(name), f"cannot be read ({exc.strerror or exc})") from None
    if not exists:
        raise ValidationError(field, str(name), "does not exist")
    if not is_dir:
        raise ValidationError(field, str(name), "is not a directory")
    return path
