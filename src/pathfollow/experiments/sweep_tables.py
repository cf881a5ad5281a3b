"""A sweep's tidy tables, from its committed records.

``DIR/results.parquet``: one row per case and metric, columns ``case_id`` (the case's key),
one per axis, ``metric``, ``value`` (float), ``status``, then ``controller``, ``case`` (the label),
``error`` (null when there is none), ``wall_s``, ``verdict`` (``pass``/``fail``) and ``verdict_reason``; the file's
metadata ``pathfollow.units`` maps each metric to its unit.
``DIR/results.csv``: ``case, key, metric, value`` (status, verdict and its reason as rows too).
Written with pyarrow and the csv module, not pandas: a sweep's process need not load pandas
(a third of a second) for them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

from pathfollow.experiments.case import Case
from pathfollow.metrics.registry import METRICS, view
from pathfollow.metrics.verdict import VERDICTS, recorded

SCALAR_METRICS = view("sweep")  # the metrics of the tables, declared in metrics/registry.py
FIXED_COLUMNS = ("case_id", "metric", "value", "status", "controller", "case", "error", "wall_s", "verdict", "verdict_reason")
# units of the figures beside the registry's metrics (stability cells, certify cells)
EXTRA_UNITS = {"settle_time_s": "s", "peak_abs_lateral_error_m": "m", "final_abs_lateral_error_m": "m", "steer_tv_rad": "rad",
               "hold_steer_tv_per_s": "rad/s", "steer_chatter": "-"}
VERDICT_ROWS = ("verdict", "verdict_reason")  # per-case text, also rows of results.csv (after the metrics: the rows before keep their places)


def _float(value: Any) -> float:
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _column(values: list[Any]) -> list[Any]:
    """An axis column of one type (Parquet needs it): mixed values become text."""
    kinds = {type(v) for v in values if v is not None}
    if kinds <= {int, float} or len(kinds) <= 1 and not (kinds & {list, tuple, dict}):
        return values
    return [None if v is None else (json.dumps(v) if isinstance(v, (list, tuple, dict)) else str(v)) for v in values]


def write_tables(out_dir: Path, cases: Sequence[Case], values: Sequence[dict[str, Any]] | None, extra_metrics: Sequence[str] = (), *,
                 records: dict[str, dict[str, Any]], keys: Sequence[str], csv: bool = True):
    """``results.csv`` and ``results.parquet`` from the records of ``cases`` by key (cases without one
    are left out); returns the CSV rows and the table (a pyarrow Table).

    Built per case, not per row: each column that holds one value per case is made once from the
    cases' values and its buffers repeated per metric, the value column from one flat list.
    The tables are written after the last case, while every worker is idle: a per-row build cost
    0.19 s for 1,000 cases of 20 metrics."""
    import pyarrow as pa

    metrics = tuple(SCALAR_METRICS) + tuple(m for m in extra_metrics if m not in SCALAR_METRICS)
    values = values or []
    axis_names = list(values[0]) if values else []
    names = ["case_id", *axis_names, "metric", "value", "status", *(c for c in FIXED_COLUMNS[4:] if c not in axis_names)]
    present = [k for k in range(len(cases)) if records.get(keys[k]) is not None]
    recs = [_judged(records[keys[k]]) for k in present]
    n, m = len(recs), len(metrics)
    # one value per case; a fixed column wins over an axis of the same name (as a row dict {**axes, **fixed} did)
    per_case: dict[str, list[Any]] = {
        "case_id": [r["key"] for r in recs], "status": [r["status"] for r in recs], "verdict": [r["verdict"] for r in recs],
        "verdict_reason": [r["verdict_reason"] for r in recs], "controller": [cases[k].controller for k in present],
        "case": [r["label"] for r in recs], "error": [r.get("error") or None for r in recs], "wall_s": [float(r.get("wall_s", math.nan)) for r in recs]}
    for name in axis_names:
        if name not in per_case and name not in ("metric", "value"):
            per_case[name] = _column([values[k].get(name) for k in present])
    arrays = []
    for name in names:
        if name == "metric":
            arrays.append(_arrow_column(list(metrics) * n))
        elif name == "value":
            arrays.append(_arrow_column([_float(r.get(metric)) for r in recs for metric in metrics], float_column=True))
        else:
            arrays.append(_arrow_column(per_case[name], float_column=name == "wall_s", repeat=m))
    # each metric's unit (the registry's; "-" for a figure it does not declare, e.g. a stability cell's settle_time_s is "s")
    units = {name: (METRICS[name].unit if name in METRICS else EXTRA_UNITS.get(name, "-")) for name in metrics}
    table = pa.Table.from_arrays(arrays, names=names).replace_schema_metadata({"pathfollow.units": json.dumps(units)})
    _write_parquet(Path(out_dir) / "results.parquet", table)
    rows = [{"case": rec["label"], "key": rec["key"], "metric": metric, "value": rec[metric]}
            for rec in recs for metric in ("status",) + metrics + VERDICT_ROWS if metric in rec]
    if csv:
        _write_rows_csv(Path(out_dir) / "results.csv", rows)
    return rows, table


def _judged(record: dict[str, Any]) -> dict[str, Any]:
    """The record with its verdict: as the worker judged it (a recovery cell judges settling too), or judged
    now from its status and metrics (a record committed before verdicts existed, an error record)."""
    if record.get("verdict") in VERDICTS:
        return record
    verdict, reason = recorded(record)
    return {**record, "verdict": verdict, "verdict_reason": reason}


def _arrow_column(values: list[Any], *, float_column: bool = False, repeat: int = 1):
    """A pyarrow array of ``values``, each repeated ``repeat`` times in place, typed as pandas typed
    a DataFrame column of them (float64 with NaN as null, int64, bool, else large_string; None as
    null), built from buffers: ``pa.array`` imports pandas, a third of a second a sweep need not
    spend (and ``take`` pyarrow.compute, a tenth)."""
    import numpy as np
    import pyarrow as pa

    n = len(values)
    valid = np.fromiter((v is not None and v == v for v in values), dtype=bool, count=n)
    kinds = {type(v) for v in values if v is not None}
    size, nulls = n * repeat, int(n - valid.sum()) * repeat
    mask = None if valid.all() else pa.py_buffer(np.packbits(np.repeat(valid, repeat), bitorder="little"))
    if float_column or (kinds <= {int, float} and kinds and (float in kinds or nulls)):
        data = np.fromiter((float(v) if ok else 0.0 for v, ok in zip(values, valid)), dtype=np.float64, count=n)
        return pa.Array.from_buffers(pa.float64(), size, [mask, pa.py_buffer(np.repeat(data, repeat))], null_count=nulls)
    if kinds == {int}:
        data = np.fromiter((v if ok else 0 for v, ok in zip(values, valid)), dtype=np.int64, count=n)
        return pa.Array.from_buffers(pa.int64(), size, [mask, pa.py_buffer(np.repeat(data, repeat))], null_count=nulls)
    if kinds == {bool}:
        bits = np.packbits(np.repeat(np.fromiter((bool(v) for v in values), dtype=bool, count=n), repeat), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), size, [mask, pa.py_buffer(bits)], null_count=nulls)
    encoded = [str(v).encode("utf-8") if ok else b"" for v, ok in zip(values, valid)]
    offsets = np.zeros(size + 1, dtype=np.int64)
    np.cumsum(np.repeat(np.fromiter((len(b) for b in encoded), dtype=np.int64, count=n), repeat), out=offsets[1:])
    blob = b"".join(b * repeat for b in encoded)
    return pa.Array.from_buffers(pa.large_string(), size, [mask, pa.py_buffer(offsets), pa.py_buffer(blob)], null_count=nulls)


def _write_parquet(path: Path, table) -> None:
    import io as _io

    import pyarrow.parquet as pq

    from pathfollow.io import write_bytes

    buf = _io.BytesIO()
    pq.write_table(table, buf)
    # no fsync: the tables are rebuilt from the committed cases by a re-run (as _commit, per case)
    write_bytes(path, buf.getvalue(), durable=False)


def _csv_cell(value: Any) -> Any:
    """A results.csv cell as pandas wrote it: None and non-finite numbers empty, floats by repr."""
    if value is None:
        return ""
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    return value


_CSV_SPECIAL = frozenset(',"\r\n')  # characters that make the csv module quote a field (or may, by version)


def _write_rows_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """The rows as the csv module writes them (minimal quoting, floats by repr), most cells formatted
    here: each case's quoted "label,key," prefix once for all its rows, plain floats, integers and
    texts without a special character directly; anything else through the csv module itself."""
    import csv as _csv
    import io as _io

    from pathfollow.io import write_text

    buf = _io.StringIO()
    writer = _csv.writer(buf, lineterminator="\n")

    def cells(*values: Any) -> str:  # what the csv module writes for these fields, without the newline
        writer.writerow(values)
        text = buf.getvalue()[:-1]
        buf.seek(0)
        buf.truncate()
        return text

    lines = ["case,key,metric,value\n"]
    prefixes: dict[tuple[Any, Any], str] = {}
    names: dict[Any, str] = {}
    for r in rows:
        head = (r["case"], r["key"])
        prefix = prefixes.get(head)
        if prefix is None:
            prefix = prefixes[head] = cells(*head) + ","
        name = names.get(r["metric"])
        if name is None:
            name = names[r["metric"]] = cells(r["metric"], "")  # "metric," (a lone empty field would be quoted)
        value = _csv_cell(r["value"])
        kind = type(value)
        if kind is float:
            text = repr(value)
        elif kind is int or kind is bool:
            text = str(value)
        elif kind is str and not (_CSV_SPECIAL & set(value)):
            text = value
        else:
            text = cells("", value)[1:]  # ",value" as the module writes a second field
        lines.append(f"{prefix}{name}{text}\n")
    write_text(path, "".join(lines), durable=False)


def wide_table(rows: list[dict[str, Any]], axes: Sequence[str]):
    """``results.csv``'s long rows (in the plan's order, each case's rows together) as one row per case:
    case, key, the axis values (read back from each case's label), then a column per metric (``pf.sweep``'s table)."""
    import pandas as pd

    tidy = pd.DataFrame(rows)
    wide = tidy.pivot_table(index=["case", "key"], columns="metric", values="value", aggfunc="first", sort=False).reset_index()
    for name in dict.fromkeys(tidy["metric"]):  # a metric None for every case (verdict_reason when all pass) stays a column
        if name not in wide.columns:
            wide[name] = None
    wide.columns.name = None
    for name in axes:
        wide.insert(2, name, [_axis_value(label, name) for label in wide["case"]])
    return wide


def _axis_value(label: str, dotted: str) -> Any:
    for part in label.split(","):
        name, _, value = part.partition("=")
        if name == dotted:
            try:
                return float(value)
            except ValueError:
                return value
    return None
