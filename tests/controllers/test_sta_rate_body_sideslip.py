"""The body's sideslip in ``sta-rate``'s clearance rows (controllers/sta_rate/body_sideslip.py, option
``reference_sideslip``; paper-notes 5.14): the rear axle's response to a prescribed a_y is eq. 1's sideslip (the
single-track model driven by a steer gives the same beta from its own a_y), its steady state is the closed form,
the trapezoidal steps converge at second order; the plan's rows hold with the body turned by that sideslip,
integrated independently; where the full clearance cannot hold at J the ladder's first clearance that can is
taken before J is raised; off, the rows are the course's alone, bit for bit; in closed loop it is what clears
ISO 3888-1's cones at 80 km/h on split friction."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate import body_sideslip as bs
from pathfollow.controllers.sta_rate import clearance as cl
from pathfollow.controllers.sta_rate import reference_plan as rp
from pathfollow.errors import ControllerError
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS
from pathfollow.testing.measurements import context

COEF = dm.coefficients(C_CLASS)
CONSTANTS = COEF  # the rear axle's response reads m, Iz, lf, lr and Cr of them
FRONT = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang
SPLIT = ("split-mu:friction_left=1.0,friction_right=0.5",)


def test_the_rear_axles_response_to_eq1s_own_ay_is_eq1s_sideslip():
    """Eq. 1 driven by a steer weave at 80 km/h: its a_y = V*(beta_dot + r) fed to the response gives its beta (the
    front axle drops out), to the steps' second order."""
    v = 80.0 / 3.6

    def rhs(t, x):
        delta = 0.03 * math.sin(2.0 * math.pi * 0.8 * t) * min(t, 1.0)
        return dm.derivatives(COEF, v, x[0], x[1], delta)

    t = np.linspace(0.0, 4.0, 1601)
    sol = solve_ivp(rhs, (0.0, 4.0), [0.0, 0.0], t_eval=t, rtol=1e-11, atol=1e-13)
    beta_dot, r_dot = np.array([rhs(tk, xk) for tk, xk in zip(t, sol.y.T)]).T
    ay = v * (beta_dot + sol.y[1])
    got = bs.sideslip_response(np.full(t.size, v), v * (t[1] - t[0]), ay, np.zeros(2), CONSTANTS)
    assert np.max(np.abs(sol.y[0])) > 0.01
    assert np.max(np.abs(got - sol.y[0])) < 2e-3 * np.max(np.abs(sol.y[0]))


def test_the_steady_state_is_the_closed_form_and_the_steps_converge_at_second_order():
    v, rho = 25.0, 1.0 / 120.0
    steady = bs.steady_state(rho, v, CONSTANTS)
    m, lf, lr, cr = CONSTANTS.mass, CONSTANTS.cg_to_front_axle, CONSTANTS.cg_to_rear_axle, CONSTANTS.axle_stiffness_rear
    assert steady[0] == pytest.approx((lr - lf * m * v**2 / ((lf + lr) * cr)) * rho) and steady[1] == pytest.approx(v * rho)
    a, b = bs.rear_axle_matrices(v, CONSTANTS)
    assert np.allclose(a @ steady + b * v**2 * rho, 0.0, atol=1e-12)  # a fixed point of the dynamics
    # a step of a_y from rest, exactly: x(t) = A^-1 (expm(A t) - I) B u
    ay, length = v**2 * rho, 20.0
    exact = (np.linalg.solve(a, (expm(a * length / v) - np.eye(2)) @ b * ay))[0]
    errors = []
    for h in (1.0, 0.5, 0.25):
        n = int(round(length / h)) + 1
        beta = bs.sideslip_response(np.full(n, v), h, np.full(n, ay), np.zeros(2), CONSTANTS)
        errors.append(abs(beta[-1] - exact))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15) and errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)
    long = bs.sideslip_response(np.full(801, v), 0.5, np.full(801, ay), np.zeros(2), CONSTANTS)
    assert long[-1] == pytest.approx(steady[0], rel=1e-6)  # and it settles on the steady state


