"""The fault matrix in CI: every registered controller x every fault on dlc-120.

The full matrix (9 controllers x 12 columns, the whole scenario, no shortened
duration) is one module-scoped run shared by the checks below; it is marked
slow (about 2 min on two free cores: the MPC controllers take 1-25 ms a step).
Checks: no cell crashes (every cell ends with a status), every fault changes
the run of at least one controller against the ``none`` baseline (a fault that
does nothing is a defect), and nothing non-finite reaches metrics.json.

The fast tests check the API and the markdown writer on a tiny matrix.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pathfollow.controllers.registry import controller_names
from pathfollow.experiments.case import Case, RunOutput
from pathfollow.experiments.run_files import write_run
from pathfollow.experiments.fault_matrix import BASELINE, default_faults, fault_matrix, fault_matrix_markdown, write_fault_matrix_markdown
from pathfollow.sim.config import SimConfig
from pathfollow.sim.faults import FAULTS
from pathfollow.sim.simulator import TRACE_COLUMNS, STATUSES

ROW_KEYS = {"controller", "fault", "status", "iwpei", "max_abs_lateral_error_m", "crashed", "error"}


def _reject_constant(token):
    raise ValueError(f"non-finite JSON token {token!r}")


def strict_json(text: str):
    return json.loads(text, parse_constant=_reject_constant)


def _finite_everywhere(value, where="metrics"):
    if isinstance(value, dict):
        for k, v in value.items():
            _finite_everywhere(v, f"{where}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite_everywhere(v, f"{where}[{i}]")
    elif isinstance(value, float):
        assert math.isfinite(value), where


def _trace_key(output: RunOutput):
    cols = output.result.columns
    return tuple(np.asarray(cols[c]).tobytes() for c in TRACE_COLUMNS if c != "step_time_us")


# ------------------------------------------------------------------ fast tests
def test_default_columns_are_the_baseline_and_every_fault():
    assert default_faults() == [BASELINE, *FAULTS]


def test_small_matrix_rows_and_markdown(tmp_path, monkeypatch):
    import pathfollow.experiments.executor_base as executor
    from pathfollow.errors import ValidationError

    # a fault that cannot apply to the car is refused before any run starts
    with pytest.raises(ValidationError, match="mass-step.delta_kg"):
        fault_matrix(["stanley"], ["mass-step:delta_kg=-5000"], "dlc-120", workers=1)
    # a run that raises inside the batch is reported as a crash, not propagated
    real = executor.run_case

    def flaky(case):
        if case.faults and case.faults[0].startswith("dropout"):
            raise RuntimeError("boom")
        return real(case)

    monkeypatch.setattr(executor, "run_case", flaky)
    # (off the path at the start: on the straight first second of dlc-120 a car that starts on the
    # path stays exactly on it, and IWPEI's normalisers are then zero: undefined)
    base = Case(sim=SimConfig(duration=1.0, initial_offset=0.3))
    outputs = []
    seen = []
    rows = fault_matrix(["pure-pursuit", "stanley"], ["none", "delay", "dropout"], "dlc-120", workers=1,
                        on_done=lambda i, c, r: seen.append(i), base=base, outputs=outputs)
    assert sorted(seen) == list(range(6))
    assert len(rows) == len(outputs) == 6
    assert [(r["controller"], r["fault"]) for r in rows][:3] == [("pure-pursuit", "none"), ("pure-pursuit", "delay"), ("pure-pursuit", "dropout")]
    for r in rows:
        assert ROW_KEYS <= set(r)
    ok = [r for r in rows if r["fault"] != "dropout"]
    assert all(r["status"] in STATUSES and not r["crashed"] and r["error"] is None for r in ok)
    assert all(isinstance(r["iwpei"], float) for r in ok)
    bad = [r for r in rows if r["fault"] == "dropout"]
    assert all(r["crashed"] and r["status"] is None and "boom" in r["error"] for r in bad)

    out = write_fault_matrix_markdown(rows, tmp_path / "docs" / "m.md")
    text = out.read_text()
    assert "python -m pathfollow.experiments.fault_matrix" in text and "dlc-120" in text and "pathfollow 0." in text
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    assert lines[0] == "| controller | none | delay | dropout |"
    assert len(lines) == 2 + 2  # header, rule, two controllers
    assert all(ln.count("|") == 5 for ln in lines)
    assert "**CRASH**" in lines[2] and "Crashes:" in text
    r0 = rows[0]
    assert r0["status"] == "completed" and r0["verdict"] == "pass"  # the cell shows the verdict, and the fixed-normaliser IWPEI of a pass
    assert f"pass / {r0['iwpei_pct']:.1f} %" in lines[2]
    assert r0["iwpei_shared_pct"] == pytest.approx(100 * r0["iwpei"])
    assert not list(tmp_path.rglob("*.tmp"))


def test_markdown_without_iwpei_and_bad_names():
    rows = [{"controller": "x", "fault": "none", "status": "diverged", "iwpei": None, "max_abs_lateral_error_m": None, "crashed": False, "error": None},
            {"controller": "y", "fault": "none", "status": "completed", "verdict": "pass", "iwpei_pct": None, "crashed": False, "error": None},
            {"controller": "z", "fault": "none", "status": "completed", "oscillation": True, "crashed": False, "error": None}]
    text = fault_matrix_markdown(rows, date="today")
    assert "| x | fail (diverged) |" in text and "| y | pass / - |" in text and "| z | fail (oscillation) |" in text
    from pathfollow.errors import ValidationError

    with pytest.raises(ValidationError):
        fault_matrix(["pure-pursuit"], ["bogus"], workers=1)
    with pytest.raises(ValidationError):
        fault_matrix(["no-such-controller"], ["none"], workers=1)


# ------------------------------------------------------------------ the matrix
@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    outputs: list = []
    rows = fault_matrix(None, None, "dlc-120", workers=2, outputs=outputs)
    root = tmp_path_factory.mktemp("fault-matrix")
    for row, out in zip(rows, outputs):
        if isinstance(out, RunOutput):
            write_run(root / f"{row['controller']}__{row['fault']}", out)
    return rows, outputs, root


@pytest.mark.slow
def test_every_cell_ends_with_a_status_and_none_crashes(matrix):
    rows, outputs, _ = matrix
    names, faults = controller_names(), default_faults()
    assert [(r["controller"], r["fault"]) for r in rows] == [(c, f) for c in names for f in faults]
    crashes = [f"{r['controller']} x {r['fault']}: {r['error']}" for r in rows if r["crashed"]]
    assert not crashes, "\n".join(crashes)
    for r, out in zip(rows, outputs):
        assert isinstance(out, RunOutput)
        assert r["status"] in STATUSES, r
        assert out.result.n_samples > 0


@pytest.mark.slow
def test_every_fault_changes_something_for_some_controller(matrix):
    rows, outputs, _ = matrix
    by = {(r["controller"], r["fault"]): o for r, o in zip(rows, outputs)}
    idle = []
    for fault in FAULTS:
        changed = [c for c in controller_names() if _trace_key(by[(c, fault)]) != _trace_key(by[(c, BASELINE)])]
        if not changed:
            idle.append(fault)
    assert not idle, f"faults that changed no run on dlc-120: {idle}"


@pytest.mark.slow
def test_runtime_faults_report_their_fallbacks_or_nothing(matrix):
    rows, outputs, _ = matrix
    # dual-track supports every fault natively: the switching faults log exactly their switch, the rest nothing
    for r, out in zip(rows, outputs):
        check_fault_log(r["fault"], out.result, "dual-track")


def check_fault_log(fault: str, result, plant: str) -> None:
    """The fault log is exactly what the fault's default parameters and the run's course imply."""
    import re

    from pathfollow.models.registry import get_model
    from pathfollow.sim.faults import MassStepParams, MuStepParams, SplitMuParams

    log = list(result.fault_log)
    t_end, s_end = float(result["t"][-1]), float(result["s"][-1])
    where = f"{fault} on {plant}: {log}"
    if fault == "mu-step":
        start_m = MuStepParams().start_m
        if s_end < start_m:
            assert log == [], where
        elif s_end > start_m + 0.5:
            assert len(log) == 1, where  # the default patch runs to the end: never switched off
            m = re.fullmatch(r"mu-step on at t=(\d+\.\d\d) s, s=(\d+\.\d) m", log[0])
            assert m, where
            assert start_m <= float(m.group(2)) <= start_m + 0.4, where  # within one control period at 120 km/h
    elif fault == "mass-step":
        start = MassStepParams().start
        if t_end < start:
            assert log == [], where
        elif t_end > start + 0.02:
            m = re.fullmatch(r"mass-step on at t=(\d+\.\d\d) s, s=(\d+\.\d) m", log[0]) if len(log) == 1 else None
            assert m and start <= float(m.group(1)) <= start + 0.011, where
    elif fault == "split-mu" and "friction_scale_left" not in get_model(plant).param_index:
        p = SplitMuParams()
        mean = 0.5 * (p.friction_left + p.friction_right)
        assert log[0] == f"split-mu: {plant} has one friction for both sides; applied as mean mu = {mean:.3f}", where
        assert log[1:] == [f"mu-step on at t=0.00 s, s={p.start_m:.1f} m"], where  # the patch starts under the car
    else:
        assert log == [], where


@pytest.mark.parametrize("plant", ["dual-track", "linear-single-track"])
def test_fault_logs_on_a_short_run(plant):
    from pathfollow.experiments.case import run_case

    for fault in ("none", "mu-step", "mass-step", "split-mu", "crosswind"):
        case = Case(scenario="dlc-120", controller="lqr", plant=plant, faults=[] if fault == "none" else [fault],
                    sim=SimConfig(duration=2.5))
        res = run_case(case).result
        assert res["t"][-1] > 2.1 and res["s"][-1] > 51.0, (fault, res.status)  # both switches happen in the run
        check_fault_log(fault, res, plant)


@pytest.mark.slow
def test_metrics_json_is_strict_json_everywhere(matrix):
    rows, _, root = matrix
    files = sorted(root.glob("*/metrics.json"))
    assert len(files) == len(rows)
    for f in files:
        text = f.read_text()
        for token in ("NaN", "Infinity"):
            assert token not in text, f
        data = strict_json(text)
        _finite_everywhere(data, f.parent.name)
        assert data["status"] in STATUSES
        assert (f.parent / "trace.csv").stat().st_size > 0
    assert not list(root.rglob("*.tmp"))


@pytest.mark.slow
def test_matrix_rows_are_finite(matrix):
    rows, _, _ = matrix
    for r in rows:
        for key in ("iwpei", "max_abs_lateral_error_m"):
            assert r[key] is None or math.isfinite(r[key]), r
        assert r["max_abs_lateral_error_m"] is not None, r
