"""Can a car drive this path? Curvature against the steering's reach, and a smoothing.

Kinematic bounds of a car with wheelbase L, steering angle limit delta_max and rate
limit delta_dot_max (small slip angles; understeer only makes them harder):

- reach: |kappa| <= tan(delta_max) / L  (the tightest circle the steering can hold);
- jump: a curvature that changes along the path needs a steer rate L * |dkappa/ds| * V
  (from delta = atan(L kappa), d delta/dt ~ L dkappa/ds V); above delta_dot_max the
  steering cannot follow (a heading kink is the extreme case: a spike of kappa);
- grip: V^2 |kappa| <= mu g.

:func:`smooth_path` fits a smoothing spline to x(s), y(s) and picks the most smoothing
whose points stay within ``tolerance`` of their original positions (pointwise, at
the same arc length: an upper bound on the distance between the two curves); the fit
itself is :mod:`pathfollow.paths.fit`'s.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from pathfollow.errors import ValidationError

GRAVITY = 9.81


class PathWarning(UserWarning):
    """A path the car cannot follow as drawn (one warning per kind, naming the arc length)."""


def _spans(mask: np.ndarray, s: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) arc lengths of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    return [(float(s[a]), float(s[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def _where(spans: list[tuple[float, float]]) -> str:
    first = spans[0]
    at = f"s = {first[0]:.1f} m" if first[1] - first[0] < 0.05 else f"s = {first[0]:.1f}-{first[1]:.1f} m"
    more = f" and {len(spans) - 1} more place{'s' if len(spans) > 2 else ''}" if len(spans) > 1 else ""
    return at + more


def undrivable(path: Any, vehicle: Any) -> list[str]:
    """One sentence per bound the path breaks (empty when it is drivable), naming the arc length."""
    s = np.arange(path.n_points) * path.ds
    kappa = np.asarray(path.curvature)
    speed = np.asarray(path.speed)
    wheelbase = vehicle.cg_to_front_axle + vehicle.cg_to_rear_axle
    reach = math.tan(vehicle.max_steer_angle) / wheelbase
    out = []
    over = np.abs(kappa) > reach
    if over.any():
        i = int(np.argmax(np.abs(kappa)))
        out.append(f"path curvature reaches {abs(kappa[i]):.3g} 1/m at s = {s[i]:.1f} m (over {_where(_spans(over, s))}); "
                   f"the steering reaches {reach:.3g} 1/m (tan({math.degrees(vehicle.max_steer_angle):.4g} deg) / {wheelbase:.3g} m wheelbase)")
    rate = wheelbase * np.abs(np.gradient(kappa, path.ds)) * speed
    fast = rate > vehicle.max_steer_rate
    if fast.any():
        i = int(np.argmax(rate))
        out.append(f"path curvature jumps at s = {s[i]:.1f} m (over {_where(_spans(fast, s))}): following it needs a steer rate of "
                   f"{math.degrees(rate[i]):.4g} deg/s at {speed[i] * 3.6:.4g} km/h, the limit is {math.degrees(vehicle.max_steer_rate):.4g} deg/s")
    ay = speed**2 * np.abs(kappa)
    slip = ay > vehicle.friction * GRAVITY
    if slip.any():
        i = int(np.argmax(ay))
        out.append(f"path needs {ay[i]:.3g} m/s^2 of lateral acceleration at s = {s[i]:.1f} m (over {_where(_spans(slip, s))}), "
                   f"more than mu g = {vehicle.friction * GRAVITY:.3g} m/s^2")
    return out


def warn_undrivable(path: Any, vehicle: Any) -> None:
    for text in undrivable(path, vehicle):
        warnings.warn(PathWarning(f"{path.name}: {text}; --smooth-path TOL_M may help"), stacklevel=2)


def smooth_path(path: Any, tolerance: float) -> Any:
    """``path`` smoothed as much as it can be while no point moves more than ``tolerance`` (m): the fit of
    :mod:`pathfollow.paths.fit` on the path's samples 0.5 m apart (a path file is fitted on its own points instead)."""
    from pathfollow.paths.builders import sample_splines
    from pathfollow.paths.fit import PathFit, fit_splines

    if isinstance(tolerance, bool) or not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ValidationError("--smooth-path", tolerance, "tolerance must be a finite distance > 0 m")
    if path.closed:
        raise ValidationError("--smooth-path", path.name, "smoothing a closed path is not supported; smooth it before saving")
    step = max(path.ds, 0.5)  # fit on samples 0.5 m apart: enough for a car, cheap to fit
    n = max(4, int(round(path.length / step)) + 1)
    s = np.linspace(0.0, path.length, n)
    x, y = path.position(s)
    speed = np.interp(s, np.arange(path.n_points) * path.ds, path.speed)
    fitted = fit_splines(s, np.asarray(x, dtype=float), np.asarray(y, dtype=float), float(tolerance))
    if fitted is None:
        raise ValidationError("--smooth-path", tolerance, "tolerance too small for the path's sampling; give a larger one")
    sx, sy, dev = fitted
    smoothed = sample_splines(type(path), sx, sy, float(s[-1]), s, speed, closed=False, ds=path.ds, name=path.name)
    import dataclasses

    info = PathFit(float(tolerance), "given", 0.0, float(dev.max()), float(np.sqrt(np.mean(dev**2))), int(n), float(step))
    return dataclasses.replace(smoothed, fit=info)
