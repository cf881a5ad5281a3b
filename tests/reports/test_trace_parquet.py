"""Compressed traces (trace.parquet, issue 12) that every Parquet reader takes as they are (issue 26); `run` keeps trace.csv."""

from __future__ import annotations

import numpy as np
import pytest

import math

from pathfollow.io import TRACE_BITS, read_trace, read_trace_parquet, trace_units, write_trace_parquet


@pytest.fixture(scope="module")
def output():
    from pathfollow.experiments.case import Case, run_case
    from pathfollow.sim.config import SimConfig

    return run_case(Case(scenario="dlc-120", controller="stanley", sim=SimConfig(duration=6.0)))


def test_parquet_trace_round_trip_within_its_stated_precision(tmp_path, output):
    cols = dict(output.result.columns)
    cols["with_gaps"] = np.array([np.nan, 1.5, np.inf, -2.25e-3] * (len(cols["t"]) // 4) + [0.0] * (len(cols["t"]) % 4))
    write_trace_parquet(tmp_path / "trace.parquet", cols)
    back = read_trace_parquet(tmp_path / "trace.parquet")
    assert list(back) == list(cols)
    for name, values in cols.items():
        finite = np.isfinite(values)
        assert np.array_equal(np.isfinite(back[name]), finite), name  # non-finite -> NaN, as trace.csv's empty cells
        peak = np.max(np.abs(values[finite])) if finite.any() else 0.0
        # stated: multiples of the quantum 2**(floor(log2 peak) - TRACE_BITS), so |error| <= half of it <= 2**-15 * peak
        quantum = 2.0 ** (math.floor(math.log2(peak)) - TRACE_BITS) if peak > 0 else 0.0
        err = np.max(np.abs(back[name][finite] - values[finite]), initial=0.0)
        assert err <= 0.5 * quantum + 1e-300 and err <= 2.0**-15 * peak + 1e-300, name
    assert np.array_equal(back["t"], cols["t"])  # time stays float64, exactly


def test_parquet_trace_is_much_smaller_than_the_csv(tmp_path, output):
    from pathfollow.experiments.run_files import write_run

    write_run(tmp_path / "csv", output)
    write_run(tmp_path / "pq", output, trace_format="parquet")
    assert sorted(p.name for p in (tmp_path / "pq").iterdir()) == ["metrics.json", "trace.parquet"]
    csv, pq = (tmp_path / "csv" / "trace.csv").stat().st_size, (tmp_path / "pq" / "trace.parquet").stat().st_size
    # measured 4.3x on this 6 s one (its straight first seconds are exact zeros, short in CSV too)
    assert pq * 3 < csv, (pq, csv)
    a, b = read_trace(tmp_path / "csv"), read_trace(tmp_path / "pq")
    assert set(a) == set(b) and np.allclose(a["lateral_error"], b["lateral_error"], rtol=0, atol=5e-5 * np.max(np.abs(a["lateral_error"])))


def test_third_party_readers_get_the_same_numbers_and_the_units(tmp_path, output):
    """pandas, polars and DuckDB read trace.parquet as plain floats: the values read_trace gives (0.4.0's
    delta-coded integers read as nonsense there: DuckDB's max lateral error was 558 for 0.179 m)."""
    import duckdb
    import pandas as pd

    from pathfollow.experiments.run_files import write_run
    from pathfollow.sim.trace_buffer import TRACE_UNITS

    write_run(tmp_path / "pq", output, trace_format="parquet")
    path = tmp_path / "pq" / "trace.parquet"
    ours = read_trace(tmp_path / "pq")
    frame = pd.read_parquet(path)
    for name in ours:
        assert np.array_equal(frame[name].to_numpy(dtype=np.float64), ours[name], equal_nan=True), name
    pl = pytest.importorskip("polars")
    pframe = pl.read_parquet(path)
    assert np.array_equal(pframe["lateral_error"].to_numpy().astype(np.float64), ours["lateral_error"], equal_nan=True)
    peak = duckdb.connect().execute(f"SELECT max(abs(lateral_error)) FROM read_parquet('{path}')").fetchall()[0][0]
    assert peak == pytest.approx(np.max(np.abs(ours["lateral_error"])), rel=1e-6)
    assert peak == pytest.approx(output.metrics["max_abs_lateral_error_m"], rel=1e-4)
    units = trace_units(path)
    assert units["lateral_error"] == "m" and units["steer"] == "rad" and units["step_time_us"] == "us"
    assert {k: units[k] for k in TRACE_UNITS if k in units} == {k: v for k, v in TRACE_UNITS.items() if k in units}
    import pyarrow.parquet as pq

    assert pq.read_schema(path).field("yaw_rate").metadata[b"unit"] == b"rad/s"


def test_a_0_4_trace_parquet_is_still_read(tmp_path):
    """0.4.0 wrote integers in units of 10**exp, first differences where every value is finite."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    t = np.arange(5) * 0.01
    e = np.array([0.0, 0.0012, -0.0031, 0.1234, 0.05])
    ints_t, ints_e = np.rint(t / 1e-6).astype(np.int64), np.rint(e / 1e-5).astype(np.int64)
    table = pa.table({"t": np.diff(ints_t, prepend=0), "lateral_error": np.diff(ints_e, prepend=0)}).replace_schema_metadata(
        {"pathfollow.format": "pathfollow-fixed-point-1", "pathfollow.columns": json.dumps({"t": [-6, 1], "lateral_error": [-5, 1]})})
    pq.write_table(table, tmp_path / "old.parquet")
    back = read_trace_parquet(tmp_path / "old.parquet")
    assert np.allclose(back["t"], t, atol=1e-12) and np.allclose(back["lateral_error"], e, atol=1e-12)


def test_run_keeps_writing_trace_csv(tmp_path):
    from pathfollow.cli import main
    from pathfollow.errors import ValidationError

    assert main(["run", "--scenario", "straight", "--controller", "stanley", "--plant", "linear-single-track", "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "trace.csv").is_file() and not (tmp_path / "r" / "trace.parquet").exists()
    with pytest.raises(ValidationError, match="RUN_DIR"):
        read_trace(tmp_path)
