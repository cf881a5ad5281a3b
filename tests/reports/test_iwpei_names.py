"""Issue 11 item 7: the run's own IWPEI and a comparison's shared IWPEI have different names, one unit (%)."""

from __future__ import annotations

import numpy as np
import pytest

from pathfollow.metrics import iwpei as iw
from pathfollow.metrics.summary import compute_metrics, renormalise
from pathfollow.params.vehicle import C_CLASS


def _trace(amp, steer, n=1001, dt=0.01):
    t = np.arange(n) * dt
    z = np.zeros(n)
    return {"t": t, "x": 20 * t, "y": z, "yaw": z, "lateral_error": amp * np.sin(t), "yaw_rate": z, "yaw_rate_ref": z,
            "steer": steer * np.ones(n), "heading_error": z, "beta": z, "ay": z, "step_time_us": np.full(n, 10.0)}


def test_own_and_shared_iwpei_by_hand():
    # e = amp*sin(t) on 0..10 s, steer constant: IATE and IAPE by adaptive quadrature, IASA = 10*steer
    from scipy.integrate import quad

    a, b = _trace(0.1, 0.02), _trace(0.4, 0.05)
    ma = compute_metrics(a, vehicle=C_CLASS, control_dt=0.01)
    T = 10.0
    kinks = [np.pi, 2 * np.pi, 3 * np.pi]
    iate = 0.1 * quad(lambda t: abs(np.sin(t)), 0, T, points=kinks)[0]
    iape = 0.1 * quad(lambda t: t * abs(np.sin(t)), 0, T, points=kinks)[0]
    e_own, d_own = 0.1 * np.max(np.abs(np.sin(a["t"]))), 0.02
    own = 100 / 3 * (iate / (e_own * T) + iape / (e_own * T**2) + 10 * 0.02 / (d_own * T))
    assert ma["iwpei_own_pct"] == pytest.approx(own, rel=1e-4)
    assert ma["iwpei"] == pytest.approx(own / 100, rel=1e-4)  # the contract key: a fraction, same normalisers
    assert ma["iwpei_own_norm_error"] == pytest.approx(e_own) and ma["iwpei_own_norm_steer"] == pytest.approx(d_own)
    assert ma["iwpei_shared_pct"] is None  # no comparison, no shared value
    ne, nd = iw.comparison_normalisers([a, b])
    assert (ne, nd) == pytest.approx((0.4 * e_own / 0.1, 0.05))
    shared = renormalise(ma, ne, nd)
    expect = 100 / 3 * (iate / (ne * T) + iape / (ne * T**2) + 10 * 0.02 / (nd * T))
    assert shared["iwpei_shared_pct"] == pytest.approx(expect, rel=1e-4) and shared["iwpei"] == pytest.approx(expect / 100, rel=1e-4)
    assert shared["iwpei_own_pct"] == ma["iwpei_own_pct"]  # never rescaled
    assert shared["iwpei_norm_error"] == ne and shared["iwpei_norm_steer"] == nd
    assert expect < own / 3  # the run with 4x smaller errors looks 4x better on the shared normaliser


def test_a_run_records_which_normalisers_its_iwpei_holds(tmp_path):
    from pathfollow.experiments.case import Case, run_case
    from pathfollow.experiments.compare import rescore
    from pathfollow.sim.config import SimConfig

    case = Case(scenario="straight", controller="stanley", plant="linear-single-track", sim=SimConfig(duration=3.0, initial_offset=0.5))
    o = run_case(case)
    assert o.metrics["iwpei_normalisation"] == "own" and o.metrics["iwpei_own_pct"] == pytest.approx(100 * o.metrics["iwpei"])
    rescore([o], 2 * o.metrics["iwpei_own_norm_error"], 2 * o.metrics["iwpei_own_norm_steer"])
    assert o.metrics["iwpei_normalisation"] == "shared"
    assert o.metrics["iwpei_shared_pct"] == pytest.approx(o.metrics["iwpei_own_pct"] / 2, rel=1e-9)  # eq. 50 is 1/E and 1/D in each term
