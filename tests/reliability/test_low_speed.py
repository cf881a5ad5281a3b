"""Standstill and low speed: every controller on every model, from and to 0 km/h.

Stop-go: a gentle S (|kappa| <= 0.01 1/m) whose speed profile starts at 0 km/h,
rises to 20 km/h and runs down to 0 km/h at the end; the car must start,
follow and stop at the end (``completed``: "stopped at the end of the path").
Standing start: ``SimConfig(initial_speed=0.0)`` on a constant 36 km/h path.

Everything must stay finite (no 1/Vx blow-up in a controller or a model), the
run must end with a status, and nothing non-finite may reach metrics.json.
The cases run through the CSV path loader and the case pipeline (observer,
metrics), two workers; the MPC controllers (1-25 ms a step) are marked slow.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from pathfollow.controllers.registry import controller_names
from pathfollow.experiments.case import Case, RunOutput
from pathfollow.experiments.run_files import write_run
from pathfollow.experiments.executor import run_cases
from pathfollow.models.registry import model_names
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import STATUSES, STOP_SPEED, STOP_ZONE, TRACE_COLUMNS
from pathfollow.testing import measurement

KMH = 1 / 3.6
V = 20.0 * KMH
SLOW = {"mpc", "mpc-ipopt", "ltv-mpc"}
CONTROLLERS = controller_names()
MODELS = model_names()
# known failures of the standing start, exactly (a pair that starts to pass fails the strict xfail):
# eq. 14's rate limit destabilises the paper's STA gains at any speed (docs/paper-notes.md 5.5); the
# literal STA survives on the nonlinear single-track and SMC on every plant; the kinematic plant, with no
# lateral dynamics for the rate limit to destabilise, takes the paper's STA from standstill too
STANDING_START_KNOWN_BAD = ({("sta", m) for m in MODELS if m != "kinematic-single-track"}
                            | {("sta-literal", "linear-single-track"), ("sta-literal", "dual-track")})


def stop_go_path() -> ReferencePath:
    return ReferencePath.from_curvature([0.0, 6.0, 15.0, 24.0, 30.0], [0.0, 0.01, -0.01, 0.0, 0.0],
                                        np.array([0.0, V, V, 0.0]), speed_s=np.array([0.0, 12.0, 18.0, 30.0]))


def constant_path() -> ReferencePath:
    return ReferencePath.from_curvature([0.0, 15.0, 45.0, 60.0], [0.0, 0.01, 0.01, 0.0], 10.0)


def _csv(path: ReferencePath, file) -> str:
    pd.DataFrame({"x": path.x, "y": path.y, "v": path.speed / KMH}).to_csv(file, index=False)
    return str(file)


def _reject(token):
    raise ValueError(f"non-finite JSON token {token!r}")


@pytest.fixture(scope="module")
def path_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("low-speed-paths")
    return {"stop-go": _csv(stop_go_path(), d / "stop_go.csv"), "standing-start": _csv(constant_path(), d / "constant.csv")}


def _cases(path_files, controllers):
    # path_smoothing=0: the files hold exact analytical paths, read as given (the default loader's fit,
    # issue 25, moves them by up to 0.5 mm, enough to tip the paper's STA, unstable under eq. 14, either way)
    cases = []
    for c in controllers:
        for m in MODELS:
            cases.append(Case(scenario=None, path_file=path_files["stop-go"], path_smoothing=0.0, controller=c, plant=m, label=f"stop-go/{c}/{m}"))
            cases.append(Case(scenario=None, path_file=path_files["standing-start"], path_smoothing=0.0, controller=c, plant=m,
                              sim=SimConfig(initial_speed=0.0), label=f"standing-start/{c}/{m}"))
    return cases


def _run_all(path_files, controllers, tmp):
    cases = _cases(path_files, controllers)
    results = run_cases(cases, workers=2)
    out = {}
    for case, res in zip(cases, results):
        if isinstance(res, RunOutput):
            write_run(tmp / case.label.replace("/", "__"), res)
        out[case.label] = (res, tmp / case.label.replace("/", "__"))
    return out


@pytest.fixture(scope="module")
def fast_runs(path_files, tmp_path_factory):
    return _run_all(path_files, [c for c in CONTROLLERS if c not in SLOW], tmp_path_factory.mktemp("low-speed-fast"))


@pytest.fixture(scope="module")
def slow_runs(path_files, tmp_path_factory):
    return _run_all(path_files, [c for c in CONTROLLERS if c in SLOW], tmp_path_factory.mktemp("low-speed-slow"))


def _runs(request, controller):
    return request.getfixturevalue("slow_runs" if controller in SLOW else "fast_runs")


def _params(known_bad=frozenset()):
    out = []
    for c in CONTROLLERS:
        for m in MODELS:
            marks = [pytest.mark.slow] if c in SLOW else []
            if (c, m) in known_bad:
                marks.append(pytest.mark.xfail(strict=True, raises=AssertionError, reason=f"eq. 14 rate-limit instability of the paper's STA gains ({c} on {m})"))
            out.append(pytest.param(c, m, marks=marks, id=f"{c}-{m}"))
    return out


def check_run(res, run_dir, label):
    assert isinstance(res, RunOutput), f"{label} raised: {res!r}"
    r = res.result
    assert r.status in STATUSES, label
    bad = [name for name in TRACE_COLUMNS if not np.all(np.isfinite(r.columns[name]))]
    assert not bad, f"{label}: non-finite trace columns {bad} ({r.status}: {r.message})"
    # controller diagnostics may be NaN where undefined (no solution this step), never infinite
    inf = [name for name in r.diagnostic_names if np.any(np.isinf(r.columns[name]))]
    assert not inf, f"{label}: infinite diagnostics {inf}"
    from pathfollow.params.vehicle import C_CLASS

    assert np.max(np.abs(r["steer"])) <= C_CLASS.max_steer_angle + 1e-12, label
    text = (run_dir / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text, label
    data = json.loads(text, parse_constant=_reject)
    assert data["status"] == r.status
    trace = (run_dir / "trace.csv").read_text().lower()
    assert "inf" not in trace and "nan" not in trace, label
    return r


@pytest.mark.parametrize("controller,model", _params())
def test_stop_go_from_and_to_standstill(request, controller, model):
    runs = _runs(request, controller)
    label = f"stop-go/{controller}/{model}"
    r = check_run(*runs[label], label)
    assert r.status == "completed", f"{label}: {r.status} {r.message}"
    assert r.message == "stopped at the end of the path", label
    assert abs(r["vx"][-1]) < STOP_SPEED + 1e-9
    length = stop_go_path().length
    assert r["s"][-1] >= length - STOP_ZONE
    assert r["vx"][0] == 0.0 and np.max(r["vx"]) > 0.8 * V  # it did start, and get going
    assert np.min(r["vx"]) > -0.05, "rolled backwards"
    # a gentle curve at walking-to-city speed: tight tracking, no steering blow-up
    assert np.max(np.abs(r["lateral_error"])) < 1.0, label


@pytest.mark.parametrize("controller,model", _params(STANDING_START_KNOWN_BAD))
def test_standing_start_on_a_constant_speed_path(request, controller, model):
    runs = _runs(request, controller)
    label = f"standing-start/{controller}/{model}"
    try:
        r = check_run(*runs[label], label)  # a known-bad run still ends with a status and finite numbers
    except AssertionError as exc:
        raise RuntimeError(f"{label}: {exc}") from exc  # not the expected failure: escapes the xfail
    assert r["vx"][0] == 0.0
    assert r.status == "completed", f"{label}: {r.status} {r.message}"


def test_low_speed_paths_are_what_they_say():
    p = stop_go_path()
    assert p.speed[0] == 0.0 and p.speed[-1] == 0.0
    assert np.max(p.speed) == pytest.approx(V)
    assert np.max(np.abs(p.curvature)) <= 0.01 + 1e-12
    c = constant_path()
    assert np.all(c.speed == 10.0)


@pytest.mark.parametrize("controller", [c for c in CONTROLLERS if c not in SLOW])
def test_controllers_finite_at_exact_standstill(controller):
    """One command at vx = 0 with an error: finite, within the steering limit."""
    from pathfollow.controllers.base import ControlContext
    from pathfollow.controllers.registry import make_controller
    from pathfollow.params.vehicle import C_CLASS

    path = stop_go_path()
    ctrl = make_controller(controller)
    ctrl.reset(ControlContext(path=path, vehicle=C_CLASS, control_dt=0.01))
    for k in range(50):
        m = measurement(t=0.01 * k, x=1.0, y=0.3, yaw=0.05, vx=0.0, s=1.0, lateral_error=0.3, heading_error=0.05,
                        lateral_error_front=0.35, heading_error_front=0.05, s_front=3.7)
        cmd = ctrl.compute(m)
        assert math.isfinite(cmd), (controller, k, cmd)
        assert abs(cmd) <= C_CLASS.max_steer_angle * (1.0 + 1e-12), (controller, k, cmd)


@pytest.mark.slow
@pytest.mark.parametrize("controller", sorted(SLOW & set(CONTROLLERS)))
def test_mpc_solver_holds_at_low_speed(request, controller):
    """The optimiser solves at least 98 % of the steps of the stop-go manoeuvre (0 -> 20 -> 0 km/h),
    and every failure is bridged by a counted fallback that the trace's solver_status shows."""
    runs = request.getfixturevalue("slow_runs")
    shares = {}
    for m in MODELS:
        res, _ = runs[f"stop-go/{controller}/{m}"]
        assert isinstance(res, RunOutput), res
        r, st = res.result, res.result.controller_stats
        assert st["steps"] == r.n_samples, "one solve per control sample"
        assert res.metrics["solver_failures"] == st["solver_failures"] == st["fallback_steps"]
        assert int(np.count_nonzero(r["solver_status"])) == st["solver_failures"], "a failure the trace does not show"
        shares[m] = st["solver_failures"] / st["steps"]
    assert max(shares.values()) <= 0.02, f"{controller} solver fails on {shares} of the stop-go steps"


@pytest.mark.parametrize("controller", ["sta", "sta-literal", "smc"])
@pytest.mark.parametrize("model", MODELS)
def test_standing_start_completes_without_the_rate_limit(path_files, tmp_path, controller, model):
    """The standing-start failures above are the rate-limit instability, not low speed:
    with eq. 14's rate limit lifted (angle limit kept) the same runs complete."""
    import math

    from pathfollow.experiments.case import run_case
    from pathfollow.params.vehicle import C_CLASS

    fast = C_CLASS.replace(max_steer_rate=math.radians(1000.0))
    case = Case(scenario=None, path_file=path_files["standing-start"], controller=controller, plant=model, vehicle=fast,
                nominal_vehicle=fast, sim=SimConfig(initial_speed=0.0), label=f"standing-start-no-rate-limit/{controller}/{model}")
    res = run_case(case)
    write_run(tmp_path / "run", res)
    r = check_run(res, tmp_path / "run", case.label)
    assert r.status == "completed", f"{case.label}: {r.status} {r.message}"
    assert np.max(np.abs(r["lateral_error"])) < 0.5
