"""IATE/IAPE/IASA/IWPEI/Per and tracking figures on signals with closed-form integrals."""

import math

import numpy as np
import pytest

from pathfollow.errors import ValidationError
from pathfollow.metrics import iwpei as iw
from pathfollow.metrics import tracking as tr
from pathfollow.metrics.summary import compute_metrics
from pathfollow.params.vehicle import C_CLASS

T = 10.0
t = np.linspace(0.0, T, 100001)


def test_iate_of_sine():
    a, w = 0.2, 2 * math.pi  # 10 full periods: int |a sin| = a*T*2/pi
    assert iw.iate(t, a * np.sin(w * t), np.zeros_like(t)) == pytest.approx(a * T * 2 / math.pi, rel=1e-6)


def test_iape_of_constant_and_time_origin():
    c = 0.3
    assert iw.iape(t, np.full_like(t, c), 0 * t) == pytest.approx(c * T**2 / 2, rel=1e-9)
    # time counts from the first sample
    assert iw.iape(t + 100.0, np.full_like(t, c), 0 * t) == pytest.approx(c * T**2 / 2, rel=1e-9)
    # both error terms add by absolute value
    assert iw.iate(t, np.full_like(t, -0.1), np.full_like(t, 0.2)) == pytest.approx(0.3 * T)


def test_iasa():
    steer = 0.05 * np.cos(t)
    assert iw.iasa(t, steer) == pytest.approx(0.05 * np.trapezoid(np.abs(np.cos(t)), t), rel=1e-12)
    assert iw.iasa(t, np.full_like(t, -0.02)) == pytest.approx(0.2)


def test_iwpei_hand_computed():
    # IATE=2, IAPE=8, IASA=0.5, T=4, E=0.5, D=0.25, equal weights:
    # 1/3*(2/(0.5*4) + 8/(0.5*16) + 0.5/(0.25*4)) = 1/3*(1 + 1 + 0.5) = 0.8333
    assert iw.iwpei(2.0, 8.0, 0.5, 4.0, 0.5, 0.25) == pytest.approx(2.5 / 3)
    assert iw.iwpei(2.0, 8.0, 0.5, 4.0, 0.5, 0.25, (0.5, 0.25, 0.25)) == pytest.approx(0.5 + 0.25 + 0.125)
    with pytest.raises(ValidationError):
        iw.iwpei(2.0, 8.0, 0.5, 4.0, 0.5, 0.25, (0.5, 0.5, 0.5))
    with pytest.raises(ValidationError):
        iw.iwpei(2.0, 8.0, 0.5, 4.0, 0.0, 0.25)


def test_per():
    assert iw.per([0.871, 0.724, 0.575, 0.466]) == pytest.approx((0.871 - 0.466) / 0.871)
    assert iw.per([1.0]) == 0.0


def test_steer_tv_and_limits():
    tt = np.linspace(0, 2.0, 2001)
    steer = 0.1 * np.sin(2 * math.pi * tt)  # TV of 2 periods = 8 * 0.1
    assert tr.steer_tv_per_s(tt, steer) == pytest.approx(0.8 / 2.0, rel=1e-6)
    d = np.array([0.0, 0.1, 0.35, 0.35, 0.2])
    assert tr.share_at_angle_limit(d, 0.35) == pytest.approx(0.4)
    assert tr.share_at_rate_limit(np.arange(5) * 0.1, d, 2.5) == pytest.approx(0.25)
    assert tr.time_rms(tt, np.full_like(tt, -0.3)) == pytest.approx(0.3)


def _trace(n=1001, dt=0.01):
    tt = np.arange(n) * dt
    z = np.zeros(n)
    return {
        "t": tt, "x": 20 * tt, "y": z, "yaw": z, "lateral_error": 0.1 * np.ones(n), "yaw_rate": 0.02 * np.ones(n),
        "yaw_rate_ref": z, "steer": 0.05 * np.ones(n), "heading_error": 0.01 * np.sin(tt), "beta": -0.02 * np.ones(n),
        "ay": 3.0 * np.sin(tt), "step_time_us": np.where(np.arange(n) == 5, 2e4, 50.0),
    }


