"""``sta-rate``'s rate-feasible preview (controllers/sta_rate/preview.py, option ``rate_feasible_preview``).

The plan is checked against closed forms: the best sup-norm approximation of a sequence by one
whose steps are at most r*T has the error eps* = 1/2 max_{j,k} (f_j - f_k - r*T*|j - k|)^+ (a lower
bound for any feasible sequence by the triangle inequality, attained by the envelopes' midpoint);
on a step of height h it is (h - r*T)/2 and the plan is a ramp at r/2 centred on the step; on a
ramp of slope m > r over n samples it is (m - r)*(n - 1)*T/2. The receding form (first step only,
one pass) must give the full plan's first step, and the law must keep eq. 14 with the plan on.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.sta_rate import law as sta_rate
from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate.preview import N_PLAN_MAX, feasible_plan, horizon_samples, plan_rate
from pathfollow.experiments.case import Case, run_case
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.testing.measurements import context, measurement
from tests.helpers import assert_sta_rate_steps_as_its_python_law

T = 0.01
R = C_CLASS.max_steer_rate
A = C_CLASS.max_steer_angle
STEP = R * T


def plan(f, step=STEP):
    f = np.asarray(f, dtype=float)
    lower, upper, p = np.empty_like(f), np.empty_like(f), np.empty_like(f)
    eps = feasible_plan(f, step, lower, upper, p)
    return p, eps, lower, upper


def brute_force_optimum(f, step):
    """1/2 max over all pairs of (f_j - f_k - step*|j - k|)^+: O(N^2), independent of the envelopes."""
    f = np.asarray(f, dtype=float)
    j = np.arange(len(f))
    gap = f[:, None] - f[None, :] - step * np.abs(j[:, None] - j[None, :])
    return 0.5 * max(0.0, float(gap.max()))


@pytest.mark.parametrize("seed", range(6))
def test_plan_respects_rate_and_angle_and_is_sup_optimal(seed):
    rng = np.random.default_rng(seed)
    f = np.clip(np.cumsum(rng.normal(0.0, 0.02, 300)) + rng.normal(0.0, 0.05, 300), -A, A)
    p, eps, lower, upper = plan(f)
    assert np.all(np.abs(np.diff(p)) <= STEP * (1 + 1e-12))  # the rate limit, exactly
    assert np.all(np.abs(p) <= A)  # the angle limit
    assert np.all(lower <= f + 1e-15) and np.all(upper >= f - 1e-15)  # minorant and majorant
    assert np.max(np.abs(p - f)) == pytest.approx(eps, abs=1e-15)
    assert eps == pytest.approx(brute_force_optimum(f, STEP), rel=1e-12, abs=1e-15)  # no feasible sequence does better


def test_plan_equals_the_feedforward_where_it_is_feasible():
    rng = np.random.default_rng(1)
    steps = rng.uniform(-0.9, 0.9, 400) * STEP
    f = np.cumsum(steps) * 0.5
    p, eps, _, _ = plan(f)
    assert eps == 0.0
    assert np.array_equal(p, f)


def test_step_closed_form():
    h, n0, n = 0.1, 100, 200
    f = np.where(np.arange(n) >= n0, h, 0.0)
    p, eps, _, _ = plan(f)
    assert eps == pytest.approx((h - STEP) / 2, rel=1e-12)
    # the envelopes: lower = min(h, r*T*(k - n0 + 1)) after the step, upper = max(0, h - r*T*(n0 - k)) before it;
    # the midpoint ramps at r/2 from h/r before the step to h/r after it (one full step r*T across it)
    k = np.arange(n)
    expected = np.where(k < n0, 0.5 * np.maximum(0.0, h - STEP * (n0 - k)), 0.5 * (np.minimum(h, STEP * (k - n0 + 1)) + h))
    assert np.max(np.abs(p - expected)) <= 1e-15
    first = int(np.argmax(p > 0.0))
    assert n0 - first == math.ceil(h / STEP) - 1  # turns in h/r before the step
    assert np.allclose(np.diff(p)[first:n0 - 1], 0.5 * STEP, rtol=1e-9)


@pytest.mark.parametrize("slope_ratio", [1.5, 3.0, 10.0])
def test_ramp_closed_form(slope_ratio):
    n = 120
    m_step = slope_ratio * STEP
    f = np.arange(n) * m_step
    p, eps, _, _ = plan(f)
    assert eps == pytest.approx((m_step - STEP) * (n - 1) / 2, rel=1e-12)
    assert np.allclose(np.diff(p), STEP, rtol=1e-12)  # the plan ramps at the full rate
    assert p[0] - f[0] == pytest.approx(eps) and f[-1] - p[-1] == pytest.approx(eps)


def _tables(path, k_us):
    """The controller's packed steer tables (L*rho behind V^2*rho's slope) and eq. 8's steer."""
    ctl = make_controller("sta-rate", {"rate_feasible_preview": True, "feasible_reference": False})  # eq. 8 on the path itself
    ctl.reset(context(path, control_dt=T))
    tay, n = ctl._ff_slope_ay, len(ctl._ff_slope)
    return ctl, tay, n


