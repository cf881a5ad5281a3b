"""The limit-cycle flag on signals whose saturation pattern is known by construction."""

import dataclasses
import math

import numpy as np

from pathfollow.metrics.oscillation import limit_cycle, reversals, saturation_side

DT = 0.01
MAX_ANGLE = math.radians(20.0)
MAX_RATE = math.radians(25.0)


def triangle(t, rate, amplitude):
    """Steer sweeping +-amplitude at constant |rate|: a rate-limited relay's output."""
    period = 4.0 * amplitude / rate
    phase = (t / period) % 1.0
    return amplitude * np.where(phase < 0.5, 4.0 * phase - 1.0, 3.0 - 4.0 * phase)


def test_rate_limited_relay_is_flagged():
    t = np.arange(0.0, 20.0, DT)
    steer = triangle(t, MAX_RATE, math.radians(10.0))  # period 1.6 s, always at the rate limit
    flag, share = limit_cycle(t, steer, MAX_ANGLE, MAX_RATE)
    assert flag
    assert share > 0.95


def test_bang_bang_between_angle_limits_is_flagged():
    t = np.arange(0.0, 12.0, DT)
    steer = MAX_ANGLE * np.sign(np.sin(2 * math.pi * t / 1.5))
    flag, share = limit_cycle(t, steer, MAX_ANGLE, math.radians(1000.0))
    assert flag and share > 0.9


def test_smooth_steering_inside_the_limits_is_not_flagged():
    t = np.arange(0.0, 30.0, DT)
    # 5 deg at 0.5 Hz: peak rate 5*pi deg/s = 15.7 deg/s < 25 deg/s
    steer = math.radians(5.0) * np.sin(2 * math.pi * 0.5 * t)
    assert limit_cycle(t, steer, MAX_ANGLE, MAX_RATE) == (False, 0.0)


def test_one_lane_change_at_the_rate_limit_is_not_flagged():
    t = np.arange(0.0, 10.0, DT)
    steer = np.zeros_like(t)
    # left, right, back to centre: three rate-limited ramps, two reversals
    for t0, target in ((2.0, 0.1), (3.0, -0.1), (5.0, 0.0)):
        k = t >= t0
        steer[k] = target
    applied = np.zeros_like(t)
    for i in range(1, t.size):
        step = np.clip(steer[i] - applied[i - 1], -MAX_RATE * DT, MAX_RATE * DT)
        applied[i] = applied[i - 1] + step
    assert reversals(saturation_side(t, applied, MAX_ANGLE, MAX_RATE)).sum() == 2
    assert limit_cycle(t, applied, MAX_ANGLE, MAX_RATE)[0] is False


def test_share_counts_only_the_oscillating_part():
    t = np.arange(0.0, 40.0, DT)
    steer = np.where(t >= 20.0, triangle(t - 20.0, MAX_RATE, math.radians(8.0)), 0.0)
    flag, share = limit_cycle(t, steer, MAX_ANGLE, MAX_RATE)
    assert flag
    # the last 20 s, plus windows that start up to (1 - min_share)*6 s earlier
    assert 0.5 <= share <= (20.0 + 0.85 * 6.0) / 40.0 + 1e-9


def test_brief_saturation_pulses_of_a_growing_oscillation_are_flagged():
    # the MPC's failure mode without a rate limit: 0.8 s period, at +-20 deg only 25 % of the time
    t = np.arange(0.0, 20.0, DT)
    steer = np.clip(1.4 * MAX_ANGLE * np.sin(2 * math.pi * t / 0.8), -MAX_ANGLE, MAX_ANGLE)
    flag, _ = limit_cycle(t, steer, MAX_ANGLE, math.radians(1000.0))
    assert flag


def test_a_few_alternating_saturations_are_not_a_limit_cycle():
    # two and a half cycles of saturation in 6 s: five reversals, one short of the threshold
    t = np.arange(0.0, 6.0, DT)
    steer = np.where(t < 2.5 * 2.0, MAX_ANGLE * np.sign(np.sin(2 * math.pi * t / 2.0)), 0.0)
    assert reversals(saturation_side(t, steer, MAX_ANGLE, MAX_RATE)).sum() == 5
    assert limit_cycle(t, steer, MAX_ANGLE, MAX_RATE)[0] is False


