"""``sta-rate``'s reference clearance (controllers/sta_rate/clearance.py, option ``reference_clearance``; paper-notes
5.13): the rows are the body's edge against each point alongside it, in closed form on a straight path and the same
on a turned one; the plan keeps the path's own smallest clearance where J allows it, at the least share of J that
keeps it where J does not, and without it where none does; a path's obstacles come from its course's cones and
travel with it; the plan's cache gives the computed plan bit for bit; off (or no obstacles) is the reference of least
offset alone; in closed loop on ISO 3888-1 at 80 km/h it is what clears the cones."""

from __future__ import annotations

import math

import numpy as np
import pytest

import pathfollow.cache as cache
from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate import clearance as cl
from pathfollow.controllers.sta_rate import reference_plan as rp
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS
from pathfollow.testing.measurements import context

W, LENGTH = C_CLASS.width, C_CLASS.length
FRONT = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang  # 1.915 m to the front bumper
REAR = LENGTH - FRONT  # 2.345 m to the rear bumper
R = C_CLASS.max_steer_rate
COEF = dm.coefficients(C_CLASS)


def _straight(heading=0.0, n=401, ds=0.1):
    s = np.arange(n) * ds
    return s * math.cos(heading), s * math.sin(heading), np.full(n, heading)


def _rows(x, y, h, points, stride=1):
    return cl.clearance_rows(x, y, h, points, width=W, length=LENGTH, front_from_cg=FRONT, stride=stride)


def test_rows_are_the_bodys_edge_against_each_point_in_closed_form():
    x, y, h = _straight()
    (idx, arm, lower, upper), kept = _rows(x, y, h, [(10.0, 1.5), (20.0, -1.2), (30.0, 3.0)])
    assert kept == pytest.approx(1.2 - W / 2)  # the path's smallest clearance: 0.3 m to the right-hand point
    left, right = np.isinf(lower), np.isinf(upper)
    assert np.all(left ^ right)  # one bound per row
    # the left point: alongside the samples from 10 - FRONT to 10 + REAR, arm = 10 - x, edge <= 0.6 - 0.3
    xs = x[idx[left]]
    assert xs.min() == pytest.approx(10.0 - FRONT, abs=0.1) and xs.max() == pytest.approx(10.0 + REAR, abs=0.1)
    assert np.allclose(arm[left], 10.0 - xs) and np.allclose(upper[left], (1.5 - W / 2) - kept)
    # the right point keeps exactly the path's clearance: lower bound 0 (no closer than the path)
    assert np.allclose(arm[right], 20.0 - x[idx[right]]) and np.allclose(lower[right], 0.0)
    # the point 3.0 m to the left, 2.1 m beyond the body's side, makes no row
    near = [(x[idx] >= c - FRONT - 1e-9) & (x[idx] <= c + REAR + 1e-9) for c in (10.0, 20.0)]
    assert np.all(near[0] | near[1]) and np.all(near[0] == left)


def test_rows_do_not_depend_on_the_paths_direction_in_the_world():
    points = np.array([(10.0, 1.5), (20.0, -1.2)])
    x, y, h = _straight()
    turn = math.radians(30.0)
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    xt, yt, ht = _straight(turn)
    a, ka = _rows(x, y, h, points)
    b, kb = _rows(xt, yt, ht, points @ rot.T)
    assert ka == pytest.approx(kb, abs=1e-12)
    for u, v in zip(a, b):
        assert np.allclose(u, v, atol=1e-9)


def test_the_escalation_runs_to_the_gain_bands_top():
    assert rp.escalation(3.0) == (1.0, 1.5, 2.25, 3.0)
    assert rp.escalation(1.0) == (1.0,)
    assert rp.escalation(2.25) == (1.0, 1.5, 2.25)


def _course(scenario, params):
    res = resolve(Case(scenario=scenario, scenario_params=params, controller="sta-rate"))
    path = res.path
    speed = np.maximum(np.asarray(path.speed), 1.0)
    jerk = rp.jerk_limit(speed, dm.steer_gain(COEF), C_CLASS.wheelbase, dm.understeer_gradient(COEF), R)
    rows, kept = _rows(path.x, path.y, path.heading, path.obstacles, stride=round(rp.PLAN_STRIDE_M / float(path.ds)))
    return path, speed, jerk, rows, kept


def _clearance(path, er, eq):  # on the rows' samples (the QP's grid)
    return cl.clearance_of(path.x, path.y, path.heading, path.obstacles, er, eq, width=W, length=LENGTH, front_from_cg=FRONT,
                           stride=round(rp.PLAN_STRIDE_M / float(path.ds)))


