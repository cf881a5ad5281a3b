"""Trace storage: trace.csv against the compressed trace.parquet of `reproduce` (issue 11 item 12).

Prints, for one full handling-course run (139 s, 13 900 samples), the size of its trace
as CSV, as a plain float64 Parquet (zstd) and as pathfollow's trace.parquet, the write
and read times, and the largest error relative to each column's peak. Given a
`pathfollow reproduce` output directory, it also prints how that directory's bytes
divide between traces, figures, report.html and the rest, and what the traces would
take as CSV (from the measured per-sample sizes).

Run: python benchmarks/bench_trace_size.py [results/reproduce]
"""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pathfollow.experiments.case import Case, run_case
from pathfollow.io import read_trace_parquet, trace_parquet_bytes, write_trace_parquet


def one_trace() -> float:
    """Prints the figures of one handling trace; returns its CSV bytes per sample."""
    out = run_case(Case(scenario="handling", controller="stanley"))
    cols = out.result.columns
    csv = len(out.result.to_csv_text().encode())
    buf = io.BytesIO()
    out.result.to_frame().to_parquet(buf, compression="zstd", index=False)
    t0 = time.perf_counter()
    packed = trace_parquet_bytes(cols)
    t_write = time.perf_counter() - t0
    path = Path("/tmp/bench_trace.parquet")
    write_trace_parquet(path, cols)
    t0 = time.perf_counter()
    back = read_trace_parquet(path)
    t_read = time.perf_counter() - t0
    err = max(float(np.max(np.abs(back[k] - cols[k]))) / (float(np.max(np.abs(cols[k]))) or 1.0) for k in cols)
    n = len(cols["t"])
    print(f"handling, stanley: {n} samples x {len(cols)} columns")
    print(f"  trace.csv                {csv / 1e6:7.3f} MB  ({csv / n:5.1f} B/sample)")
    print(f"  float64 Parquet (zstd)   {len(buf.getvalue()) / 1e6:7.3f} MB  (lossless)")
    print(f"  trace.parquet            {len(packed) / 1e6:7.3f} MB  ({len(packed) / n:5.1f} B/sample, {csv / len(packed):.1f}x smaller than CSV)")
    print(f"  write {1e3 * t_write:.1f} ms, read {1e3 * t_read:.1f} ms, largest error {err:.2e} of a column's peak")
    return csv / n


def directory(root: Path, csv_bytes_per_sample: float) -> None:
    parts = {"traces (trace.parquet)": 0, "traces (trace.csv)": 0, "figures (png)": 0, "report.html": 0, "other": 0}
    samples = 0
    for f in root.rglob("*"):
        if not f.is_file():
            continue
        size = f.stat().st_size
        key = {"trace.parquet": "traces (trace.parquet)", "trace.csv": "traces (trace.csv)", "report.html": "report.html"}.get(f.name)
        key = key or ("figures (png)" if f.suffix == ".png" else "other")
        parts[key] += size
        if f.name == "trace.parquet":
            samples += pq.ParquetFile(f).metadata.num_rows
    total = sum(parts.values())
    print(f"{root}: {total / 1e6:.1f} MB")
    for k, v in parts.items():
        print(f"  {k:<24} {v / 1e6:7.2f} MB")
    if samples:
        print(f"  {samples} trace samples; as trace.csv ({csv_bytes_per_sample:.0f} B/sample, measured above) ~{samples * csv_bytes_per_sample / 1e6:.0f} MB")


if __name__ == "__main__":
    per_sample = one_trace()
    if len(sys.argv) > 1:
        directory(Path(sys.argv[1]), per_sample)
