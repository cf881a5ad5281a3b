"""Sustained limit cycles of the steering: the ``oscillation`` flag of a run.

A run can be ``completed`` while its steering bangs between the limits of
eq. 14: the rate-limited relay oscillation of the paper's STA behind a 25 deg/s
actuator (docs/paper-notes.md 5.5), or an MPC steering +-20 deg back and forth
once the rate limit is lifted. Such a run is not a success, and its IWPEI does
not say so. This module flags it.

Definition (ours; the paper has none). Each sample of the applied steer gets a
saturation side: the sign of the steer where |delta| >= (1 - tol)*delta_max,
else the sign of the rate where |d delta/dt| >= (1 - tol)*rate_max (the rate of
the interval that ends at the sample), else 0. A *reversal* is a saturated
sample whose side is opposite to that of the previous saturated sample. The
steer is in a sustained limit cycle over a window of ``window_s`` seconds when,
within it, the steer is saturated for at least ``min_share`` of the samples and
the side reverses at least ``min_reversals`` times (three full cycles with the
default 6, so periods up to 4 s within the default 6 s window). The run's ``oscillation`` flag is set when any window qualifies;
``oscillation_share`` is the fraction of samples inside qualifying windows.

A legitimate manoeuvre saturates in episodes of one side, or alternates a few
times (a lane change: two reversals; LQR through the slalom at the rate limit:
four in 6 s). Measured on the paper's controllers over five scenarios in both
readings of eq. 14, no completed run without a visible limit cycle exceeds four
reversals in 6 s, while SMC's chattering with the rate limit lifted reaches 44-79
and the MPC's growing +-20 deg oscillation 9-16 (saturated 13-28 % of the
window): hence six reversals and 15 %.
"""

from __future__ import annotations

import numpy as np

from pathfollow.metrics.tracking import LIMIT_TOL  # the same 'at the limit' as share_at_*_limit

WINDOW_S = 6.0
MIN_SHARE = 0.15
MIN_REVERSALS = 6


def saturation_side(t, steer, max_angle: float, max_rate: float, tol: float = LIMIT_TOL) -> np.ndarray:
    """Per sample: +1/-1 when the steer is at its angle or rate limit on that side, else 0."""
    t = np.asarray(t, dtype=float)
    d = np.asarray(steer, dtype=float)
    side = np.zeros(d.shape)
    if d.size == 0:
        return side
    if d.size > 1:
        dt = np.diff(t)
        dd = np.diff(d)
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = np.where(dt > 0, dd / np.where(dt > 0, dt, 1.0), 0.0)
        at_rate = np.abs(rate) >= (1.0 - tol) * max_rate
        side[1:] = np.where(at_rate, np.sign(rate), 0.0)
    at_angle = np.abs(d) >= (1.0 - tol) * max_angle
    side = np.where(at_angle, np.sign(d), side)
    return side


def reversals(side: np.ndarray) -> np.ndarray:
    """1.0 at each saturated sample whose side is opposite to the previous saturated one."""
    side = np.asarray(side, dtype=float)
    rev = np.zeros(side.shape)
    idx = np.flatnonzero(side)
    if idx.size > 1:
        s = side[idx]
        flips = s[1:] != s[:-1]
        rev[idx[1:][flips]] = 1.0
    return rev


def limit_cycle(t, steer, max_angle: float, max_rate: float, *, window_s: float = WINDOW_S, min_share: float = MIN_SHARE,
                min_reversals: int = MIN_REVERSALS, tol: float = LIMIT_TOL) -> tuple[bool, float]:
    """(oscillation flag, share of samples inside qualifying windows) of an applied-steer trace."""
    t = np.asarray(t, dtype=float)
    n_total = t.size
    if n_total < 2 or t[-1] <= t[0]:
        return False, 0.0
    side = saturation_side(t, steer, max_angle, max_rate, tol)
    return limit_cycle_of_side(t, side, window_s=window_s, min_share=min_share, min_reversals=min_reversals)


def limit_cycle_of_side(t, side, *, window_s: float = WINDOW_S, min_share: float = MIN_SHARE, min_reversals: int = MIN_REVERSALS) -> tuple[bool, float]:
    """:func:`limit_cycle` from the per-sample saturation side (a streamed run keeps only t and the side)."""
    t = np.asarray(t, dtype=float)
    n_total = t.size
    if n_total < 2 or t[-1] <= t[0]:
        return False, 0.0
    dt = float(np.median(np.diff(t)))
    n = max(2, int(round(window_s / dt)))
    if n > n_total:
        return False, 0.0
    # integer window counts (exact, and a quarter of float64 memory on a long streamed run)
    side = np.asarray(side)
    sat = np.zeros(n_total + 1, dtype=np.int32)
    np.cumsum(side != 0, out=sat[1:])
    idx = np.flatnonzero(side)
    rev = np.zeros(n_total + 1, dtype=np.int32)
    if idx.size > 1:
        s = side[idx]
        rev[idx[1:][s[1:] != s[:-1]] + 1] = 1
    np.cumsum(rev, out=rev)
    sat_w = sat[n:] - sat[:-n]  # window starting at sample i covers i..i+n-1
    del sat
    rev_w = rev[n:] - rev[:-n]
    del rev
    hit = (sat_w >= min_share * n) & (rev_w >= min_reversals)
    del sat_w, rev_w
    if not np.any(hit):
        return False, 0.0
    covered = np.zeros(n_total + 1, dtype=np.int32)
    starts = np.flatnonzero(hit)
    np.add.at(covered, starts, 1)
    np.add.at(covered, starts + n, -1)
    inside = np.cumsum(covered)[:n_total] > 0
    return True, float(np.mean(inside))