def test_the_plan_keeps_the_paths_clearance_where_the_plain_reference_cuts_towards_the_cones():
    """ISO 3888-1 at 80 km/h: the reference of least offset comes closer to its cones than the path does; with the
    rows it keeps the path's smallest clearance at J itself."""
    path, speed, jerk, rows, kept = _course("iso3888-1", {"speed_kmh": 80.0})
    assert path.obstacles is not None and kept > 0.0
    _, er0, eq0 = rp.plan(path.curvature, speed, float(path.ds), False, jerk)
    dk, er, eq = rp.plan(path.curvature, speed, float(path.ds), False, jerk, rows, (1.0,))
    assert _clearance(path, er0, eq0) < kept - 0.03  # cuts towards a cone by 3 cm or more (4.4)
    assert _clearance(path, er, eq) >= kept - 1e-6
    a_y_rate = np.abs(np.diff(speed**2 * (np.asarray(path.curvature) + dk))) / float(path.ds) * speed[:-1]
    assert a_y_rate.max() <= jerk.max() * (1 + 1e-6)  # at J: no escalation needed here


def test_where_j_cannot_clear_the_cones_the_least_share_that_can_is_taken():
    """The 50 km/h slalom: its cones cannot be cleared within J; the plan raises J by the first share that clears them,
    and without escalation it falls back to the reference without rows."""
    path, speed, jerk, rows, kept = _course("slalom", {"speed_kmh": 50.0})
    _, er0, eq0 = rp.plan(path.curvature, speed, float(path.ds), False, jerk)
    _, er1, eq1 = rp.plan(path.curvature, speed, float(path.ds), False, jerk, rows, (1.0,))
    assert np.array_equal(er1, er0) and np.array_equal(eq1, eq0)  # at J alone: no plan keeps them, so none is tried
    dk, er, eq = rp.plan(path.curvature, speed, float(path.ds), False, jerk, rows, rp.escalation(3.0))
    assert _clearance(path, er, eq) >= kept - 1e-6 > _clearance(path, er0, eq0)
    a_y_rate = np.abs(np.diff(speed**2 * (np.asarray(path.curvature) + dk))) / float(path.ds) * speed[:-1]
    assert jerk.max() < a_y_rate.max() <= 1.5 * jerk.max() * (1 + 1e-6)  # the first share, 1.5


def test_a_courses_cones_travel_with_its_path(tmp_path):
    from pathfollow.fmi.controller_runtime import load_path, save_path
    from pathfollow.scenarios.registry import get_scenario

    sc = get_scenario("iso3888-1")
    assert np.array_equal(sc.path.obstacles, np.column_stack((sc.cones.x, sc.cones.y)))
    assert get_scenario("iso3888-1").path is sc.path  # still the cached scenario's one path
    assert np.array_equal(sc.path.with_speed(10.0).obstacles, sc.path.obstacles)
    save_path(sc.path, tmp_path / "p.npz")
    assert np.array_equal(load_path(tmp_path / "p.npz").obstacles, sc.path.obstacles)
    assert get_scenario("handling").path.obstacles is None
    # a path file with a cones file: the cones reach the path the controller gets
    from pathfollow.io import write_frame_csv

    write_frame_csv(tmp_path / "path.csv", sc.path.to_frame(), float_format="%.17g")
    write_frame_csv(tmp_path / "cones.csv", sc.cones_frame(), float_format="%.17g")
    got = resolve(Case(path_file=tmp_path / "path.csv", cones_file=tmp_path / "cones.csv", controller="sta-rate")).path
    assert np.allclose(got.obstacles, sc.path.obstacles)
    with pytest.raises(ValidationError, match="path.obstacles"):
        sc.path.with_obstacles(np.zeros((3, 3)))