def test_receding_first_step_is_the_full_plans():
    # a lane-change-like curvature: +-1/60 m within 4 m at 80 km/h (eq. 8 asks far above R)
    s = np.array([0.0, 50.0, 54.0, 70.0, 78.0, 94.0, 98.0, 300.0])
    k = np.array([0.0, 0.0, 1 / 60, 1 / 60, -1 / 60, -1 / 60, 0.0, 0.0])
    path = ReferencePath.from_curvature(s, k, 80 / 3.6)
    ctl, tay, n = _tables(path, 0.0)
    k_us, v = ctl._k_design, 80 / 3.6
    ds_step, horizon = v * T, int(ctl._packed[sta_rate.P_PREVIEW + 1])
    assert 1 < horizon <= N_PLAN_MAX
    for s0 in (30.0, 48.0, 52.0, 60.0, 75.0, 96.0, 120.0):
        rate, offset = plan_rate(tay, n, 2 * n, n, float(path.ds), float(path.length), False, s0, ds_step, horizon, k_us, STEP, A)
        grid = s0 + np.arange(-horizon, horizon + 1) * ds_step
        f = np.clip(np.interp(grid, path.s, C_CLASS.wheelbase * path.curvature + k_us * path.speed**2 * path.curvature), -A, A)
        p, _, _, _ = plan(f)
        assert rate == pytest.approx(p[horizon + 1] - p[horizon], abs=1e-12)
        assert offset == pytest.approx(p[horizon] - f[horizon], abs=1e-12)
        assert abs(rate) <= STEP * (1 + 1e-12)
        # the horizon rule: a window twice as long gives the same plan (samples beyond it never reach the envelopes)
        longer, _ = plan_rate(tay, n, 2 * n, n, float(path.ds), float(path.length), False, s0, ds_step, 2 * horizon, k_us, STEP, A)
        assert longer == pytest.approx(rate, abs=1e-15)


def test_horizon_rule():
    assert horizon_samples(0.1, STEP, A) == math.ceil(0.1 / STEP)
    assert horizon_samples(5.0, STEP, A) == math.ceil(2 * A / STEP)  # capped at the angle range
    assert 2 * A / STEP <= N_PLAN_MAX  # the c-class car's whole angle range fits the cap: exact on any path
    assert horizon_samples(0.0, STEP, A) == 1


def test_law_follows_a_feasible_clothoid_as_before():
    """On a gentle clothoid (eq. 8 far below R) the plan is eq. 8 itself: its rate is V*d(delta_ref)/ds."""
    s = np.array([0.0, 100.0, 400.0, 600.0])
    k = np.array([0.0, 0.0, 1 / 400, 1 / 400])
    path = ReferencePath.from_curvature(s, k, 20.0)
    ctl, tay, n = _tables(path, 0.0)
    k_us = ctl._k_design
    slope = (C_CLASS.wheelbase + k_us * 400.0) / 400 / 300.0  # d(delta_ref)/ds on the clothoid
    rate, offset = plan_rate(tay, n, 2 * n, n, float(path.ds), float(path.length), False, 250.0, 20.0 * T, 50, k_us, STEP, A)
    assert rate / T == pytest.approx(20.0 * slope, rel=1e-6)
    assert abs(offset) < 1e-12
    on = make_controller("sta-rate", {"rate_feasible_preview": True})
    off = make_controller("sta-rate")
    for c in (on, off):
        c.reset(context(path, control_dt=T))
    m = measurement(vx=20.0, s=250.0, s_front=251.0, speed_ref=20.0, curvature=float(np.interp(250.0, s, k)))
    assert on.compute(m) == pytest.approx(off.compute(m), abs=1e-9)
    assert on.diagnostics()[3] == pytest.approx(off.diagnostics()[3], rel=1e-6)  # the feed-forward rate


def test_compiled_equals_python_with_the_plan_on():
    s = np.array([0.0, 50.0, 54.0, 70.0, 78.0, 94.0, 98.0, 300.0])
    k = np.array([0.0, 0.0, 1 / 60, 1 / 60, -1 / 60, -1 / 60, 0.0, 0.0])
    path = ReferencePath.from_curvature(s, k, 20.0)
    # random steer readings would read as a lag or a delay: those compensations are off here (they move the
    # command beyond R*T of the reading by design, sta_rate/lag.py)
    ctl = make_controller("sta-rate", {"rate_feasible_preview": True, "lag_compensation": False, "latency_compensation": False})
    ctl.reset(context(path, control_dt=T))
    assert_sta_rate_steps_as_its_python_law(ctl, 20.0, seed=3)


def test_closed_loop_keeps_eq14_with_the_plan():
    out = run_case(Case(scenario="slalom", scenario_params={"speed_kmh": 45.0}, controller="sta-rate", gains={"rate_feasible_preview": True},
                        plant="dual-track", vehicle=C_CLASS, tire="A"))
    cmd, steer = out.result.columns["steer_cmd"], out.result.columns["steer"]
    assert np.all(np.abs(cmd) <= A + 1e-12)
    assert np.max(np.abs(cmd - steer)) <= R * T * (1 + 1e-9) + 1e-12
    assert np.max(np.abs(out.result.columns["feedforward"])) <= R * (1 + 1e-9)  # the plan's rate never exceeds the law's
    assert out.metrics["completed"]