def test_many_columns_are_each_columns_response():
    rng = np.random.default_rng(5)
    speed = rng.uniform(15.0, 30.0, 50)
    cols = rng.normal(0.0, 2.0, (50, 3))
    x0 = np.array([[0.01, 0.0, -0.02], [0.0, 0.05, 0.0]])
    both = bs.sideslip_response(speed, 0.5, cols, x0, CONSTANTS)
    for j in range(3):
        assert np.allclose(both[:, j], bs.sideslip_response(speed, 0.5, cols[:, j], x0[:, j], CONSTANTS), rtol=0, atol=1e-15)


def _iso(params=None):
    path = resolve(Case(scenario="iso3888-1", scenario_params=params or {"speed_kmh": 80.0}, controller="sta-rate")).path
    speed = np.maximum(np.asarray(path.speed), 1.0)
    jerk = rp.jerk_limit(speed, dm.steer_gain(COEF), C_CLASS.wheelbase, dm.understeer_gradient(COEF), C_CLASS.max_steer_rate)
    rows, shares, constants, relaxed = cl.reference_clearance(path, C_CLASS, 3.0, True)
    return path, speed, jerk, rows, shares, constants, relaxed


def _body_edge(path, speed, dk, er, eq, rows):
    """e_r + a*(e_r' - beta) on the rows, beta integrated by scipy along the plan's a_y (linear between samples)."""
    s = np.arange(len(er)) * float(path.ds)
    ay = speed**2 * (np.asarray(path.curvature) + dk)

    def rhs(si, x):
        v = np.interp(si, s, speed)
        a, b = bs.rear_axle_matrices(v, CONSTANTS)
        return (a @ x + b * np.interp(si, s, ay)) / v

    beta = solve_ivp(rhs, (0.0, s[-1]), bs.steady_state(float(path.curvature[0]), float(speed[0]), CONSTANTS), t_eval=s,
                     rtol=1e-9, atol=1e-12, max_step=0.5).y[0]
    idx, arm = rows[0], rows[1]
    return er[idx] + arm * (eq[idx] - beta[idx])


def test_the_plan_keeps_its_rows_with_the_body_turned_by_its_sideslip():
    """ISO 3888-1 at 80 km/h: the body on the plan, with its sideslip integrated independently, keeps the ladder's
    first clearance that J allows, where the course alone would have kept the full clearance and the swung body
    does not."""
    path, speed, jerk, rows, shares, constants, relaxed = _iso()
    args = (path.curvature, speed, float(path.ds), False, jerk)
    with pytest.raises(ControllerError):  # the full clearance with the body swung: not at J
        rp.plan_window(*_window(path, speed, jerk, rows, constants))
    plan = rp.plan(*args, rows, shares, constants, relaxed)
    lower, upper = relaxed[0]  # the first rung, kept/1.5, holds at J
    edge = _body_edge(path, speed, *plan, rows)
    assert np.all(edge >= lower - 2e-3) and np.all(edge <= upper + 2e-3)
    assert np.array_equal(plan[1], rp.plan(*args, (rows[0], rows[1], lower, upper), (1.0,), constants)[1])  # rung 1 at J
    a_y_rate = np.abs(np.diff(speed**2 * (np.asarray(path.curvature) + plan[0]))) / float(path.ds) * speed[:-1]
    assert a_y_rate.max() <= jerk.max() * (1 + 1e-6)  # J not raised
    # the course alone: the full rows hold on the course, and the swung body breaks them by centimetres
    course = rp.plan(*args, rows, shares)
    edge = _body_edge(path, speed, *course, rows)
    assert min(np.min(edge - rows[2]), np.min(rows[3] - edge)) < -0.03


