"""Does a file's heading and curvature agree with its own x, y? (a path file with ``heading``/``kappa`` columns)

Geometry of the points, over a window of +-k points (k*h >= HALF_WINDOW_M, h the median spacing):

- heading: psi_i = atan2(y_{i+k} - y_{i-k}, x_{i+k} - x_{i-k}), the chord's direction (exactly the
  tangent's at the middle on a circle arc, O(kappa' (k h)^2) off on a clothoid);
- curvature: the window's mean, (psi_{i+k} - psi_{i-k}) / (s_{i+k} - s_{i-k}), against the mean of the
  kappa column over the same window (trapezoid): both are the heading turned per metre, so noise in
  single samples does not count, a wrong scale, sign or unit does.

Allowed: HEADING_TOL plus 5 sigma of the chord direction's own noise (sqrt(2) sigma / chord, sigma from
:func:`pathfollow.paths.fit.noise_estimate`); KAPPA_TOL plus KAPPA_REL of |kappa| plus 5 sigma of the
windowed curvature's noise. A disagreement beyond is named (column, largest value, where); the loader
then builds the path from x, y alone.
"""

from __future__ import annotations

import math

import numpy as np

HALF_WINDOW_M = 2.5  # m either side of a point
HEADING_TOL = math.radians(1.0)  # rad
KAPPA_TOL = 2e-3  # 1/m: a 500 m radius, 0.33 deg of steer on a 2.9 m wheelbase
KAPPA_REL = 0.05


def frame_disagreements(s: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray | None, kappa: np.ndarray | None) -> list[str]:
    """One sentence per column (``heading``, ``kappa``) that disagrees with the geometry of x, y; empty when both agree."""
    from pathfollow.paths.fit import noise_estimate

    n = x.size
    h = float(np.median(np.diff(s))) if n > 1 else 0.0
    k = max(1, int(math.ceil(HALF_WINDOW_M / h))) if h > 0 else 1
    if n < 2 * k + 1:
        return []
    sigma = noise_estimate(s, x, y)
    i = np.arange(k, n - k)
    dx, dy = x[i + k] - x[i - k], y[i + k] - y[i - k]
    chord = np.hypot(dx, dy)
    psi = np.unwrap(np.arctan2(dy, dx))
    out = []
    if heading is not None:
        diff = np.abs((heading[i] - psi + math.pi) % (2.0 * math.pi) - math.pi)
        allowed = HEADING_TOL + 5.0 * math.sqrt(2.0) * sigma / chord
        j = int(np.argmax(diff - allowed))
        if diff[j] > allowed[j]:
            out.append(f"column 'heading' disagrees with the direction of x, y by up to {math.degrees(diff[j]):.3g} deg at s = {s[i[j]]:.1f} m "
                       f"(allowed {math.degrees(allowed[j]):.2g} deg; heading is in radians, from the x axis)")
    if kappa is not None and i.size > 2 * k:
        a, b = i[:-2 * k], i[2 * k:]  # windows [i-k, i+k] of the chord headings: centres i[k:-k]
        mean_geo = (psi[2 * k:] - psi[:-2 * k]) / (s[b] - s[a])
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(s))))
        mean_col = (cum[b] - cum[a]) / (s[b] - s[a])
        diff = np.abs(mean_col - mean_geo)
        allowed = KAPPA_TOL + KAPPA_REL * np.abs(mean_geo) + 5.0 * 2.0 * sigma / (chord[k:-k] * (s[b] - s[a]))
        j = int(np.argmax(diff - allowed))
        if diff[j] > allowed[j]:
            at = s[i[k + j]]
            out.append(f"column 'kappa' disagrees with the curvature of x, y by up to {diff[j]:.3g} 1/m at s = {at:.1f} m "
                       f"(file {mean_col[j]:.3g}, geometry {mean_geo[j]:.3g} 1/m, each the mean over {s[b[j]] - s[a[j]]:.3g} m; allowed {allowed[j]:.2g} 1/m)")
    return out
