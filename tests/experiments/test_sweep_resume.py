"""Issue 29 item 2: a resume trusts no case file that merely parses.

Each record found on resume must carry its own key (the file's name), a config that hashes to
that key, every required field with its type and numeric (or None) metrics; what does not verify
runs again, with one warning naming the files."""

from __future__ import annotations

import json
import warnings

import pytest

from pathfollow.experiments.case import Case
from pathfollow.experiments.sweep import execute_sweep, sweep_cases
from pathfollow.sim.config import SimConfig


def _cases():
    base = Case(scenario="straight", scenario_params={"speed_kmh": 60.0}, controller="stanley", plant="linear-single-track", observer=None,
                sim=SimConfig(initial_offset=0.3))
    return sweep_cases(base, {"controller.k": [2.0, 5.0, 9.0]})


def _tamper(path, how, other):
    record = json.loads(path.read_text())
    if how == "another case's record":
        path.write_text(other.read_text())
        return
    if how == "status alone":
        record = {"status": "completed"}
    elif how == "NaN metric":
        record["iwpei"] = float("nan")
    elif how == "string metric":
        record["max_abs_lateral_error_m"] = "0.01"
    elif how == "config of another case":
        record["config"] = json.loads(other.read_text())["config"]
    elif how == "status not a string":
        record["status"] = 1
    path.write_text(json.dumps(record))  # allow_nan: NaN is written as the bare token NaN


@pytest.mark.parametrize("how", ["another case's record", "status alone", "NaN metric", "string metric", "config of another case",
                                 "status not a string"])
def test_a_record_that_does_not_verify_runs_again_and_is_named(tmp_path, how):
    cases = _cases()
    first = execute_sweep(tmp_path, cases)
    assert first.computed == 3
    before = first.table.drop_duplicates("case_id").set_index("case")["status"].to_dict()
    victim, other = (tmp_path / "cases" / f"{cases[i].key()}.json" for i in (0, 2))
    _tamper(victim, how, other)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = execute_sweep(tmp_path, cases)
    named = [str(w.message) for w in caught if victim.name in str(w.message)]
    assert len(named) == 1 and "run again" in named[0], [str(w.message) for w in caught]
    assert again.computed == 1 and again.skipped == 2  # only the tampered case
    per_case = again.table.drop_duplicates("case_id")
    assert sorted(per_case["case"]) == sorted(c.label for c in cases)  # none gone, none twice
    assert per_case.set_index("case")["status"].to_dict() == before
    rewritten = json.loads(victim.read_text())
    assert rewritten["key"] == cases[0].key() and rewritten["config"]["gains"] == {"k": 2.0}


def test_records_of_a_finished_sweep_verify(tmp_path):
    """The verification accepts what the sweep itself writes (a second run computes nothing, warns nothing)."""
    cases = _cases()
    execute_sweep(tmp_path, cases)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = execute_sweep(tmp_path, cases)
    assert again.computed == 0 and again.skipped == 3