def _window(path, speed, jerk, rows, constants):
    """The one window of ISO 3888-1 with its rows at the full clearance, as _plan_windows hands it over."""
    (i0, i1), = rp.windows(path.curvature, speed, float(path.ds), jerk)
    stride = rp.plan_stride(float(path.ds))
    i1 = i0 + stride * max(-(-(i1 - i0) // stride), 2)
    take = np.arange(i0, i1 + 1)
    inside = (rows[0] >= i0) & (rows[0] <= i1)
    local = (rows[0][inside] - i0, rows[1][inside], rows[2][inside], rows[3][inside])
    k, v = np.asarray(path.curvature), speed
    return (k[take], v[take], float(path.ds), stride, float(k[i0 - 1]), float(jerk[i0 - 1] * path.ds / v[i0 - 1] ** 3), True,
            jerk[take], local, constants)


def test_the_ladder_is_the_clearance_over_powers_of_the_escalations_ratio_then_zero():
    assert cl.ladder(0.12) == pytest.approx((0.08, 0.12 / 2.25, 0.12 / 3.375, 0.0))
    path = _iso()[0]
    (idx, arm, lower, upper), kept = cl.clearance_rows(path.x, path.y, path.heading, path.obstacles, width=C_CLASS.width,
                                                       length=C_CLASS.length, front_from_cg=FRONT, stride=5)
    relaxed = cl.path_relaxed_bounds(path, width=C_CLASS.width, length=C_CLASS.length, front_from_cg=FRONT, stride=5)
    left = np.isinf(lower)
    for (lo, up), c in zip(relaxed, cl.ladder(kept)):
        assert np.all(up[left] >= upper[left]) and np.all(lo[~left] <= lower[~left])  # never tighter than the full rows
        assert np.allclose(up[left][upper[left] > 0], upper[left][upper[left] > 0] + kept - c)  # room grows by kept - c


def test_off_the_rows_are_the_courses_alone_bit_for_bit():
    path = _iso()[0]

    def tables(gains):
        ctl = make_controller("sta-rate", gains)
        ctl.reset(context(path, control_dt=0.01))
        return ctl._ff_slope_ay

    _, speed, jerk, rows, shares, _c, _r = _iso()
    plain = rp.plan(path.curvature, speed, float(path.ds), False, jerk, rows, shares)
    off = tables({"reference_sideslip": False})
    n = len(path.curvature)
    assert np.array_equal(off[4 * n:5 * n], plain[1])  # e_r, the second of the reference's tables
    assert not np.array_equal(tables({}), off)
    assert cl.reference_clearance(path, C_CLASS, 3.0, False)[2:] == (None, ())


def test_in_closed_loop_it_clears_iso3888_1s_cones_at_80_kmh_on_split_friction():
    """Dual-track, eq. 14, the observer: with the rows turned by the course alone the car strikes a cone with its rear
    swung by -3.6 deg of sideslip; turned by the body's sideslip it strikes none (paper-notes 5.14)."""
    def run(gains):
        return run_case(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate", faults=SPLIT,
                             gains=gains)).metrics

    on, off = run({}), run({"reference_sideslip": False})
    assert off["completed"] and off["cone_hits"] >= 1
    assert on["verdict"] == "pass" and on["cone_hits"] == 0


def test_the_gains_report_states_the_body_sideslip():
    from pathfollow.analysis.sta_rate_gains import format_sta_rate_report, sta_rate_report
    from pathfollow.controllers.sta_rate.params import SuperTwistingRateParams

    assert sta_rate_report()["reference"]["clearance"]["body_sideslip"]
    assert not sta_rate_report(SuperTwistingRateParams(reference_sideslip=False))["reference"]["clearance"]["body_sideslip"]
    assert not sta_rate_report(SuperTwistingRateParams(reference_clearance=False))["reference"]["clearance"]["body_sideslip"]
    assert "Body sideslip in the clearance (on)" in format_sta_rate_report(sta_rate_report())


@pytest.mark.parametrize("first_holding", [0, 1, 2, 3, 4, None])
def test_a_share_tries_the_full_clearance_then_the_loosest_then_the_rest_and_takes_the_first_that_holds(first_holding):
    """The ladder's bounds only loosen along it (feasibility is monotone): the first rows that hold are the sequential
    first, found with the loosest tried second, so that a share that can keep none costs two QPs."""
    calls: list[int] = []

    def planned(rung):
        calls.append(rung)
        if first_holding is None or rung < first_holding:
            raise ControllerError("infeasible")
        return rung

    assert rp._first_that_holds([0, 1, 2, 3, 4], planned) == first_holding
    expected = {0: [0], 1: [0, 4, 1], 2: [0, 4, 1, 2], 3: [0, 4, 1, 2, 3], 4: [0, 4, 1, 2, 3], None: [0, 4]}[first_holding]
    assert calls == expected
    calls.clear()
    assert rp._first_that_holds([0], planned) == (0 if first_holding == 0 else None) and calls == [0]