def test_the_cached_plan_is_the_plan_bit_for_bit(tmp_path, monkeypatch):
    monkeypatch.setenv("PATHFOLLOW_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cache, "_ARRAYS", {})
    path, speed, jerk, rows, _ = _course("iso3888-1", {"speed_kmh": 80.0})
    args = (path.curvature, speed, float(path.ds), False, jerk, rows, rp.escalation(3.0))
    fresh = rp.plan(*args)
    first = rp.plan_cached(*args)
    assert list(tmp_path.rglob("*.npz"))
    monkeypatch.setattr(cache, "_ARRAYS", {})  # from the disk now
    again = rp.plan_cached(*args)
    for a, b, c in zip(fresh, first, again):
        assert np.array_equal(a, b) and np.array_equal(a, c)
    other = rp.plan_cached(path.curvature, speed, float(path.ds), False, jerk)  # no rows: another key
    assert not np.array_equal(other[1], fresh[1])


def test_off_or_without_obstacles_it_is_the_reference_of_least_offset():
    path = resolve(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate")).path
    bare = path.with_obstacles(None)

    def tables(gains, p):
        ctl = make_controller("sta-rate", gains)
        ctl.reset(context(p, control_dt=0.01))
        return ctl._ff_slope_ay

    off = tables({"reference_clearance": False}, path)
    assert np.array_equal(tables({}, bare), off)
    assert not np.array_equal(tables({}, path), off)


def test_in_closed_loop_it_is_what_clears_iso3888_1s_cones_at_80_kmh():
    """Dual-track, eq. 14, the observer: the reference of least offset strikes two cones, 1-2 cm from its own line;
    the reference that keeps the path's clearance strikes none (paper-notes 5.13)."""
    def run(gains):
        return run_case(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate", gains=gains)).metrics

    on, off = run({}), run({"reference_clearance": False})
    assert off["completed"] and off["cone_hits"] >= 1
    assert on["verdict"] == "pass" and on["cone_hits"] == 0


def test_far_points_make_no_rows_and_many_points_stay_cheap():
    """20,000 points scattered 30-300 m beside a 40 m path add no row to those of the two near ones."""
    x, y, h = _straight()
    near = np.array([(10.0, 1.5), (20.0, -1.2)])
    rng = np.random.default_rng(3)
    far = np.column_stack((rng.uniform(-300.0, 300.0, 20000), rng.choice([-1.0, 1.0], 20000) * rng.uniform(30.0, 300.0, 20000)))
    a, ka = _rows(x, y, h, near)
    b, kb = _rows(x, y, h, np.vstack((far[:10000], near, far[10000:])))
    assert ka == kb and all(np.array_equal(u, v) for u, v in zip(a, b))


def test_the_gains_report_states_the_clearances_shares_and_the_gain_each_needs():
    from pathfollow.analysis.sta_rate_gains import format_sta_rate_report, sta_rate_report
    from pathfollow.controllers.sta_rate.params import SuperTwistingRateParams

    got = sta_rate_report(SuperTwistingRateParams(gain_ratio_min=1.2, gain_ratio_max=3.0))["reference"]["clearance"]
    assert got["enabled"] and got["shares"] == list(rp.escalation(2.5)) == [1.0, 1.5, 2.25, 2.5]
    assert got["gain_ratio_needed"] == pytest.approx([1.2, 1.8, 2.7, 3.0])
    assert not sta_rate_report(SuperTwistingRateParams(reference_clearance=False))["reference"]["clearance"]["enabled"]
    assert not sta_rate_report(SuperTwistingRateParams(feasible_reference=False))["reference"]["clearance"]["enabled"]
    assert "Reference clearance (on)" in format_sta_rate_report(sta_rate_report())


def test_a_paths_rows_are_computed_once_per_path_object_and_are_its_rows():
    path = resolve(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate")).path
    body = dict(width=W, length=LENGTH, front_from_cg=FRONT, stride=5)
    rows, kept = cl.path_clearance_rows(path, **body)
    plain, plain_kept = cl.clearance_rows(path.x, path.y, path.heading, path.obstacles, **body)
    assert kept == plain_kept and all(np.array_equal(a, b) for a, b in zip(rows, plain)) and len(rows[0]) > 0
    assert cl.path_clearance_rows(path, **body)[0] is rows  # remembered: the same arrays
    assert all(not r.flags.writeable for r in rows)
    assert cl.path_clearance_rows(path, **{**body, "stride": 1})[0] is not rows  # another body or grid: its own rows
    moved = path.with_obstacles(path.obstacles + np.array([0.0, 0.05]))  # another path object: its own rows
    assert not np.array_equal(cl.path_clearance_rows(moved, **body)[0][2], rows[2])


def test_the_qp_through_bound_arrays_is_the_plain_casadi_call_bit_for_bit():
    import casadi as ca

    rng = np.random.default_rng(3)
    m = 40
    e = rng.normal(size=(120, m))
    p = e.T @ e + 1e-6 * np.eye(m)
    q = rng.normal(size=m) * 2000.0  # the free optimum lies far outside the box
    lbx, ubx = -np.ones(m), np.ones(m)
    a_eq, b_eq = rng.normal(size=(2, m)), np.array([0.3, -0.2])
    a_in, l_in, u_in = rng.normal(size=(5, m)), np.full(5, -np.inf), np.full(5, 0.5)
    z = rp._solve(p, q, lbx, ubx, a_eq, b_eq, a_in, l_in, u_in)
    am = np.vstack((a_eq, a_in))
    spec = {"h": ca.DM(p).sparsity(), "a": ca.DM(am).sparsity()}
    solver = ca.conic("plain", "daqp", spec, {"error_on_fail": False, "print_time": False, "daqp": {"iter_limit": 100000}})
    out = solver(h=ca.DM(p), g=ca.DM(q), a=ca.DM(am), lba=ca.DM(np.r_[b_eq, l_in]), uba=ca.DM(np.r_[b_eq, u_in]), lbx=ca.DM(lbx), ubx=ca.DM(ubx))
    assert np.array_equal(z, np.asarray(out["x"]).ravel())
    assert np.any(np.abs(z) >= 1.0 - 1e-9)  # some bounds active: not the unconstrained optimum
    with pytest.raises(rp.ControllerError):  # no z within the bounds meets these joins: an error, not a wrong plan
        rp._solve(p, q, lbx, ubx, np.vstack((np.ones(m), np.ones(m))), np.array([0.0, 1.0]))
