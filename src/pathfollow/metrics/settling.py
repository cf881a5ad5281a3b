"""Settling figures of one run: time to settle within a band and stay, peak |e|, steer total variation.

Definitions (on the sampled trace t_0 < t_1 < ... < t_N):

- settling time within ``band``: the time from which |e| <= band holds up to the
  end of the trace. With k the last sample where |e_k| > band, it is the time at
  which e crosses the band edge on the side of e_k, linearly interpolated between
  t_k and t_{k+1}; 0 when no sample is outside the band (relative to t_0); None
  (not settled) when the last sample is outside the band. A trace can only show
  that e *stays* inside up to its end: callers judge "settled within T" with a
  trace that runs well past T.
- peak |e|: max_k |e_k|.
- steer total variation: sum_k |delta_{k+1} - delta_k| (rad), the travel of the
  steering over the run (the per-second figure is in :mod:`.tracking`).
- steer chatter of a recovery case: the steer's total variation per second over the hold
  window (the last ``hold_s`` seconds, where the error must stay settled). A car that has
  settled on a straight or a circle holds its steer: measured on the quick stability grid
  (sta-rate, LQR, Stanley, 30-120 km/h) every settled cell travels at most 0.25 deg/s there
  (sta-rate's super-twisting ripple, 0.003-0.06 deg peak to peak), while sta-rate's low-speed
  limit cycle (0.4.0: 5-7 Hz, 0.5-0.9 deg peak to peak, |e| 0.04 mm) travels 4.3-7.4 deg/s at
  10-20 km/h. ``CHATTER_TV_PER_S`` (1 deg/s) lies between, a factor of four from each; such a
  cell settles within its band, so without this figure it would pass.
"""

from __future__ import annotations

import numpy as np

from pathfollow.metrics.tracking import max_abs as peak_abs, total_variation  # the run metrics' own definitions

CHATTER_TV_PER_S = 0.017453292519943295  # rad/s (1 deg/s): steer travel per second above which a settled car chatters


def settling_time(t, error, band: float) -> float | None:
    """Time from ``t[0]`` after which |error| <= band until the end; None if never settled."""
    if not band > 0.0:
        raise ValueError(f"band must be > 0, got {band!r}")
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    if t.shape != e.shape or t.size == 0:
        raise ValueError("t and error must be non-empty and of the same length")
    outside = ~(np.abs(e) <= band)  # NaN counts as outside
    if not np.any(outside):
        return 0.0
    k = int(np.flatnonzero(outside)[-1])
    if k == e.size - 1:
        return None
    e0, e1 = e[k], e[k + 1]
    edge = band if e0 > 0.0 else -band
    if not np.isfinite(e0):
        frac = 1.0
    else:
        frac = (e0 - edge) / (e0 - e1) if e0 != e1 else 1.0
    frac = min(max(frac, 0.0), 1.0)
    return float(t[k] + frac * (t[k + 1] - t[k]) - t[0])


def hold_steer_tv_per_s(t, steer, hold_s: float) -> float | None:
    """Total variation per second of the steer over the last ``hold_s`` seconds (None: the trace is shorter)."""
    t = np.asarray(t, dtype=float)
    steer = np.asarray(steer, dtype=float)
    if t.size < 2 or not hold_s > 0.0 or t[-1] - t[0] < hold_s:
        return None
    late = t >= t[-1] - hold_s
    span = float(t[late][-1] - t[late][0])
    return total_variation(steer[late]) / span if span > 0.0 else None


def settling_metrics(t, lateral_error, steer, band: float, hold_s: float | None = None) -> dict[str, float | bool | None]:
    """The figures a stability-map cell records, keyed as in ``stability.csv``; ``hold_s``: the hold window
    of a recovery case (then ``hold_steer_tv_per_s`` and the ``steer_chatter`` flag too)."""
    e = np.asarray(lateral_error, dtype=float)
    out: dict[str, float | bool | None] = {
        "settle_time_s": settling_time(t, e, band),
        "peak_abs_lateral_error_m": peak_abs(e),
        "final_abs_lateral_error_m": float(abs(e[-1])) if e.size else None,
        "steer_tv_rad": total_variation(steer),
    }
    if hold_s is not None:
        tv = hold_steer_tv_per_s(t, steer, hold_s)
        out["hold_steer_tv_per_s"] = tv
        out["steer_chatter"] = tv is not None and tv > CHATTER_TV_PER_S
    return out
