"""``sta-rate`` under measurement latency (``latency_compensation``, on by default): the roll-forward
(sta_rate/latency.py), the delay estimate (sta_rate/delay.py), the lag estimate paired with it and the
steer-gain ratio (sta_rate/gain_ratio.py).

Truth is independent of the code under test: the kinematic integral of a constant lateral
acceleration, the linear eq. 1 integrated by scipy, the simulator's own actuator
(``steering_actuator``) behind a known delay, and a synthetic a_y of known gain.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pathfollow.controllers.sta_rate import delay as D
from pathfollow.controllers.sta_rate import gain_ratio as G
from pathfollow.controllers.sta_rate import latency as L
from pathfollow.controllers.sta_rate.law import N_PACKED, P_LAG, P_LATENCY
from pathfollow.controllers.sta_rate.params import LAW_0_4_0
from pathfollow.controllers.sta_rate.lag import LAST_COMMAND, LAST_STEER, N_SLOTS as LAG_SLOTS, SENT, SHARE, lag_step
from pathfollow.experiments.case import Case, run_case
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.integrators import steering_actuator

T, H = 0.01, 0.001
RATE, ANGLE = C_CLASS.max_steer_rate, C_CLASS.max_steer_angle
COEF = dm.coefficients(C_CLASS)
G_STEER = dm.steer_gain(COEF)
MODEL = (*COEF, G_STEER, G_STEER * C_CLASS.wheelbase)


def _buffer(commands):
    """A command ring buffer holding ``commands`` (oldest first)."""
    st = np.zeros(L.N_SLOTS)
    for c in commands:
        L.record(st, 0, c)
    return st


# ----------------------------------------------------------------- roll-forward
def test_record_keeps_the_newest_first_and_counts():
    st = _buffer([0.1 * k for k in range(1, 15)])
    assert st[L.COMMANDS] == pytest.approx(1.4) and st[L.COMMANDS + 3] == pytest.approx(1.1)
    assert st[L.COUNT] == L.N_DELAY_MAX + 1
    L.record(st, 0, math.nan)  # a non-finite command: the last finite one stands in
    assert st[L.COMMANDS] == st[L.COMMANDS + 1] == pytest.approx(1.4)


@pytest.mark.parametrize("n", [1, 3, 5])
def test_steer_with_no_change_in_flight_is_the_kinematic_integral(n):
    """Straight road, the steer held where it was read: a_y stays as measured, so e and e_dot after n
    periods are e0 + e_dot0*t + a_y*t^2/2 and e_dot0 + a_y*t (t = n*T), exactly."""
    steer, v, ay, e_dot, e = 0.01, 20.0, 0.7, 0.3, -0.2
    st = _buffer([steer] * n)
    out = L.roll_forward(MODEL, 2.0, st, 0, n, 1.0, T, ANGLE, v, steer, ay, 0.05, e_dot, e, 0.0, 0.01, 0.0)
    t = n * T
    assert out[0] == steer and out[1] == pytest.approx(ay, abs=1e-12)
    assert out[3] == pytest.approx(e_dot + ay * t, rel=1e-12)
    assert out[4] == pytest.approx(e + e_dot * t + 0.5 * ay * t * t, rel=1e-12)


def test_a_steer_ramp_in_flight_against_eq1_integrated():
    """A constant steer rate in flight (no lag): the steer now is the last command, exactly; the change
    of a_y, r and e against eq. 1 (linear, perturbation from the reading) integrated by scipy with the
    actuator's ramp (within 3 % for a_y and 5 % for r, e and e_dot over 50 ms)."""
    n, v, rate, b = 5, 25.0, 0.2, 1.7
    steer0 = 0.02
    commands = [steer0 + rate * T * (j + 1) for j in range(n)]
    st = _buffer(commands)
    out = L.roll_forward(MODEL, b, st, 0, n, 1.0, T, ANGLE, v, steer0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert out[0] == commands[-1]
    fade = v * v / (v * v + MODEL[7])

    def rhs(t, x):
        db, dr, e, e_dot = x
        bd, rd = dm.eq1_rates(*COEF, v, db, dr, rate * t)
        ay = b * fade * v * (bd + dr)
        return [bd, rd, e_dot, ay]

    sol = solve_ivp(rhs, (0.0, n * T), [0.0, 0.0, 0.0, 0.0], rtol=1e-10, atol=1e-14)
    db, dr, e, e_dot = sol.y[:, -1]
    bd, _ = dm.eq1_rates(*COEF, v, db, dr, rate * n * T)
    ay_true = b * fade * v * (bd + dr)
    assert out[1] == pytest.approx(ay_true, rel=0.03)
    assert out[2] == pytest.approx(b * fade * dr, rel=0.05)  # r: the model's response, scaled alike
    assert out[4] == pytest.approx(e, rel=0.05) and out[3] == pytest.approx(e_dot, rel=0.05)


def test_steer_now_through_a_lag_is_the_geometric_recursion():
    share, steer0 = 0.3, 0.0
    st = _buffer([0.1, 0.1, 0.1])
    assert L.steer_now(st, 0, 3, share, steer0, ANGLE) == pytest.approx(0.1 * (1 - (1 - share) ** 3), rel=1e-12)


# ----------------------------------------------------------------- delay estimate
def _packed_delay(memory=1.0, min_step=2e-4, ratio=0.5, lag_memory=0.5):
    p = np.zeros(N_PACKED)
    p[P_LAG:P_LAG + 5] = 1.0, 1.0 - T / lag_memory, min_step**2 * lag_memory / T, 0.05, 0.25 * RATE * T
    p[P_LATENCY:P_LATENCY + 5] = 1.0, 0.0, 1.0 - T / memory, min_step**2 * memory / T, ratio
    p[P_LATENCY + 11] = RATE * T
    return p


def _synthetic_loop(delay, tau, n=600, seed=3, fixed=0):
    """Commands of a random, varying steer rate through the simulator's actuator (lag tau); the
    controller reads the steer ``delay`` periods late. Returns (delay estimates, shares, old pairing's phi)."""
    rng = np.random.default_rng(seed)
    p = _packed_delay()
    p[P_LATENCY + 1] = float(fixed)
    sb, sc, sl = 0, D.N_SLOTS, D.N_SLOTS + L.N_SLOTS
    st = np.zeros(sl + LAG_SLOTS)
    st[sl + SHARE] = 1.0
    old = np.zeros(LAG_SLOTS)
    old[SHARE] = 1.0
    wheels, readings, cmd = 0.0, [0.0] * (delay + 1), 0.0
    estimates, shares, olds = [], [], []
    rate = 0.0
    for k in range(n):
        measured = readings[-1 - delay]
        share, d = D.delay_and_share(p, P_LATENCY, P_LAG, st, sb, sc, sl, False, measured)
        estimates.append(d)
        shares.append(share)
        olds.append(lag_step(p, P_LAG, old, 0, measured))
        rate = float(np.clip(rate + rng.normal(0.0, 0.05), -0.8 * RATE, 0.8 * RATE))
        cmd = float(np.clip(cmd + T * rate, -0.2, 0.2))
        L.record(st, sc, cmd)
        st[sl + LAST_COMMAND], st[sl + LAST_STEER] = cmd, measured
        old[LAST_COMMAND], old[LAST_STEER] = cmd, measured
        st[sl + SENT] = old[SENT] = 1.0
        for _ in range(10):
            wheels = steering_actuator(wheels, cmd, H, ANGLE, RATE, tau)
        readings.append(wheels)
    return np.array(estimates), np.array(shares), np.array(olds)


@pytest.mark.parametrize("delay", [0, 1, 2, 3, 5])
def test_the_delay_estimate_converges_on_a_known_delay(delay):
    est, _, _ = _synthetic_loop(delay, 0.0)
    assert np.all(est[-300:] == delay)


@pytest.mark.parametrize("delay", [1, 3])
def test_a_pure_delay_does_not_move_the_lag_estimate(delay):
    """The old pairing (each move against the last command) reads a pure delay as a lag; paired with the
    command d periods back, phi stays exactly 1."""
    est, shares, olds = _synthetic_loop(delay, 0.0)
    assert np.all(shares[-300:] == 1.0)
    assert np.median(olds[-300:]) < 0.99


@pytest.mark.parametrize("delay, tau", [(0, 0.1), (2, 0.03), (3, 0.1)])
def test_delay_and_lag_told_apart(delay, tau):
    """Delay and lag together: the delay is found and phi is the actuator's share per period."""
    est, shares, _ = _synthetic_loop(delay, tau)
    assert np.all(est[-200:] == delay)
    assert shares[-1] == pytest.approx(1.0 - (1.0 - H / tau) ** 10, rel=1e-3)


def test_a_fixed_latency_is_used_as_given():
    est, _, _ = _synthetic_loop(2, 0.0, n=100, fixed=4)
    assert np.all(est == 4)


# ----------------------------------------------------------------- steer-gain ratio
@pytest.mark.parametrize("b, expected", [(2.2, 2.2), (5.0, 3.0), (0.4, 1.0)])
def test_the_gain_ratio_finds_the_plants_gain_within_the_band(b, expected):
    rng = np.random.default_rng(4)
    st = np.zeros(G.N_SLOTS)
    st[G.RATIO] = math.sqrt(3.0)
    steer = 0.0
    for _ in range(400):
        steer += rng.normal(0.0, 1e-3)
        ay = b * 10.0 * steer + 0.5  # a_y of steer gain b * (fade*g = 10), plus a constant part
        r = G.ratio_step(st, 0, ay, steer, 10.0, 0.99, 1e-6, 4.0, 1.0, 3.0)
    assert r == pytest.approx(expected, rel=1e-6)


def test_the_gain_ratio_ignores_the_friction_limit():
    st = np.zeros(G.N_SLOTS)
    st[G.RATIO] = math.sqrt(3.0)
    for k in range(200):
        G.ratio_step(st, 0, 6.0 + 0.01 * k, 0.001 * k, 10.0, 0.99, 1e-12, 4.0, 1.0, 3.0)
    assert st[G.RATIO] == math.sqrt(3.0)


# ----------------------------------------------------------------- closed loop
def _case(scenario, gains=None, faults=()):
    return Case(scenario=scenario, controller="sta-rate", gains=gains or {}, faults=faults, vehicle=C_CLASS)


@pytest.mark.parametrize("latency", [0.01, 0.03])
def test_handling_under_latency_finds_it_and_holds(latency):
    """Dual-track, eq. 14, the observer's sideslip. Measured: the previous law (the reading taken as
    the present) limit-cycles at the rate limit from 10 ms on (18-80 % of the time); compensated, the
    delay is found and the steer stays off the rate limit. Max |e| against the run without latency: the 0.4.0
    law's +0.013 / +0.041 m at 10 / 30 ms, the default's +0.023 / +0.076 m (the path term read over a horizon
    that grows with the delay: paper-notes 5.11's price under latency)."""
    for gains, extra in (({}, 0.09), (LAW_0_4_0, 0.05)):
        plain = run_case(_case("handling", gains)).metrics
        out = run_case(_case("handling", gains, faults=(f"delay:latency={latency}",)))
        m = out.metrics
        assert m["verdict"] == "pass", m.get("verdict_reason")
        assert m["share_at_rate_limit"] < 0.01
        assert m["max_abs_lateral_error_m"] <= plain["max_abs_lateral_error_m"] + extra
        assert out.result["measurement_delay"][-1] == pytest.approx(latency)
    old = run_case(_case("handling", {"latency_compensation": False}, faults=(f"delay:latency={latency}",))).metrics
    assert old["verdict"] == "fail" and old["verdict_reason"] == "oscillation"


def test_without_a_delay_the_compensation_is_inert_bit_for_bit():
    on, off = run_case(_case("dlc-120")), run_case(_case("dlc-120", {"latency_compensation": False}))
    for column in ("steer_cmd", "steer", "lateral_error", "sigma"):
        assert np.array_equal(on.result.columns[column], off.result.columns[column])
    assert np.all(on.result.columns["measurement_delay"] == 0.0)


# ----------------------------------------------------------------- pathfollow gains: the latency loop
@pytest.mark.parametrize("b", [1.0, 2.0, 2.9])
def test_latency_loop_radius_without_delay_is_the_implicit_steps_small_signal_factor(b):
    from pathfollow.analysis.sta_rate_gains import latency_loop_radius

    assert latency_loop_radius(b, 0.0, 0, 0.0, 0.0, T, 3.0) == pytest.approx(abs(1.0 - b / 3.0), abs=1e-9)


def test_gains_report_states_the_latency_condition():
    from pathfollow.analysis.sta_rate_gains import sta_rate_report
    from pathfollow.controllers.sta_rate.params import SuperTwistingRateParams

    r = sta_rate_report()["latency"]
    assert r["satisfied"] and [row["delay_s"] for row in r["rows"]] == pytest.approx([0.0, 0.01, 0.02, 0.03])
    assert all(row["worst_radius_without_roll_forward"] > 1.0 for row in r["rows"][2:])  # 20-30 ms: unstable without it
    assert not sta_rate_report(SuperTwistingRateParams(latency_compensation=False))["latency"]["satisfied"]


@pytest.mark.parametrize("gains, vehicle", [({"latency": 0.03}, C_CLASS), ({"latency": 0.02}, C_CLASS.replace(steering_time_constant=0.1))])
def test_compiled_loop_repeats_the_python_loop_bit_for_bit_with_the_roll_forward(gains, vehicle):
    """A fixed latency rolls every reading forward (no delay fault: the compiled loop runs no faults),
    the ring buffer, the fits and the gain ratio going through the compiled loop's state."""
    from pathfollow.experiments.case import resolve
    from pathfollow.sim.config import SimConfig
    from pathfollow.sim.simulator import simulate

    def run(loop):
        r = resolve(Case(scenario="dlc-120", controller="sta-rate", gains=gains, vehicle=vehicle, sim=SimConfig(loop=loop)))
        return simulate(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle, faults=list(r.faults))

    py, cc = run("python"), run("compiled")
    assert py.status == cc.status
    for name in py.columns:
        if name != "step_time_us":
            assert np.array_equal(py.columns[name], cc.columns[name], equal_nan=True), name
    assert np.all(py.columns["measurement_delay"] == gains["latency"])


# ----------------------------------------------------------------- low-speed horizon (low_speed_horizon, on by default)
def test_low_speed_horizon_ends_the_corner_limit_cycle_at_10_kmh():
    """R = 12.5 m corner at 10 km/h: the previous horizon KM*T limit-cycles at the rate limit (12 % of the
    time, measured); stretched below V0 the steer stays off it and the corner passes."""
    params = {"radius_m": 12.5, "speed_kmh": 10.0, "transition_m": 10.0}
    new = run_case(Case(scenario="corner", scenario_params=params, controller="sta-rate")).metrics
    old = run_case(Case(scenario="corner", scenario_params=params, controller="sta-rate", gains={"low_speed_horizon": False})).metrics
    assert old["verdict"] == "fail" and old["verdict_reason"] == "oscillation"
    assert new["verdict"] == "pass" and new["share_at_rate_limit"] == 0.0 and new["max_abs_lateral_error_m"] < 0.02


def test_low_speed_horizon_is_inert_above_v0_bit_for_bit():
    on, off = run_case(_case("dlc-120")), run_case(_case("dlc-120", {"low_speed_horizon": False}))
    assert np.array_equal(on.result.columns["steer_cmd"], off.result.columns["steer_cmd"])


def test_gains_report_implicit_step_factor_at_the_transient_gain():
    """1 - 1/(fade*stretch), fade = V^2/(V^2 + g*L) with g = mu*Cf/m: >= -1 at every speed with the
    stretch; without it 1 - 1/fade (about -6.5 at 10 km/h)."""
    from pathfollow.analysis.sta_rate_gains import sta_rate_report
    from pathfollow.controllers.sta_rate.params import SuperTwistingRateParams

    rows = sta_rate_report()["speeds"]
    assert all(r["implicit_step_stable"] for r in rows)
    old = sta_rate_report(SuperTwistingRateParams(low_speed_horizon=False))["speeds"]
    v = 10.0 / 3.6
    fade = v * v / (v * v + G_STEER * C_CLASS.wheelbase)
    assert old[0]["implicit_step_worst_factor"] == pytest.approx(1.0 - 1.0 / fade, rel=1e-9) and not old[0]["implicit_step_stable"]
    assert [r["implicit_step_worst_factor"] for r in rows[3:]] == [r["implicit_step_worst_factor"] for r in old[3:]]  # 40 km/h up
