"""Gain conditions for the paper's STA gains, checked against hand-computed values."""

from __future__ import annotations

import json
import math

import pytest

from pathfollow.analysis.gains import format_gains_report, gains_report, k1_bound_derived, q_derived


def test_paper_gains_verdicts_by_hand():
    r = gains_report()
    json.dumps(r)
    # eq. 41 as printed: ((1.2 + 1.44 - 10)^2 - 8*1.44*5)/(4*1.2*1.2) = (54.1696 - 57.6)/5.76
    printed = (54.1696 - 57.6) / 5.76
    c = r["condition_27_41"]
    assert c["as_printed"]["bound"] == pytest.approx(printed)
    assert c["as_printed"]["k1_exceeds_bound"] and not c["as_printed"]["bound_positive"]
    assert not c["as_printed"]["satisfied"]
    # derived: ((2.64 + 10)^2 - 57.6)/5.76 = (159.7696 - 57.6)/5.76 = 17.7378
    assert c["derived"]["bound"] == pytest.approx((159.7696 - 57.6) / 5.76)
    assert not c["derived"]["satisfied"]
    # k2 = 0.5*1.2*4.5 = 2.7 vs 5
    assert r["k2_relation"]["required_k2"] == pytest.approx(2.7)
    assert not r["k2_relation"]["holds"]
    # eq. 39 as printed at sigma = 5: Q11 = 2.4 + 2*1.44*4.5 - 24 + 24 = 15.36, Q12 = 10 - 5.4 - 2.64 - 10 = -8.04
    q = r["Q_eq39"]["as_printed"]["matrix"]
    assert q[0][0] == pytest.approx(15.36) and q[0][1] == pytest.approx(-8.04) and q[1][1] == pytest.approx(2.4)
    assert 2.4 * 15.36 - 8.04**2 < 0 and not r["Q_eq39"]["as_printed"]["positive_definite"]
    # derived eq. 39 at sigma = 5: Q11 = 2*2.64*4.5 - 24 + 24 = 23.76; det = 57.024 - 64.6416 < 0
    d5 = [e for e in r["Q_eq39"]["derived"] if e["name"].endswith("+5")][0]
    assert d5["matrix"][0][0] == pytest.approx(23.76) and not d5["positive_definite"]
    assert all(not e["positive_definite"] for e in r["Q_eq39"]["derived"])
    # eq. 40 (k2 = 2.7): sigma = 0 gives [[10.8, -2.64], [-2.64, 2.4]], det = 25.92 - 6.9696 > 0
    d0 = [e for e in r["Q_eq40"]["derived"] if e["name"].endswith("+0")][0]
    assert d0["matrix"] == [[pytest.approx(10.8), pytest.approx(-2.64)], [pytest.approx(-2.64), pytest.approx(2.4)]]
    assert d0["positive_definite"] and d0["finite_time"]["available"]
    # finite-time bound by hand: P = [[2.64, -1.2], [-1.2, 1]], s0 = 1 -> V0 = 2.64
    p_lo = 0.5 * (3.64 - math.hypot(1.64, 2.4))
    p_hi = 0.5 * (3.64 + math.hypot(1.64, 2.4))
    q_lo = 0.5 * (13.2 - math.hypot(8.4, 5.28))
    eps = math.sqrt(p_lo) * q_lo / (2 * p_hi)
    assert d0["finite_time"]["t_bound_s"] == pytest.approx(2 * math.sqrt(2.64) / eps)
    # eq. 40 as printed at sigma = 5: [[34.8, -12.64], [., 2.4]] det = 83.52 - 159.77 < 0
    assert r["Q_eq40"]["as_printed"]["matrix"][0][0] == pytest.approx(34.8)
    assert not r["Q_eq40"]["as_printed"]["positive_definite"]
    # Levant with L = xi+ = 5: k2 = 5 is not > 5
    assert not r["levant"]["k2_greater_than_L"] and not r["levant"]["satisfied"]
    # Moreno-Osorio: k2 > 5 + 50/20.25 = 7.469
    assert r["moreno_osorio"]["k2_min"] == pytest.approx(5 + 50 / 20.25)
    assert not r["moreno_osorio"]["satisfied"]


