"""Issue 12: compressed traces (trace.parquet) for reproduce; `run` keeps trace.csv."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.io import TRACE_DIGITS, read_trace, read_trace_parquet, write_trace_parquet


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
        # stated: integers in units of 10**(floor(log10 peak) - TRACE_DIGITS), so |error| <= half a unit <= 5e-5 * peak
        assert np.max(np.abs(back[name][finite] - values[finite]), initial=0.0) <= 0.5 * 10.0 ** -TRACE_DIGITS * peak + 1e-300, name
    assert np.array_equal(back["t"], cols["t"]) or np.max(np.abs(back["t"] - cols["t"])) < 1e-12


def test_parquet_trace_is_much_smaller_than_the_csv(tmp_path, output):
    from pathfollow.experiments.run_files import write_run

    write_run(tmp_path / "csv", output)
    write_run(tmp_path / "pq", output, trace_format="parquet")
    assert sorted(p.name for p in (tmp_path / "pq").iterdir()) == ["metrics.json", "trace.parquet"]
    csv, pq = (tmp_path / "csv" / "trace.csv").stat().st_size, (tmp_path / "pq" / "trace.parquet").stat().st_size
    # measured 9x on this 6 s one (its straight first seconds are exact zeros, short in CSV too); 30x on
    # a 139 s handling trace
    assert pq * 6 < csv, (pq, csv)
    a, b = read_trace(tmp_path / "csv"), read_trace(tmp_path / "pq")
    assert set(a) == set(b) and np.allclose(a["lateral_error"], b["lateral_error"], rtol=0, atol=5e-5 * np.max(np.abs(a["lateral_error"])))


def test_run_keeps_writing_trace_csv(tmp_path):
    from pathfollow.cli import main
    from pathfollow.errors import ValidationError

    assert main(["run", "--scenario", "straight", "--controller", "stanley", "--plant", "linear-single-track", "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "trace.csv").is_file() and not (tmp_path / "r" / "trace.parquet").exists()
    with pytest.raises(ValidationError, match="RUN_DIR"):
        read_trace(tmp_path)