def test_compute_metrics_keys_and_values():
    cols = _trace()
    m = compute_metrics(cols, vehicle=C_CLASS, control_dt=0.01)
    keys = {"iate", "iape", "iasa", "iwpei", "iwpei_norm_error", "iwpei_norm_steer", "max_abs_lateral_error_m", "rms_lateral_error_m",
            "rms_heading_error_rad", "max_abs_heading_error_rad", "max_abs_beta_rad", "max_abs_ay_mps2", "steer_tv_per_s",
            "share_at_angle_limit", "share_at_rate_limit", "cone_hits", "step_time_median_us", "step_time_p99_us", "step_time_max_us",
            "step_time_total_ms", "samples_over_control_period", "duration_s"}
    assert keys <= set(m)
    assert m["duration_s"] == pytest.approx(10.0)
    assert m["iate"] == pytest.approx(1.2) and m["iape"] == pytest.approx(0.12 * 50) and m["iasa"] == pytest.approx(0.5)
    assert m["iwpei_norm_error"] == pytest.approx(0.1) and m["iwpei_norm_steer"] == pytest.approx(0.05)
    # own normalisers: 1/3*(1.2/(0.1*10) + 6/(0.1*100) + 0.5/(0.05*10)) = 1/3*(1.2 + 0.6 + 1) = 0.9333
    assert m["iwpei"] == pytest.approx(2.8 / 3)
    assert m["samples_over_control_period"] == 1 and m["step_time_max_us"] == 2e4 and m["step_time_median_us"] == 50.0
    assert m["max_abs_beta_rad"] == pytest.approx(0.02)
    for v in m.values():
        assert v is None or isinstance(v, (int, float)) and math.isfinite(v)


def test_compute_metrics_normalisers_and_none():
    cols = _trace()
    other = dict(cols, lateral_error=0.4 * np.ones(1001), steer=0.1 * np.ones(1001))
    ne, nd = iw.comparison_normalisers([cols, other])
    assert (ne, nd) == pytest.approx((0.4, 0.1))
    m = compute_metrics(cols, vehicle=C_CLASS, control_dt=0.01, norm_error=ne, norm_steer=nd)
    assert m["iwpei"] == pytest.approx((1.2 / 4 + 6 / 40 + 0.5 / 1.0) / 3)
    zero = dict(cols, lateral_error=np.zeros(1001), yaw_rate=np.zeros(1001), steer=np.zeros(1001))
    assert compute_metrics(zero, vehicle=C_CLASS, control_dt=0.01)["iwpei"] is None


def test_sorted_stats_are_numpys_median_p99_and_max_bit_for_bit():
    from pathfollow.metrics.tracking import sorted_stats

    rng = np.random.default_rng(0)
    for k in range(3000):
        n = int(rng.integers(1, 2500))
        values = rng.lognormal(1.0, 1.0, n) * (1e3 if k % 3 == 0 else 1.0)
        if k % 7 == 0:
            values = np.round(values)  # ties
        assert sorted_stats(values) == (float(np.median(values)), float(np.percentile(values, 99)), float(np.max(values)))


def test_the_first_control_sample_is_warm_up_not_compute_time():
    """Issue 29 item 8: the first call compiles (sta-rate's cold first step was 11.6 s of an otherwise
    ~us run): step-time statistics are over samples 2..N, in memory and in the streaming fold alike."""
    from pathfollow.metrics.streaming import StreamingMetrics

    cols = _trace()
    cols["step_time_us"] = np.where(np.arange(1001) == 0, 11.6e6, 50.0)
    m = compute_metrics(cols, vehicle=C_CLASS, control_dt=0.01)
    assert m["step_time_total_ms"] == pytest.approx(1000 * 50.0 / 1000.0)  # 1000 samples of 50 us, not 11.65 s
    assert m["step_time_max_us"] == 50.0 and m["samples_over_control_period"] == 0 and m["step_time_median_us"] == 50.0
    fold = StreamingMetrics(vehicle=C_CLASS, control_dt=0.01)
    for start in range(0, 1001, 300):  # chunk boundaries: the first sample of a later chunk is no warm-up
        fold.update({k: v[start:start + 300] for k, v in cols.items()})
    streamed = fold.result()
    for name in ("step_time_total_ms", "step_time_max_us", "step_time_median_us", "step_time_p99_us", "samples_over_control_period"):
        assert streamed[name] == pytest.approx(m[name], rel=1e-12), name
    one = compute_metrics({k: v[:1] for k, v in cols.items()}, vehicle=C_CLASS, control_dt=0.01)
    assert one["step_time_total_ms"] == 0.0 and one["step_time_median_us"] is None  # a one-sample run has only its warm-up