def test_short_or_empty_traces():
    assert limit_cycle(np.array([]), np.array([]), MAX_ANGLE, MAX_RATE) == (False, 0.0)
    t = np.arange(0.0, 1.0, DT)  # shorter than the window
    assert limit_cycle(t, triangle(t, MAX_RATE, 0.05), MAX_ANGLE, MAX_RATE) == (False, 0.0)


def test_every_run_reports_the_flag_and_a_chattering_smc_is_caught():
    """SMC's sign term with the rate limit lifted chatters between the steer limits on curvy:
    completed, yet flagged; Stanley on the same course is smooth and not flagged."""
    from pathfollow.experiments.case import Case, run_case
    from pathfollow.experiments.reproduce import apply_reading
    from pathfollow.sim.config import SimConfig

    base = apply_reading(Case(scenario="curvy", controller="smc", sim=SimConfig(duration=20.0)), "no-rate-limit")
    smc = run_case(base).metrics
    assert smc["status"] == "completed"
    assert smc["oscillation"] is True and smc["oscillation_share"] > 0.5
    stanley = run_case(dataclasses.replace(base, controller="stanley")).metrics
    assert stanley["status"] == "completed"
    assert stanley["oscillation"] is False and stanley["oscillation_share"] == 0.0


def _flag_by_definition(t, steer, max_angle, max_rate, window_s, min_share, min_reversals, tol):
    """The module docstring's definition, sample by sample and window by window in plain Python."""
    n_total = len(t)
    side = []
    for i in range(n_total):
        if abs(steer[i]) >= (1.0 - tol) * max_angle:
            side.append(math.copysign(1.0, steer[i]))
            continue
        rate = (steer[i] - steer[i - 1]) / (t[i] - t[i - 1]) if i > 0 and t[i] > t[i - 1] else 0.0
        side.append(math.copysign(1.0, rate) if abs(rate) >= (1.0 - tol) * max_rate else 0.0)
    rev, last = [], 0.0
    for s in side:
        rev.append(1 if s != 0 and last != 0 and s != last else 0)
        last = s if s != 0 else last
    n = max(2, round(window_s / float(np.median(np.diff(t)))))
    inside = [False] * n_total
    for start in range(n_total - n + 1):
        window = range(start, start + n)
        if sum(side[i] != 0 for i in window) >= min_share * n and sum(rev[i] for i in window) >= min_reversals:
            for i in window:
                inside[i] = True
    return any(inside), sum(inside) / n_total


def test_flag_and_share_equal_the_definition_window_by_window():
    """The compiled flag against the definition counted window by window, on random rate-limited
    steering with uneven time steps and a range of window settings."""
    from pathfollow.metrics.tracking import LIMIT_TOL

    rng = np.random.default_rng(4)
    flagged = 0
    for trial in range(40):
        n = int(rng.integers(50, 700))
        t = np.arange(n) * DT if trial % 3 else np.cumsum(rng.uniform(0.002, 0.02, n))
        steps = rng.choice([-1.0, 0.0, 1.0], n) * MAX_RATE * DT * rng.uniform(0.6, 1.1, n)
        steer = np.clip(np.cumsum(steps), -MAX_ANGLE, MAX_ANGLE)
        for window_s, min_share, min_rev in ((6.0, 0.15, 6), (0.5, 0.15, 2), (1.0, 0.05, 3)):
            got = limit_cycle(t, steer, MAX_ANGLE, MAX_RATE, window_s=window_s, min_share=min_share, min_reversals=min_rev)
            want = _flag_by_definition(t, steer, MAX_ANGLE, MAX_RATE, window_s, min_share, min_rev, LIMIT_TOL)
            assert got[0] is want[0] and got[1] == want[1], (trial, window_s, got, want)
            flagged += got[0]
    assert 10 < flagged < 110  # both outcomes are exercised
