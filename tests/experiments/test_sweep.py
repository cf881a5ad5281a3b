"""Sweeps by dotted name: cases are explicit, results tidy, and a re-run resumes."""

import json
import math
import pickle

import numpy as np
import pandas as pd
import pytest

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case
from pathfollow.experiments.sweep import parse_axis, run_sweep, sweep_cases
from pathfollow.sim.config import SimConfig


def test_parse_axis():
    assert parse_axis("plant.mass=1270:1670:3") == ("plant.mass", [1270.0, 1470.0, 1670.0])
    assert parse_axis("controller.k1=2,4.5") == ("controller.k1", [2.0, 4.5])
    with pytest.raises(ValidationError, match="--param"):
        parse_axis("mass=1,2")
    with pytest.raises(ValidationError, match="count"):
        parse_axis("plant.mass=1:2:0")


def test_cases_are_explicit_and_picklable():
    base = Case(scenario="dlc-120", controller="sta", plant="linear-single-track")
    cases = sweep_cases(base, {"plant.mass": [1270.0, 1670.0], "controller.k1": [2.0, 4.5], "sim.control_dt": [0.01]})
    assert len(cases) == 4
    assert {c.vehicle.mass for c in cases} == {1270.0, 1670.0}
    assert all(c.nominal_vehicle.mass == 1270.0 for c in cases)  # the controller keeps the nominal car
    assert {c.gains["k1"] for c in cases} == {2.0, 4.5}
    assert len({c.key() for c in cases}) == 4
    assert pickle.loads(pickle.dumps(cases)) == cases
    zipped = sweep_cases(base, {"plant.mass": [1270.0, 1670.0], "controller.k1": [2.0, 4.5]}, zip_axes=True)
    assert [(c.vehicle.mass, c.gains["k1"]) for c in zipped] == [(1270.0, 2.0), (1670.0, 4.5)]
    with pytest.raises(ValidationError):
        base.with_value("plant.wings", 2)


def _stanley_gain_seen(result, offset):
    """Stanley's cross-track term at t = 0 on the straight lead-in: -atan(k*e_front/(v_soft + vx)),
    e_front = the initial offset (no heading error): solved for the k the controller used."""
    term, vx = float(result["crosstrack_term"][0]), float(result["vx"][0])
    return math.tan(-term) * (1.0 + vx) / offset


def test_sweep_resumes_without_rerunning(tmp_path):
    offset = 0.5
    base = Case(scenario="dlc-120", scenario_params={"speed_kmh": 50.0}, controller="stanley", plant="linear-single-track", observer=None,
                sim=SimConfig(initial_offset=offset))
    cases = sweep_cases(base, {"controller.k": [3.0, 9.0]})
    calls, seen = [], {}

    def done(i, c, r):
        calls.append(c.label)
        seen[c.label] = r["k_seen"]

    rows = run_sweep(tmp_path, cases, on_done=done, metrics_of=lambda out: {"k_seen": _stanley_gain_seen(out.result, offset)}, extra_metrics=("k_seen",))
    assert len(calls) == 2
    # the swept gain reached the controller (not just the case's record)
    assert seen == {"controller.k=3": pytest.approx(3.0, rel=1e-9), "controller.k=9": pytest.approx(9.0, rel=1e-9)}
    for case in cases:
        rec = json.loads((tmp_path / "cases" / f"{case.key()}.json").read_text())
        assert rec["config"]["gains"] == {"k": case.gains["k"]} and rec["label"] == case.label
    table = pd.read_csv(tmp_path / "results.csv")
    assert set(table.columns) == {"case", "key", "metric", "value"}
    assert set(table["case"]) == {"controller.k=3", "controller.k=9"}
    assert len(rows) == len(table)
    # interrupted after the first case: remove one result, re-run, only that one runs again
    (tmp_path / "cases" / f"{cases[1].key()}.json").unlink()
    calls.clear()
    run_sweep(tmp_path, cases, on_done=lambda i, c, r: calls.append(c.label))
    assert calls == ["controller.k=9"]


def test_tables_keep_their_format_without_pandas_writing_them(tmp_path):
    """results.csv as pandas wrote it (None, NaN, inf empty; floats by repr; quoting) and
    results.parquet with NaN as null, read back by pandas with the types it had."""
    import math

    import pandas as pd

    from pathfollow.experiments.case import Case, run_record
    from pathfollow.experiments.sweep import sweep_points
    from pathfollow.experiments.sweep_tables import SCALAR_METRICS, write_tables

    points = list(sweep_points(Case(scenario="dlc-120", controller="sta-rate"), {"plant.mass": [1270, 1470.5], "plant.tire": ["A", "B"]}))
    cases, values = [p.case for p in points], [p.values for p in points]
    keys = [c.key() for c in cases]
    samples = [None, math.nan, 1e20, 0.123456789012345, 3, math.inf]
    records = {}
    for i, (k, c) in enumerate(zip(keys, cases)):
        rec = {"label": c.label, "key": k, "wall_s": 0.5, **run_record(c), "status": "completed"}
        rec.update({m: samples[(i + j) % len(samples)] for j, m in enumerate(SCALAR_METRICS)})
        records[k] = rec
    rows, table = write_tables(tmp_path, cases, values, records=records, keys=keys)
    lines = (tmp_path / "results.csv").read_text().splitlines()
    label = '"' + cases[0].label.replace('"', '""') + '"'  # the sweep's label (axis values) holds a comma: quoted
    assert "," in cases[0].label and lines[0] == "case,key,metric,value" and lines[1] == f"{label},{keys[0]},status,completed"
    first = SCALAR_METRICS[:4]
    assert lines[2:6] == [f"{label},{keys[0]},{first[0]},", f"{label},{keys[0]},{first[1]},", f"{label},{keys[0]},{first[2]},1e+20",
                          f"{label},{keys[0]},{first[3]},0.123456789012345"]
    frame = pd.read_parquet(tmp_path / "results.parquet")
    assert list(frame.columns) == ["case_id", "plant.mass", "plant.tire", "metric", "value", "status", "controller", "case", "error", "wall_s",
                                   "verdict", "verdict_reason"]
    assert frame["value"].dtype == "float64" and frame["plant.mass"].dtype == "float64"
    assert frame["value"].isna().sum() == sum(1 for r in records.values() for m in SCALAR_METRICS if r[m] is None or math.isnan(r[m]))
    assert np.isinf(frame["value"]).sum() == sum(1 for r in records.values() for m in SCALAR_METRICS if r[m] == math.inf)  # kept in Parquet
    assert table.num_rows == len(frame) == len(cases) * len(SCALAR_METRICS)


