"""The MPC's online estimate of an unmodelled steering lag (controllers/mpc_lag.ActuatorLagEstimator),
against the plant's own actuator (sim/integrators.steering_actuator, eq. 14 plus a first-order lag)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.mpc_lag import ActuatorLagEstimator
from pathfollow.experiments.case import Case, run_case
from pathfollow.sim.integrators import steering_actuator

PERIOD, PLANT_DT = 0.01, 0.001
RATE, ANGLE = math.radians(25.0), math.radians(20.0)


def _estimate(tau: float, n: int = 400, seed: int = 0) -> float:
    """Drive the plant's actuator with a random command sequence, the estimator watching."""
    rng = np.random.default_rng(seed)
    est = ActuatorLagEstimator(PERIOD, RATE, 1e-4, memory=1.0)
    steer, command = 0.0, None
    for k in range(n):
        est.update(steer, command)
        command = steer + float(rng.uniform(-1.0, 1.0)) * 0.3 * RATE * PERIOD  # mostly inside the slew limit
        for _ in range(round(PERIOD / PLANT_DT)):
            steer = steering_actuator(steer, command, PLANT_DT, ANGLE, RATE, tau)
    return est.update(steer, command)


@pytest.mark.parametrize("tau", [0.03, 0.1, 0.3])
def test_the_estimate_finds_the_actuators_lag(tau):
    # the plant steps the lag by explicit Euler at 1 ms: over one period the applied steer closes the
    # factor a = (1 - h/tau)^(T/h) of its gap, not exp(-T/tau); the estimate is the tau of that a
    # (tau - h/2 to first order), found to rounding, and within h/2 of the continuous tau
    discrete = -PERIOD / (round(PERIOD / PLANT_DT) * math.log(1.0 - PLANT_DT / tau))
    assert _estimate(tau) == pytest.approx(discrete, rel=1e-6)
    assert abs(_estimate(tau) - tau) < 0.6 * PLANT_DT


def test_an_ideal_actuator_gives_exactly_no_lag():
    assert _estimate(0.0) == 0.0


def test_the_mpc_holds_under_the_default_actuator_lag_fault_only_with_the_estimate():
    case = dict(scenario="dlc-120", controller="mpc", plant="dual-track", faults=("actuator-lag",))
    with_estimate = run_case(Case(**case))
    without = run_case(Case(**case, gains={"estimate_actuator_lag": False}))
    assert with_estimate.result.status == "completed" and without.result.status != "completed"
    clean = run_case(Case(scenario="dlc-120", controller="mpc", plant="dual-track"))
    # the lag costs almost nothing once estimated (measured: max |e| 0.124 against 0.125 m)
    assert with_estimate.metrics["max_abs_lateral_error_m"] <= 1.05 * clean.metrics["max_abs_lateral_error_m"]


def test_without_a_lag_the_estimate_changes_nothing():
    base = dict(scenario="handling", controller="mpc", plant="dual-track", sim={"duration": 20.0})
    from pathfollow.sim.config import SimConfig

    base["sim"] = SimConfig(duration=20.0)
    on, off = run_case(Case(**base)), run_case(Case(**base, gains={"estimate_actuator_lag": False}))
    np.testing.assert_array_equal(on.result["steer"], off.result["steer"])
