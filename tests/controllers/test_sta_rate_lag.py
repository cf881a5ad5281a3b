"""``sta-rate``'s steering-lag estimate and compensation (``lag_compensation``, on by default).

The actuator here is the simulator's own (``steering_actuator``, 10 plant steps of 1 ms per 10 ms
control period), so the closed forms are exact: with a first-order lag tau and no rate saturation
each period moves the wheels by phi = 1 - (1 - h/tau)^10 of the commanded step; with no lag the
command is reached, the estimate stays exactly 1 and the command is the law's, bit for bit; a rate
limit moves them by a fixed amount and must not read as a lag.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate.law import N_PACKED, P_LAG, S_LAG
from pathfollow.controllers.sta_rate.lag import SHARE, compensate, lag_step
from pathfollow.experiments.case import Case, run_case
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.integrators import steering_actuator

T, H = 0.01, 0.001
RATE, ANGLE = C_CLASS.max_steer_rate, C_CLASS.max_steer_angle


def _packed(memory=0.5, min_step=2e-4, share_min=0.05, move_share=0.25):
    p = np.zeros(N_PACKED)
    p[P_LAG:P_LAG + 5] = 1.0, 1.0 - T / memory, min_step**2 * memory / T, share_min, move_share * RATE * T
    return p


def _drive(tau, rate=RATE, n=400, seed=2, law_steps=None):
    """Random law steps through compensate and the simulator's actuator; returns the estimates."""
    rng = np.random.default_rng(seed)
    p, st = _packed(), np.zeros(S_LAG + 6)
    st[S_LAG + SHARE] = 1.0
    steer, shares, sent = 0.0, [], []
    for k in range(n):
        share = lag_step(p, P_LAG, st, S_LAG, steer)
        step = law_steps[k] if law_steps is not None else float(rng.uniform(-1.0, 1.0)) * RATE * T * 0.3
        law_cmd = min(max(steer + step, -ANGLE), ANGLE) if abs(steer) < 0.3 else -0.5 * steer
        cmd = compensate(st, S_LAG, law_cmd, steer, steer, share, ANGLE)
        sent.append((law_cmd, cmd))
        for _ in range(round(T / H)):
            steer = steering_actuator(steer, cmd, H, ANGLE, rate, tau)
        shares.append(share)
    return np.array(shares), sent


@pytest.mark.parametrize("tau", [0.03, 0.05, 0.1])
def test_the_estimate_is_the_actuators_share_per_period(tau):
    shares, _ = _drive(tau)
    phi = 1.0 - (1.0 - H / tau) ** 10
    assert shares[-1] == pytest.approx(phi, rel=1e-9)
    assert 0.05 < phi < 0.3  # a real lag: four to twenty times slower than commanded


def test_a_slower_actuator_is_amplified_no_more_than_one_over_the_lowest_share():
    shares, _ = _drive(0.3)  # phi = 0.033
    assert shares[-1] == 0.05


def test_no_lag_leaves_every_command_as_the_law_sent_it():
    shares, sent = _drive(0.0)
    assert np.all(shares == 1.0)
    assert all(law == cmd for law, cmd in sent)


def test_a_rate_limit_is_not_read_as_a_lag():
    """40 % of eq. 14's rate left and steps up to the whole budget: saturated moves are excluded, the
    others are reached, so the estimate stays exactly 1."""
    rng = np.random.default_rng(4)
    steps = list(rng.uniform(-1.0, 1.0, 400) * RATE * T)
    shares, sent = _drive(0.0, rate=0.4 * RATE, law_steps=steps)
    assert np.all(shares == 1.0) and all(law == cmd for law, cmd in sent)


def test_a_stuck_or_held_steer_carries_no_information():
    p, st = _packed(), np.zeros(S_LAG + 6)
    st[S_LAG + SHARE] = 1.0
    compensate(st, S_LAG, 0.002, 0.0, 0.0, 1.0, ANGLE)
    for _ in range(100):  # the wheels never move: every sample skipped
        assert lag_step(p, P_LAG, st, S_LAG, 0.0) == 1.0
        compensate(st, S_LAG, 0.002, 0.0, 0.0, 1.0, ANGLE)
    compensate(st, S_LAG, 0.002, 0.0, math.nan, 1.0, ANGLE)  # a lost measurement: the next sample is skipped
    assert lag_step(p, P_LAG, st, S_LAG, 0.0001) == 1.0


