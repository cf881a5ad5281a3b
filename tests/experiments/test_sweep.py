"""Sweeps by dotted name: cases are explicit, results tidy, and a re-run resumes."""

import json
import math
import pickle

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
