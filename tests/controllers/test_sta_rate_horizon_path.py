"""``sta-rate``'s curvature at the implicit step's horizon (controllers/sta_rate/horizon_path.py, option
``horizon_curvature``): the curvature read s + V*H ahead against an independent interpolation of the path,
the law with it equal to the law without it fed that curvature, the compiled law equal to the Python one,
eq. 14 kept in closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate import law as sta_rate
from pathfollow.controllers.sta_rate.horizon_path import curvature_at_horizon
from pathfollow.experiments.case import Case, run_case
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.testing.measurements import context, measurement
from tests.helpers import assert_sta_rate_steps_as_its_python_law

T = 0.01
R = C_CLASS.max_steer_rate
A = C_CLASS.max_steer_angle
V = 80 / 3.6
H = 3.0 * T  # KM*T at the default gain_ratio_max, no delay, above V0
# a lane-change-like curvature: +-1/60 m within 4 m
S = np.array([0.0, 50.0, 54.0, 70.0, 78.0, 94.0, 98.0, 300.0])
K = np.array([0.0, 0.0, 1 / 60, 1 / 60, -1 / 60, -1 / 60, 0.0, 0.0])


def _controller(gains):
    path = ReferencePath.from_curvature(S, K, V)
    ctl = make_controller("sta-rate", {"feasible_reference": False, **gains})  # the path's own curvature, not a reference's
    ctl.reset(context(path, control_dt=T))
    return ctl, path


def test_curvature_is_read_one_horizon_ahead():
    ctl, path = _controller({"horizon_curvature": True})
    tay, n = ctl._ff_slope_ay, len(ctl._ff_slope)
    for s0 in (10.0, 49.5, 50.0, 52.0, 69.8, 74.0, 97.5, 200.0, 299.9, 320.0):
        got = curvature_at_horizon(tay, n, float(path.ds), float(path.length), False, s0, V, H, C_CLASS.wheelbase)
        want = float(np.interp(s0 + V * H, path.s, path.curvature))  # the path's own curvature, clamped past its end
        assert got == pytest.approx(want, abs=1e-12)
    # on a constant curvature the horizon point reads the same curvature: no steady state moves
    assert curvature_at_horizon(tay, n, float(path.ds), float(path.length), False, 60.0, V, H, C_CLASS.wheelbase) == pytest.approx(1 / 60, rel=1e-12)


def test_law_with_it_is_the_law_fed_the_horizon_curvature():
    on, path = _controller({"horizon_curvature": True})
    off, _ = _controller({"horizon_curvature": False})
    for i, s0 in enumerate((45.0, 48.5, 49.6, 51.0, 69.5, 77.0)):
        here = float(np.interp(s0, path.s, path.curvature))
        ahead = float(np.interp(s0 + V * H, path.s, path.curvature))
        m = measurement(t=T * i, vx=V, s=s0, s_front=s0 + C_CLASS.cg_to_front_axle, speed_ref=V, curvature=here, ay=V * V * here)
        assert on.compute(m) == pytest.approx(off.compute(m._replace(curvature=ahead)), abs=1e-12)
    assert on.diagnostics()[0] == pytest.approx(off.diagnostics()[0], abs=1e-9)  # sigma


def test_on_by_default_and_off_is_inert():
    assert sta_rate.SuperTwistingRateParams().horizon_curvature is True  # paper-notes 5.13
    ctl, _ = _controller({"horizon_curvature": False})
    assert ctl._packed[sta_rate.P_HORIZON_PATH] == 0.0


def test_compiled_equals_python_with_it_on():
    ctl, _ = _controller({"horizon_curvature": True, "lag_compensation": False, "latency_compensation": False})
    assert_sta_rate_steps_as_its_python_law(ctl, V, seed=5)


def test_closed_loop_keeps_eq14_with_it_on():
    out = run_case(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate", gains={"horizon_curvature": True},
                        plant="dual-track", vehicle=C_CLASS, tire="A"))
    cmd, steer = out.result.columns["steer_cmd"], out.result.columns["steer"]
    assert np.all(np.abs(cmd) <= A + 1e-12)
    assert np.max(np.abs(cmd - steer)) <= R * T * (1 + 1e-9) + 1e-12
    assert out.metrics["completed"]
