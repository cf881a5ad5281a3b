"""Quasi-steady speed profile: a lateral-acceleration cap, then acceleration and braking passes.

The classic lap-time profile (e.g. Brayshaw & Harrison 2005):

1. v_lim(s) = min(v_max(s), sqrt(a_lat / |kappa(s)|))   (v_max: a constant or the path's own speeds);
2. forward:  v_i = min(v_lim,i, sqrt(v_{i-1}^2 + 2 a_acc ds))   (no more than the engine gives);
3. backward: v_i = min(v_i,     sqrt(v_{i+1}^2 + 2 a_dec ds))   (braking starts early enough: on a
   braking ramp v^2 = v0^2 - 2 a_dec d, the curve entered at no more than sqrt(a_lat R)).

On a loop both passes start at the slowest point, which no pass can lower. Used by the built-in
courses (``handling``, ``curvy``) and by ``--speed-profile auto`` on a user's path.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_LAT_SHARE = 0.5  # a_lat = 0.5 mu g by default: normal driving, tyres far from the limit
DEFAULT_ACCEL = 1.5  # m/s^2
DEFAULT_DECEL = 2.0  # m/s^2: comfortable braking


def speed_profile(kappa: np.ndarray, ds: float, *, v_max, lat_accel: float, accel: float, decel: float, closed: bool) -> np.ndarray:
    """The profile at the samples of ``kappa`` (spacing ``ds``); ``v_max`` a number or one value per sample (m/s)."""
    v = np.minimum(v_max, np.sqrt(lat_accel / np.maximum(np.abs(kappa), 1e-12))).astype(float)
    n = v.shape[0]
    start = int(np.argmin(v)) if closed else 0
    order = (np.arange(n) + start) % n if closed else np.arange(n)
    v2_acc, v2_dec = 2.0 * accel * ds, 2.0 * decel * ds
    prev = v[order[0]]
    for i in order[1:]:
        prev = v[i] = min(v[i], math.sqrt(prev * prev + v2_acc))
    if not closed:
        order = np.arange(n)
    nxt = v[order[0]] if closed else v[-1]
    for i in order[::-1][:-1] if closed else order[::-1][1:]:
        nxt = v[i] = min(v[i], math.sqrt(nxt * nxt + v2_dec))
    return v


def profiled(path, *, lat_accel: float, accel: float = DEFAULT_ACCEL, decel: float = DEFAULT_DECEL):
    """``path`` with the profile under its own speeds (its speed column is the upper bound)."""
    return path.with_speed(speed_profile(path.curvature, path.ds, v_max=np.asarray(path.speed), lat_accel=lat_accel, accel=accel, decel=decel,
                                         closed=path.closed))
