"""``sta-rate``'s feasible reference (controllers/sta_rate/reference_plan.py, option ``feasible_reference``):
the plan keeps the a_y rate J on every path sample and returns to the path at its joins; where the path is
feasible it is the path (nothing planned, the law bit for bit); its QP's optimum equals an independent sparse
formulation's (OSQP); e_r and e_r' are the integrals of rho_f - rho; the law with it is the law fed the
deviation; compiled equals Python; eq. 14 holds in closed loop and the rate limit is left."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate import law as sta_rate
from pathfollow.controllers.sta_rate import reference_plan as rp
from pathfollow.controllers.sta_rate.tables import AT_REFERENCE
from pathfollow.errors import ControllerError
from pathfollow.experiments.case import Case, run_case
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.testing.measurements import context, measurement
from tests.helpers import assert_sta_rate_steps_as_its_python_law

T = 0.01
R = C_CLASS.max_steer_rate
A = C_CLASS.max_steer_angle
V = 80 / 3.6
J = dm.steer_gain(dm.coefficients(C_CLASS)) * R  # the default: Km = 1, share 1 (7.5 m/s^3)
# a lane-change-like curvature: +-1/60 m within 4 m (V^3*rho' = 46 m/s^3, six times J)
S = np.array([0.0, 50.0, 54.0, 70.0, 78.0, 94.0, 98.0, 300.0])
K = np.array([0.0, 0.0, 1 / 60, 1 / 60, -1 / 60, -1 / 60, 0.0, 0.0])


def _path():
    return ReferencePath.from_curvature(S, K, V)


def _plan(path):
    return rp.plan(path.curvature, path.speed, float(path.ds), bool(path.closed), J)


def _jerk(path, kappa):
    return np.abs(np.diff(np.asarray(path.speed) ** 2 * kappa)) / float(path.ds) * np.asarray(path.speed)[:-1]


def test_the_plan_keeps_the_rate_on_every_sample_and_returns_to_the_path():
    path = _path()
    dk, er, eq = _plan(path)
    kappa = np.asarray(path.curvature)
    assert _jerk(path, kappa).max() > 5 * J  # the path itself asks far more
    assert _jerk(path, kappa + dk).max() <= J * (1 + 1e-7)  # (the QP solver's tolerance)
    (i0, i1), = rp.windows(kappa, path.speed, float(path.ds), J)
    i1 += round(rp.PLAN_STRIDE_M / float(path.ds))  # (the QP's window ends on a whole stride)
    outside = np.r_[0:i0, i1 + 1:len(kappa)]
    assert np.all(dk[outside] == 0.0) and np.all(er[outside] == 0.0) and np.all(eq[outside] == 0.0)
    last = np.flatnonzero(er)[-1]
    assert abs(er[last]) < 1e-9 and abs(eq[last]) < 1e-9 and abs(dk[last]) < 1e-9  # back on the path, along it
    assert 0.01 < np.abs(er).max() < 1.0  # it does leave the path, by decimetres


def test_offset_and_heading_are_the_integrals_of_the_curvature_difference():
    path = _path()
    dk, er, eq = _plan(path)
    ds = float(path.ds)
    q = np.concatenate(([0.0], np.cumsum(0.5 * (dk[1:] + dk[:-1]) * ds)))  # trapezoids on the path's own samples
    e = np.concatenate(([0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * ds)))
    assert np.max(np.abs(q - eq)) <= 1e-12 and np.max(np.abs(e - er)) <= 1e-9  # (the joins: the solver's equality tolerance)


def test_the_qp_optimum_equals_an_independent_sparse_formulation():
    """plan_window (condensed, DAQP) against OSQP on the states (rho_f, e, e') with the trapezoidal kinematics as
    equalities, on every sample (stride 1)."""
    osqp = pytest.importorskip("osqp")
    import scipy.sparse as sp

    n, h, v, jerk = 40, 0.5, 10.0, 5.0
    kappa = np.where(np.arange(n) < 15, 0.0, 0.02)
    step = jerk * h / v**3
    dk, e, q = rp.plan_window(kappa, np.full(n, v), h, 1, 0.0, step, True, jerk)
    kf = kappa + dk
    assert np.max(np.abs(np.diff(kf))) <= step * (1 + 1e-9) and abs(e[-1]) < 1e-9 and abs(q[-1]) < 1e-9 and abs(kf[-1] - kappa[-1]) < 1e-12
    rows, lo, hi = [], [], []

    def row(entries, low, high):  # x = [rho_f (n), e (n), e' (n)]
        r = np.zeros(3 * n)
        for i, c in entries:
            r[i] += c
        rows.append(r)
        lo.append(low)
        hi.append(high)

    row([(n, 1.0)], 0.0, 0.0)
    row([(2 * n, 1.0)], 0.0, 0.0)
    for j in range(n - 1):  # q' = rho_f - rho, e' = q: trapezoids
        row([(2 * n + j + 1, 1.0), (2 * n + j, -1.0), (j, -0.5 * h), (j + 1, -0.5 * h)], -0.5 * h * (kappa[j] + kappa[j + 1]), -0.5 * h * (kappa[j] + kappa[j + 1]))
        row([(n + j + 1, 1.0), (n + j, -1.0), (2 * n + j, -0.5 * h), (2 * n + j + 1, -0.5 * h)], 0.0, 0.0)
        row([(j + 1, 1.0), (j, -1.0)], -step, step)
    row([(0, 1.0)], -step, step)
    row([(2 * n - 1, 1.0)], 0.0, 0.0)
    row([(3 * n - 1, 1.0)], 0.0, 0.0)
    row([(n - 1, 1.0)], kappa[-1], kappa[-1])
    p = sp.diags(np.concatenate((np.zeros(n), np.full(n, 2.0), np.zeros(n)))).tocsc()
    solver = osqp.OSQP()
    solver.setup(P=p, q=np.zeros(3 * n), A=sp.csc_matrix(np.array(rows)), l=np.array(lo), u=np.array(hi), eps_abs=1e-12, eps_rel=1e-12,
                 max_iter=400000, polishing=True, verbose=False)
    peer = solver.solve().x
    assert np.sum(e**2) == pytest.approx(np.sum(peer[n:2 * n] ** 2), rel=1e-5)
    assert np.max(np.abs(e - peer[n:2 * n])) <= 1e-3 * np.max(np.abs(e))


def test_an_impossible_window_is_the_runs_named_error():
    with pytest.raises(ControllerError, match="feasible reference"):
        rp.plan_window(np.array([0.0, 0.1, 0.1]), np.full(3, 20.0), 0.5, 1, 0.0, 1e-6, True, 1.0)


def _controller(gains, path):
    ctl = make_controller("sta-rate", gains)
    ctl.reset(context(path, control_dt=T))
    return ctl


def test_a_feasible_path_plans_nothing_and_the_law_is_unchanged():
    path = ReferencePath.from_curvature(np.array([0.0, 100.0, 200.0, 300.0]), np.array([0.0, 0.0, 0.005, 0.005]), 15.0)  # 0.17 m/s^3
    assert rp.windows(path.curvature, path.speed, float(path.ds), J) == []
    on, off = _controller({"feasible_reference": True}, path), _controller({"feasible_reference": False}, path)
    n = len(on._ff_slope)
    assert np.array_equal(on._ff_slope, off._ff_slope) and np.array_equal(on._ff_slope_ay[:AT_REFERENCE * n], off._ff_slope_ay[:AT_REFERENCE * n])
    assert not np.any(on._ff_slope_ay[AT_REFERENCE * n:])
    for i, s0 in enumerate((20.0, 120.0, 150.0, 250.0)):
        m = measurement(t=T * i, vx=15.0, s=s0, s_front=s0 + C_CLASS.cg_to_front_axle, speed_ref=15.0, lateral_error=0.05 * i, ay=0.3 * i,
                        curvature=float(np.interp(s0, path.s, path.curvature)))
        assert on.compute(m) == off.compute(m)


def test_the_law_with_it_is_the_law_fed_the_deviation():
    path = _path()
    ctl = _controller({"feasible_reference": True}, path)
    coef = dm.coefficients(C_CLASS)
    jerk = rp.jerk_limit(path.speed, dm.steer_gain(coef), C_CLASS.wheelbase, dm.understeer_gradient(coef), R)  # the law's J(V)
    dk, er, eq = rp.plan(path.curvature, path.speed, float(path.ds), False, jerk)
    off = ctl._packed.copy()
    off[sta_rate.P_REFERENCE] = 0.0
    for i, s0 in enumerate((45.0, 49.0, 52.0, 60.0, 76.0, 96.0, 110.0)):
        here = float(np.interp(s0, path.s, path.curvature))
        args = (T * i, V, 0.01, V * V * here + 0.4, V * here, 0.02, 0.03, here, 0.001, s0)
        fed = list(args)
        fed[7] = here + float(np.interp(s0, path.s, dk))
        fed[6] = 0.03 - float(np.interp(s0, path.s, er))
        fed[5] = 0.02 - V * float(np.interp(s0, path.s, eq))
        got = sta_rate.sample_step(ctl._packed, ctl._ff_slope, ctl._ff_slope_ay, ctl._state.copy(), *args)
        want = sta_rate.sample_step(off, ctl._ff_slope, ctl._ff_slope_ay, ctl._state.copy(), *fed)
        assert got[0] == pytest.approx(want[0], abs=1e-12) and got[1] == pytest.approx(want[1], abs=1e-9)  # command, sigma


def test_on_by_default_and_off_is_inert():
    assert sta_rate.SuperTwistingRateParams().feasible_reference is True  # paper-notes 5.13
    ctl = _controller({"feasible_reference": False}, _path())
    assert ctl._packed[sta_rate.P_REFERENCE] == 0.0
    assert not np.any(ctl._ff_slope_ay[AT_REFERENCE * len(ctl._ff_slope):])


def test_compiled_equals_python_with_it_on():
    ctl = _controller({"feasible_reference": True, "lag_compensation": False, "latency_compensation": False}, _path())
    assert_sta_rate_steps_as_its_python_law(ctl, V, seed=9)


def test_closed_loop_keeps_eq14_and_leaves_the_rate_limit_on_iso3888_at_100():
    """ISO 3888-1 at 100 km/h asks 88 m/s^3 of a_y: on the path the law sits at the rate limit 40 % of the time
    (a limit cycle); on the reference, 2 % (the reference of least offset, within J everywhere: no clearance, which
    raises J where the cones ask it; the path term at the car, as measured in paper-notes 5.12)."""
    def run(gains):
        return run_case(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 100.0}, controller="sta-rate", gains=gains, plant="dual-track",
                             vehicle=C_CLASS, tire="A"))

    plain = {"horizon_curvature": False, "reference_clearance": False}
    on, off = run({**plain, "feasible_reference": True}), run({**plain, "feasible_reference": False})
    cmd, steer = on.result.columns["steer_cmd"], on.result.columns["steer"]
    assert np.all(np.abs(cmd) <= A + 1e-12)
    assert np.max(np.abs(cmd - steer)) <= R * T * (1 + 1e-9) + 1e-12
    assert on.metrics["completed"] and on.metrics["share_at_rate_limit"] < 0.05 < 0.3 < off.metrics["share_at_rate_limit"]
    assert on.metrics["max_abs_lateral_error_m"] < 0.5 * off.metrics["max_abs_lateral_error_m"]


def test_the_jerk_limit_is_the_front_axle_at_speed_and_eq8_at_walking_pace():
    coef = dm.coefficients(C_CLASS)
    g, k_us, wb = dm.steer_gain(coef), dm.understeer_gradient(coef), C_CLASS.wheelbase
    cross = np.sqrt(g * wb / (1.0 - g * k_us))  # 9.1 m/s: where the two limits meet
    got = rp.jerk_limit(np.array([2.0, cross, 30.0]), g, wb, k_us, R)
    assert got[0] == pytest.approx(R * 4.0 / (wb + k_us * 4.0), rel=1e-12)
    assert got[1] == pytest.approx(g * R, rel=1e-9) and got[2] == pytest.approx(g * R, rel=1e-12)


def test_eq8_steer_rate_along_the_reference_stays_within_the_rate():
    """`pathfollow gains`: along a reference within J(V), eq. 8's steer rate is at most R at any speed; checked on
    a lane change at 10, 30, 80 and 120 km/h whose path asks more than twice that."""
    coef = dm.coefficients(C_CLASS)
    g, k_us = dm.steer_gain(coef), dm.understeer_gradient(coef)
    for speed_kmh in (10.0, 30.0, 80.0, 120.0):
        path = ReferencePath.from_curvature(S * speed_kmh / 80.0, K * (80.0 / speed_kmh) ** 2 * min(1.0, speed_kmh / 30.0), speed_kmh / 3.6)
        speed = np.asarray(path.speed)
        jerk = rp.jerk_limit(speed, g, C_CLASS.wheelbase, k_us, R)
        dk, _, _ = rp.plan(path.curvature, speed, float(path.ds), False, jerk)
        steer = (C_CLASS.wheelbase + k_us * speed**2) * (np.asarray(path.curvature) + dk)
        assert np.max(np.abs(np.diff(steer)) / float(path.ds) * speed[:-1]) <= R * (1 + 1e-7)
        on_the_path = (C_CLASS.wheelbase + k_us * speed**2) * np.asarray(path.curvature)
        assert np.max(np.abs(np.diff(on_the_path)) / float(path.ds) * speed[:-1]) > 2 * R


def test_the_gains_report_refuses_a_reference_beyond_the_rate():
    from pathfollow.analysis.sta_rate_gains import sta_rate_report

    ok = sta_rate_report(sta_rate.SuperTwistingRateParams(feasible_reference=True))
    too_much = sta_rate_report(sta_rate.SuperTwistingRateParams(feasible_reference=True, reference_jerk_share=1.5))
    assert ok["reference"]["satisfied"] and ok["verdict"]
    assert not too_much["reference"]["satisfied"] and not too_much["verdict"]
    assert sta_rate_report(sta_rate.SuperTwistingRateParams(feasible_reference=False, reference_jerk_share=1.5))["verdict"]  # off: not part of the verdict


def test_a_closed_path_is_planned_across_its_seam():
    """A stadium at 80 km/h whose first curve starts at the seam (curvature steps over 0.5 m: 200 m/s^3): the
    reference keeps J on every sample, the step from the last sample to the first included, and its tables close."""
    radius, straight = 120.0, 150.0
    arc = np.pi * radius
    s = np.array([0.0, 0.5, arc, arc + 0.5, arc + straight, arc + straight + 0.5, 2 * arc + straight, 2 * arc + straight + 0.5,
                  2 * arc + 2 * straight])
    k = np.array([0.0, 1 / radius, 1 / radius, 0.0, 0.0, 1 / radius, 1 / radius, 0.0, 0.0])
    path = ReferencePath.from_curvature(s, k, V, closed=True)
    kappa, speed = np.asarray(path.curvature), np.asarray(path.speed)
    dk, er, eq = rp.plan(kappa, speed, float(path.ds), True, J)
    ay = speed**2 * (kappa + dk)
    assert np.max(np.abs(np.roll(speed**2 * kappa, -1) - speed**2 * kappa)) / float(path.ds) * V > 20 * J  # the seam's own step
    assert np.max(np.abs(np.roll(ay, -1) - ay)) / float(path.ds) * V <= J * (1 + 1e-7)
    assert np.max(np.abs(er)) > 0.01  # planned, at the seam as at the other curves
    ds = float(path.ds)  # the tables run on over the seam: one more trapezoid from the last sample to the first
    assert eq[0] == pytest.approx(eq[-1] + 0.5 * ds * (dk[-1] + dk[0]), abs=1e-9)
    assert er[0] == pytest.approx(er[-1] + 0.5 * ds * (eq[-1] + eq[0]), abs=1e-9)
