"""``sta-rate``'s design-model drift faded out of the command below V0 (option ``low_speed_drift``; paper-notes
5.16): the drift's share of the command is the printed one times V^4/(V^4 + (g*L)^2) (g the design model's steer
gain), within 1.1 % of it from 80 km/h and under 3 % at 10 km/h; off, the command is the previous law's; in closed loop at 10 km/h with the true
sideslip the law no longer limit-cycles through it."""

from __future__ import annotations

import math

import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.experiments.case import Case, run_case
from pathfollow.models import design_model as dm
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.config import SimConfig
from pathfollow.testing import context, measurement

G_L = dm.steer_gain(dm.coefficients(C_CLASS)) * C_CLASS.wheelbase  # V0^2 = g*L, g the design steer gain (50 m^2/s^2)


def _command(speed, **gains):
    """One command from rest of the integral, on a straight, with sideslip and yaw rate that make the drift nonzero
    and small enough that no limit binds; the reference and the latency compensation off (plain law)."""
    ctl = make_controller("sta-rate", {"feasible_reference": False, "latency_compensation": False, "lag_compensation": False, **gains})
    ctl.reset(context(control_dt=0.01))
    return ctl.compute(measurement(t=0.0, vx=speed, beta=0.004, yaw_rate=0.01, ay=0.05, steer=0.001, lateral_error=0.002))


@pytest.mark.parametrize("kmh", [10.0, 20.0, 30.0, 60.0, 80.0, 120.0])
def test_the_drifts_share_of_the_command_is_faded_by_v4_over_v4_plus_gl2(kmh):
    v = kmh / 3.6
    factor = v**4 / (v**4 + G_L**2)
    on = _command(v, model_drift=1.0) - _command(v, model_drift=0.0)
    off = _command(v, model_drift=1.0, low_speed_drift=False) - _command(v, model_drift=0.0, low_speed_drift=False)
    assert abs(off) > 1e-6  # the drift moves the command
    assert on == pytest.approx(factor * off, rel=1e-6, abs=1e-12)
    if kmh >= 80.0:
        assert factor > 0.989
    if kmh <= 10.0:
        assert factor < 0.03


def test_off_it_is_the_previous_law_and_without_drift_nothing_changes():
    for v in (3.0, 25.0):
        assert _command(v, model_drift=0.0) == _command(v, model_drift=0.0, low_speed_drift=False)


def test_at_walking_pace_with_the_true_sideslip_the_law_holds_where_it_limit_cycled():
    """A 10 m corner at 10 km/h (certify's low-speed cell), dual-track, eq. 14, the true sideslip (what a sideslip
    estimate that follows the car gives): the drift faded once limit-cycles the steer most of the run; faded out of
    the command it passes."""
    def run(gains):
        return run_case(Case(scenario="corner", scenario_params={"radius_m": 10.0, "speed_kmh": 10.0, "transition_m": 10.0},
                             controller="sta-rate", gains=gains, sim=SimConfig(use_true_beta=True))).metrics

    on, off = run({}), run({"low_speed_drift": False})
    assert off["oscillation"] and off["oscillation_share"] > 0.5
    assert on["verdict"] == "pass" and not on["oscillation"] and on["max_abs_lateral_error_m"] < 0.03
    assert math.isfinite(on["steer_tv_per_s"])