def test_compensated_command_stays_within_the_angle_limit():
    st = np.zeros(S_LAG + 6)
    assert compensate(st, S_LAG, 0.34, 0.33, 0.33, 0.1, ANGLE) == ANGLE
    assert compensate(st, S_LAG, -0.34, -0.33, -0.33, 0.1, ANGLE) == -ANGLE


def _case(scenario, gains=None, faults=(), vehicle=C_CLASS):
    return Case(scenario=scenario, controller="sta-rate", gains=gains or {}, faults=faults, vehicle=vehicle)


def test_default_on_is_bit_for_bit_the_uncompensated_law_without_a_lag():
    on, off = run_case(_case("dlc-120")), run_case(_case("dlc-120", {"lag_compensation": False}))
    for column in ("steer_cmd", "steer", "lateral_error", "sigma"):
        assert np.array_equal(on.result.columns[column], off.result.columns[column])
    assert np.all(on.result.columns["steering_lag_share"][1:] == 1.0)


@pytest.mark.parametrize("scenario, lag", [("dlc-120", 0.1), ("dlc-120", 0.2), ("handling", 0.1), ("iso3888-1", 0.2)])
def test_holds_under_the_actuator_lag_fault(scenario, lag):
    """Dual-track, eq. 14, observer's sideslip. Measured: without the compensation every one of these
    leaves the path; with it max |e| is within 3 cm of the run without a lag."""
    plain = run_case(_case(scenario)).metrics
    lagged = run_case(_case(scenario, faults=(f"actuator-lag:time_constant={lag}",))).metrics
    assert lagged["status"] == "completed", lagged["message"]
    assert lagged["max_abs_lateral_error_m"] <= plain["max_abs_lateral_error_m"] + 0.03


def test_holds_with_the_vehicles_own_steering_lag_on_the_compiled_loop():
    from pathfollow.sim.config import SimConfig

    veh = C_CLASS.replace(steering_time_constant=0.1)
    case = Case(scenario="dlc-120", controller="sta-rate", vehicle=veh, sim=SimConfig(loop="compiled"))
    out = run_case(case)
    assert out.metrics["status"] == "completed" and out.metrics["max_abs_lateral_error_m"] < 0.22
    # the trace's estimate is the actuator's share per period (10 plant steps of 1 ms)
    # the plant's actuator is the continuous lag solved exactly (sim.integrator): one period moves it 1 - exp(-T/tau)
    assert out.result["steering_lag_share"][-1] == pytest.approx(1.0 - math.exp(-0.01 / 0.1), rel=1e-6)


# ----------------------------------------------------------------- a lost sample, held (dropout)
def test_a_held_sample_steps_from_the_last_command_not_from_the_stale_steer():
    from pathfollow.paths.reference_path import ReferencePath
    from pathfollow.testing.measurements import context, measurement

    path = ReferencePath.from_curvature(np.array([0.0, 500.0]), np.array([1 / 150.0, 1 / 150.0]), 20.0)
    ctl = make_controller("sta-rate")
    ctl.reset(context(path, control_dt=T))
    m = measurement(t=1.0, vx=20.0, s=100.0, ay=1.0, lateral_error=0.2, steer=0.01)
    first = ctl.compute(m)
    held = ctl.compute(m)  # the same sample again: its time did not advance
    assert first != m.steer and held == first + T * ctl.diagnostics()[4]  # from the last command, at the law's rate
    fresh = ctl.compute(m._replace(t=1.0 + T, steer=held))
    assert abs(fresh - held) <= RATE * T * (1 + 1e-9)


@pytest.mark.parametrize("scenario, bound", [("dlc-120", 0.25), ("slalom", 0.10)])
def test_holds_when_three_samples_in_ten_are_lost(scenario, bound):
    """dropout 0.3 (each lost sample the last one held). Measured: dlc-120 0.220 m (clean 0.193), slalom 0.081 m
    (clean 0.082: the reference keeps the cones' clearance, paper-notes 5.13); the 0.4.0 law 0.210 and 0.043 m;
    stepping from the held (stale) steer gave 0.876 and 0.277 m."""
    out = run_case(_case(scenario, faults=("dropout:probability=0.3",))).metrics
    assert out["status"] == "completed" and out["max_abs_lateral_error_m"] < bound


def test_the_lag_estimate_learns_nothing_from_held_samples():
    out = run_case(_case("dlc-120", faults=("dropout", "actuator-lag")))
    assert out.metrics["status"] == "completed"
    assert out.result["steering_lag_share"][-1] == pytest.approx(1.0 - math.exp(-10 * H / 0.1), rel=1e-9)  # the exact actuator's share
