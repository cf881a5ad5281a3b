"""The verdict rules (metrics/verdict.py) on hand-made metrics and hand-made traces, and the
fixed-normaliser IWPEI (iwpei_pct) against its closed form and across comparisons."""

import math

import numpy as np
import pytest

from pathfollow.metrics import verdict as vd
from pathfollow.metrics.summary import compute_metrics
from pathfollow.params.vehicle import C_CLASS

DT = 0.01


def _ok(**changes):
    return {"status": "completed", "oscillation": False, "cone_hits": 0, **changes}


@pytest.mark.parametrize("metrics, expected, text", [
    (_ok(), ("pass", None), "pass"),
    (_ok(cone_hits=None), ("pass", None), "pass"),  # a scenario without cones
    (_ok(cone_hits=math.nan), ("pass", None), "pass"),  # a table's empty cell
    (_ok(status="off-path"), ("fail", "off-path"), "fail (off-path)"),
    (_ok(status="spun", oscillation=True, cone_hits=4), ("fail", "spun"), "fail (spun)"),  # the status comes first
    (_ok(oscillation=True), ("fail", "oscillation"), "fail (oscillation)"),
    (_ok(oscillation=True, cone_hits=2), ("fail", "oscillation"), "fail (oscillation)"),  # then the limit cycle
    (_ok(cone_hits=3), ("fail", "cones"), "fail (cones: 3)"),
    ({"status": "error"}, ("fail", "error"), "fail (error)"),
    ({}, ("fail", "error"), "fail (error)"),
])
def test_rules_in_order(metrics, expected, text):
    assert vd.judge(metrics) == expected
    assert vd.label(metrics) == text


def test_a_recovery_case_must_settle():
    assert vd.judge(_ok(), settled=True) == ("pass", None)
    assert vd.judge(_ok(), settled=False) == ("fail", "not settled")
    assert vd.judge(_ok(oscillation=True), settled=False) == ("fail", "oscillation")
    assert vd.passed({**_ok(), "verdict": "fail"}) is False  # a stored verdict wins (it may have judged settling)
    assert vd.passed(_ok()) and not vd.passed(None)


def _trace(steer, e=None, x=None, y=None):
    t = np.arange(steer.size) * DT
    zero = np.zeros_like(t)
    cols = {"t": t, "lateral_error": zero + 0.01 if e is None else e, "yaw_rate": zero, "yaw_rate_ref": zero, "steer": steer,
            "heading_error": zero, "beta": zero, "ay": zero, "step_time_us": zero + 1.0}
    if x is not None:
        cols.update(x=x, y=y, yaw=zero)
    return cols


def test_a_completed_run_whose_steer_limit_cycles_fails_with_oscillation():
    t = np.arange(0.0, 20.0, DT)
    rate, amplitude = C_CLASS.max_steer_rate, math.radians(8.0)
    period = 4.0 * amplitude / rate  # a rate-limited relay: a triangle at the rate limit
    phase = (t / period) % 1.0
    steer = amplitude * np.where(phase < 0.5, 4.0 * phase - 1.0, 3.0 - 4.0 * phase)
    m = {"status": "completed", **compute_metrics(_trace(steer), vehicle=C_CLASS, control_dt=DT)}
    assert m["oscillation"] is True
    assert vd.judge(m) == ("fail", "oscillation")
    calm = {"status": "completed", **compute_metrics(_trace(0.5 * amplitude * np.sin(2 * np.pi * 0.2 * t)), vehicle=C_CLASS, control_dt=DT)}
    assert calm["oscillation"] is False and vd.judge(calm) == ("pass", None)


def test_a_completed_run_through_a_cone_fails_with_cones():
    n = 600
    x = np.linspace(0.0, 60.0, n)
    y = np.zeros(n)
    cones = {"x": np.array([30.0, 30.0, 45.0]), "y": np.array([0.5 * C_CLASS.width - 0.2, -0.5 * C_CLASS.width - 0.5, 3.0])}
    m = {"status": "completed", **compute_metrics(_trace(np.zeros(n), x=x, y=y), vehicle=C_CLASS, control_dt=DT, cones=cones)}
    assert m["cone_hits"] == 1  # the left cone of the gate lies 0.2 m inside the body; the others are clear
    assert vd.label(m) == "fail (cones: 1)"


def test_fixed_normalisers_are_the_reference_peak_yaw_rate_and_eq8_steer():
    from pathfollow.metrics.iwpei import NORM_ERROR_FLOOR, NORM_STEER_FLOOR, fixed_normalisers

    v = C_CLASS
    radius, speed = 150.0, 20.0
    wheelbase = v.cg_to_front_axle + v.cg_to_rear_axle
    cf, cr = v.friction * v.cornering_stiffness_front, v.friction * v.cornering_stiffness_rear
    understeer = v.mass / wheelbase * (v.cg_to_rear_axle / cf - v.cg_to_front_axle / cr)  # eq. 8's K
    e, d = fixed_normalisers(np.full(10, 1.0 / radius), np.full(10, speed), v)
    assert e == pytest.approx(speed / radius, rel=1e-12)
    assert d == pytest.approx(wheelbase / radius + understeer * speed**2 / radius, rel=1e-12)
    assert fixed_normalisers(np.zeros(5), np.full(5, 30.0), v) == (NORM_ERROR_FLOOR, NORM_STEER_FLOOR)


def test_iwpei_pct_is_the_same_in_two_comparisons_of_different_sets():
    from pathfollow.experiments.case import Case
    from pathfollow.experiments.compare import compare
    from pathfollow.sim.config import SimConfig

    base = Case(scenario="slalom", plant="linear-single-track", observer=None, sim=SimConfig(duration=4.0, initial_offset=0.3))
    small = {o.case.controller: o.metrics for o in compare(base, ["lqr", "stanley"]).outputs}
    large = {o.case.controller: o.metrics for o in compare(base, ["lqr", "pure-pursuit", "sta-rate"]).outputs}
    for m in (small["lqr"], large["lqr"]):
        assert m["iwpei_pct"] is not None
    assert small["lqr"]["iwpei_pct"] == large["lqr"]["iwpei_pct"]
    assert small["lqr"]["iwpei_fixed_norm_error"] == large["lqr"]["iwpei_fixed_norm_error"]
    # the shared one moves with the set (Stanley's large errors set the small set's E): the reason iwpei_pct exists
    assert small["lqr"]["iwpei_shared_pct"] < 0.6 * large["lqr"]["iwpei_shared_pct"]
    # and iwpei_pct is eq. 50 on the fixed normalisers, from the run's own integrals
    from pathfollow.metrics.iwpei import iwpei

    m = small["lqr"]
    again = 100.0 * iwpei(m["iate"], m["iape"], m["iasa"], m["duration_s"], m["iwpei_fixed_norm_error"], m["iwpei_fixed_norm_steer"])
    assert m["iwpei_pct"] == pytest.approx(again, rel=1e-12)