def test_tables_equal_a_row_by_row_build(tmp_path):
    """write_tables builds per case (columns repeated by index, csv cells formatted by hand): its
    results.csv equals the csv module writing each row, and its results.parquet a pandas frame of
    one dict per row, with odd values (quotes, commas, newlines, bools, lists, inf, None), a
    missing record, an axis named like a fixed column and an axis of mixed types."""
    import csv
    import io

    from pathfollow.experiments.case import Case, run_record
    from pathfollow.experiments.sweep import sweep_points
    from pathfollow.experiments.sweep_tables import SCALAR_METRICS, write_tables

    points = list(sweep_points(Case(scenario="dlc-120", controller="stanley"), {"plant.mass": [1270, 1470.5, 1670], "plant.tire": ["A", "B"]}))
    cases = [p.case for p in points]
    values = [{**p.values, "controller": "axis", "mixed": i if i % 2 else "a", "listed": [i, 2] if i % 3 else None} for i, p in enumerate(points)]
    keys = [c.key() for c in cases]
    odd = ["a,b", 'q"x', "l\nm", "r\rs", "", True, 7, -3, 1.5e-300, math.inf, -math.nan, None, [1, 2], {"a": 1}, " sp "]
    labels = ["lab,el", 'la"b', "x\ny", "plain"]
    records = {}
    for i, (k, c) in enumerate(zip(keys, cases)):
        if i == 2:
            continue  # a case without a record is left out of both tables
        rec = {"label": labels[i % 4], "key": k, "wall_s": 0.25 * i, **run_record(c), "status": "completed" if i % 2 else 'odd,"one"'}
        rec.update({m: odd[(i + j) % len(odd)] for j, m in enumerate(SCALAR_METRICS)})
        records[k] = rec
    rows, table = write_tables(tmp_path, cases, values, records=records, keys=keys)
    from pathfollow.metrics.verdict import judge

    kept = [(c, v, {**records[k], **dict(zip(("verdict", "verdict_reason"), judge(records[k])))}) for c, v, k in zip(cases, values, keys) if k in records]
    expected_rows = [{"case": r["label"], "key": r["key"], "metric": m, "value": r[m]} for _, _, r in kept
                     for m in ("status", *SCALAR_METRICS, "verdict", "verdict_reason")]
    assert rows == expected_rows or [repr(r) for r in rows] == [repr(r) for r in expected_rows]  # NaN != NaN
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["case", "key", "metric", "value"])
    for r in expected_rows:
        v = r["value"]
        writer.writerow([r["case"], r["key"], r["metric"], "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v])
    assert (tmp_path / "results.csv").read_bytes().decode() == buf.getvalue()

    def number(v):
        try:
            return math.nan if v is None else float(v)
        except (TypeError, ValueError):
            return math.nan

    mixed = [json.dumps(v["listed"]) if v["listed"] is not None else None for _, v, _ in kept]
    frame = pd.DataFrame([{"case_id": r["key"], "plant.mass": float(v["plant.mass"]), "plant.tire": v["plant.tire"], "controller": c.controller,
                           "mixed": str(v["mixed"]), "listed": lst, "metric": m, "value": number(r[m]), "status": r["status"], "case": r["label"],
                           "error": None, "wall_s": r["wall_s"], "verdict": r["verdict"], "verdict_reason": r["verdict_reason"]}
                          for (c, v, r), lst in zip(kept, mixed) for m in SCALAR_METRICS])
    got = pd.read_parquet(tmp_path / "results.parquet")
    assert list(got.columns) == ["case_id", "plant.mass", "plant.tire", "controller", "mixed", "listed", "metric", "value", "status", "case", "error", "wall_s",
                                 "verdict", "verdict_reason"]
    same = [c for c in got.columns if c != "error"]  # error: null in both (None here, NaN as pandas reads a null string)
    pd.testing.assert_frame_equal(got[same], frame[same], check_dtype=False)
    assert got["value"].dtype == "float64" and got["wall_s"].dtype == "float64" and (got["controller"] == "stanley").all()
    assert got["error"].isna().all()  # null when there is none, not ""
    import pyarrow.parquet as pq

    from pathfollow.metrics.registry import metric

    units = json.loads(pq.read_schema(tmp_path / "results.parquet").metadata[b"pathfollow.units"])
    assert set(units) == set(SCALAR_METRICS) and units["max_abs_lateral_error_m"] == metric("max_abs_lateral_error_m").unit == "m"
    assert units["iwpei_pct"] == "%"