def test_conditions_can_be_met():
    # k1 above the derived bound, k2 = lambda2*k1/2: eq. 40 Q is PD at sigma = xi+
    k1 = 1.1 * k1_bound_derived(1.2, 1.2, 5.0)
    q = q_derived(k1, 0.6 * k1, 1.2, 1.2, 5.0)
    assert q[0] > 0 and q[0] * q[2] - q[1] ** 2 > 0
    r = gains_report(k1=12.0, k2=20.0)
    assert r["levant"]["satisfied"] == (144.0 >= 4 * 5 * 25 / 15)
    assert r["moreno_osorio"]["satisfied"]


def test_zero_dynamics():
    zd = gains_report()["zero_dynamics"]
    assert zd["all_hurwitz"]
    # omega^2 = mu*Cr*L/Iz = 0.85*34950*2.91/1536.7
    assert zd["natural_frequency_rad_s"] == pytest.approx(math.sqrt(0.85 * 34950 * 2.91 / 1536.7))
    speeds = [row["speed_kmh"] for row in zd["speeds"]]
    assert min(speeds) == 32.5 and max(speeds) == 120.0
    zetas = [row["damping_ratio"] for row in zd["speeds"]]
    assert zetas == sorted(zetas, reverse=True) and zetas[-1] > 0.2
    assert 20.0 < zd["critical_damping_speed_kmh"] < 32.5


def test_format():
    text = format_gains_report(gains_report())
    assert "NOT satisfied" in text and "eq. 39" in text and "Zero dynamics" in text


# ----------------------------------------------------------------- sta-rate section
def test_sta_rate_conditions_by_hand():
    from pathfollow.analysis.sta_rate_gains import levant_tolerated, moreno_osorio_tolerated

    # Levant at k1 = 3, k2 = 2: 9 = 4 L (2 + L)/(2 - L) -> 4 L^2 + 17 L - 18 = 0
    assert levant_tolerated(3.0, 2.0) == pytest.approx((-17 + math.sqrt(289 + 288)) / 8, rel=1e-9)
    # Moreno-Osorio: 2 = L + 2 L^2/9 -> L = 1.5
    assert moreno_osorio_tolerated(3.0, 2.0) == pytest.approx(1.5)
    r = gains_report()["sta_rate"]
    json.dumps(r)
    assert r["levant"]["L_tolerated_with_margin"] == pytest.approx(levant_tolerated(3.0, 2.0) / 2)
    assert r["levant"]["satisfied"] and r["verdict"]
    speeds = [row["speed_kmh"] for row in r["speeds"]]
    assert speeds[0] == 10.0 and speeds[-1] == 130.0
    # 100 km/h, 0.7*0.85*g: eq. 8 steer = (L + K V^2) * a/V^2 on the c-class design model
    row = [x for x in r["speeds"] if x["speed_kmh"] == 100.0][0]
    v = 100 / 3.6
    a = 0.7 * 0.85 * 9.80665
    k_us = 1270 / 2.91 * (1.895 / (0.85 * 25750) - 1.015 / (0.85 * 34950))
    assert row["steady_steer_at_demand_rad"] == pytest.approx((2.91 + k_us * v * v) * a / (v * v), rel=1e-9)
    assert row["rate_left_for_feedback_radps"] == pytest.approx(math.radians(25) - row["steady_steer_at_demand_rad"], rel=1e-9)
    # a weaker integral gain (Km*k2 below the checked slope) is reported as not holding
    weak = gains_report(sta_rate_gains={"k2": 0.5})["sta_rate"]
    assert not weak["levant"]["satisfied"] and not weak["verdict"]
    text = format_gains_report(gains_report())
    assert "sta-rate gain conditions" in text and "HOLDS" in text
