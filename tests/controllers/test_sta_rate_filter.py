"""``sta-rate``'s measurement filter (``filter_time_ay``, ``filter_time_error``; off by default).

Against closed forms: a first-order blend x_f = (1 - g)*x_pred + g*x of white noise of standard
deviation n has standard deviation n*sqrt(g/(2 - g)); a step the prediction does not explain
decays as (1 - g)^k; what the prediction explains (a ramp of e with its rate, an a_y following the
steer rate at the design gain) passes without lag. Then the closed loop under the default
sensor-noise fault, where the filter is meant to help.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.controllers.sta_rate.law import S_MEASUREMENT_FILTER
from pathfollow.controllers.sta_rate.filter import LAST_RATE, N_SLOTS, blend_gain, filter_step
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, run_case

DT = 0.01
SLOT = S_MEASUREMENT_FILTER


def _run(samples, gain_ay, gain_error, steer_gain=50.0, rate=0.0, curvature=0.0, v=20.0):
    st = np.zeros(SLOT + N_SLOTS)
    out = []
    for ay, e_dot, e in samples:
        st[SLOT + LAST_RATE] = rate
        out.append(filter_step(st, SLOT, gain_ay, gain_error, DT, steer_gain, ay, e_dot, e, curvature, v))
    return np.array(out)


def test_blend_gain_is_the_sampled_first_order_pole():
    assert blend_gain(DT, 0.0) == 1.0
    assert blend_gain(DT, 0.02) == pytest.approx(1.0 - math.exp(-0.5))


@pytest.mark.parametrize("tau", [0.02, 0.05, 0.2])
def test_white_noise_standard_deviation_matches_the_closed_form(tau):
    rng = np.random.default_rng(11)
    n = 200_000
    g = blend_gain(DT, tau)
    noise = rng.standard_normal((n, 2))
    # a_y alone (e, e_dot unfiltered), then e_dot alone (a_y exactly 0, so its prediction is exact)
    ay = _run(zip(0.1 * noise[:, 0], np.zeros(n), np.zeros(n)), g, 1.0)
    ed = _run(zip(np.zeros(n), 0.02 * noise[:, 1], np.zeros(n)), 1.0, g)
    expected = math.sqrt(g / (2.0 - g))
    assert np.std(ay[1000:, 0]) / 0.1 == pytest.approx(expected, rel=0.02)
    assert np.std(ed[1000:, 1]) / 0.02 == pytest.approx(expected, rel=0.02)
    assert np.array_equal(ay[:, 1], np.zeros(n)) and np.array_equal(ed[:, 0], np.zeros(n))


def test_an_unexplained_step_decays_geometrically():
    g = blend_gain(DT, 0.05)
    out = _run([(0.0, 0.0, 0.0)] + [(1.0, 0.0, 0.0)] * 50, g, 1.0)
    k = np.arange(1, 51)
    assert np.allclose(out[1:, 0], 1.0 - (1.0 - g) ** k, rtol=0, atol=1e-14)


def test_what_the_prediction_explains_passes_without_lag():
    g = blend_gain(DT, 0.1)
    t = DT * np.arange(300)
    # e ramps at its measured rate (a_y = rho*V^2: e_ddot = 0)
    v, kappa = 20.0, 1 / 200.0
    ramp = _run(zip(np.full(300, kappa * v * v), np.full(300, 0.3), 0.5 + 0.3 * t), 1.0, g, curvature=kappa, v=v)
    assert np.allclose(ramp[:, 2], 0.5 + 0.3 * t, rtol=0, atol=1e-12)
    assert np.allclose(ramp[:, 1], 0.3, rtol=0, atol=1e-12)
    # a_y follows the last steer rate at the design gain
    gain, rate = 47.0, 0.2
    follow = _run(zip(gain * rate * t, np.zeros(300), np.zeros(300)), g, 1.0, steer_gain=gain, rate=rate)
    assert np.allclose(follow[:, 0], gain * rate * t, rtol=0, atol=1e-12)


def test_non_finite_measurement_passes_through_and_restarts_the_filter():
    g = blend_gain(DT, 0.05)
    out = _run([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (math.nan, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 0.0, 0.0)], g, 1.0)
    assert out[1, 0] == pytest.approx(g) and math.isnan(out[2, 0])
    assert out[3, 0] == 2.0 and out[4, 0] == 2.0  # restarted at the measurement, then steady


@pytest.mark.parametrize("field", ["filter_time_ay", "filter_time_error"])
def test_time_constants_validated(field):
    with pytest.raises(ValidationError, match=field):
        make_controller("sta-rate", {field: -0.01})
    assert make_controller("sta-rate").params.filter_time_ay == 0.0  # off by default


def test_filter_lowers_the_noise_driven_steer_activity_on_the_handling_course():
    """Default sensor-noise fault, dual-track, eq. 14, observer's sideslip: with the filter the steer's
    total variation falls by a quarter or more (measured: 0.0758 -> 0.0501 rad/s) and the run tracks no worse
    (0.084 -> 0.071 m); with both time constants 0 the trace is the unfiltered one, bit for bit."""
    def case(gains):
        return Case(scenario="handling", controller="sta-rate", faults=("sensor-noise",), gains=gains)

    plain, off, on = (run_case(case(g)) for g in ({}, {"filter_time_ay": 0.0, "filter_time_error": 0.0},
                                                   {"filter_time_ay": 0.02, "filter_time_error": 0.05}))
    assert np.array_equal(plain.result.columns["steer_cmd"], off.result.columns["steer_cmd"])
    assert on.metrics["status"] == "completed"
    assert on.metrics["steer_tv_per_s"] <= 0.75 * plain.metrics["steer_tv_per_s"]
    assert on.metrics["max_abs_lateral_error_m"] <= plain.metrics["max_abs_lateral_error_m"]
    steer, cmd = on.result.columns["steer"], on.result.columns["steer_cmd"]
    assert np.max(np.abs(cmd - steer)) <= make_controller("sta-rate").params.rate_budget * math.radians(25.0) * DT * (1 + 1e-9)
