"""Measured points read as a road: their noise, and a smoothing fit that keeps within a tolerance.

Maps and GPS logs give points with rounding and position noise; a spline *through* them turns
2 cm of noise at 1 m spacing into curvature spikes of 0.35 1/m. The default path loader therefore
fits a smoothing spline and says how far it moved the points (paper-notes 2.1).

**Noise.** Each interior point against the cubic through its two neighbours on either side
(Lagrange in chord length u): r_i = p_i - sum_j w_ij p_j, j in {i-2, i-1, i+1, i+2}. A smooth
curve leaves r = O(h^4 p''''), noise moving a point along the road moves its chord length
with it and is absorbed, so |r_i| is the normal part: independent noise of deviation sigma per
coordinate gives var(r_i) = sigma^2 (1 + sum_j w_ij^2) (at uniform spacing r is the fourth difference / 6, the
second difference of the second differences, var 70/36 sigma^2). The plain second difference holds
kappa h^2 (0.5 m on a 50 m bend sampled every 5 m) and would read every bend as noise. Estimate:
sigma = 1.4826 median(|r_i| / sqrt(1 + sum_j w_ij^2)) (the median ignores
the few points at a real corner, e.g. a drawn kink).

**Tolerance** (when not given): tol = clip(sigma sqrt(2 ln(100 n)), TOL_FLOOR, TOL_CAP). A point's
normal distance from the true road is |N(0, sigma)|, so P(max over n points > tol) <= 2 n Phi(-tol /
sigma) < 1/100: the true road itself keeps the tolerance.

**Fit.** Per coordinate the penalised cubic spline (Reinsch; scipy ``make_smoothing_spline``)
minimising sum_i |p_i - f(u_i)|^2 + lam int |f''(u)|^2 du, with the largest lam whose deviation
max_i |f(u_i) - p_i| stays within tol (bisection on log10 lam: the most smoothing the tolerance
allows). Curvature from the fit: kappa = (x' y'' - y' x'') / (x'^2 + y'^2)^1.5. A closed path is
fitted on the points padded periodically (a quarter of the loop either side) and sampled over
one period.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from pathfollow.errors import ValidationError

TOL_FLOOR = 5e-4  # m: no fit is asked to come closer (clean files: nothing a car can feel is moved)
TOL_CAP = 0.5  # m: noisier points than this need a tolerance given explicitly
NOISY_CURVATURE = 1e-4  # 1/m: the curvature noise sigma sqrt(6) / h^2 of a spline through the points above which the loader says so
LOG_LAM = (-6.0, 9.0)  # log10 of lam (m^3): interpolation .. a straight line
BISECTIONS = 14  # 15 decades / 2^14: lam to 0.1 %


@dataclass(frozen=True)
class PathFit:
    """What the loader did to the points: the tolerance, how it was chosen, and the deviations it reached."""

    tolerance_m: float
    chosen: str  # "data" (from the noise estimate), "given" (explicit), "exact" (interpolated, no fit)
    noise_m: float  # estimated noise per coordinate
    max_deviation_m: float
    rms_deviation_m: float
    points: int
    spacing_m: float  # median point spacing

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    def summary(self) -> str:
        how = {"data": "chosen from the noise", "given": "given", "exact": "none: points taken as given"}[self.chosen]
        return (f"fit within {_mm(self.tolerance_m)} ({how}) of {self.points} points: max deviation {_mm(self.max_deviation_m)}, "
                f"rms {_mm(self.rms_deviation_m)}")


def _mm(value: float) -> str:
    return f"{value * 100:.3g} cm" if value >= 0.01 else f"{value * 1000:.3g} mm"


def chord(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))))


def noise_estimate(u: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """sigma per coordinate from the residuals of each point against the cubic through its four neighbours."""
    n = u.size
    if n < 7:
        return 0.0
    i = np.arange(2, n - 2)
    nb = np.stack([i - 2, i - 1, i + 1, i + 2])  # (4, m)
    un, ui = u[nb], u[i]
    w = np.ones_like(un)
    for a in range(4):  # Lagrange weights at u_i of the cubic through the four neighbours
        for b in range(4):
            if a != b:
                w[a] *= (ui - un[b]) / (un[a] - un[b])
    scale = np.sqrt(1.0 + np.sum(w * w, axis=0))
    rx = x[i] - np.sum(w * x[nb], axis=0)
    ry = y[i] - np.sum(w * y[nb], axis=0)
    # the chord parameter follows a point moved along the road, so only the normal part of the noise is left
    return float(1.4826 * np.median(np.hypot(rx, ry) / scale))


def data_tolerance(sigma: float, n: int) -> float:
    return float(min(TOL_CAP, max(TOL_FLOOR, sigma * math.sqrt(2.0 * math.log(100.0 * max(n, 2))))))


def fit_splines(u: np.ndarray, x: np.ndarray, y: np.ndarray, tolerance: float, *, closed: bool = False):
    """(sx, sy, deviations at the points): the smoothest splines of x(u), y(u) within ``tolerance``; None if even
    the least smoothing leaves a point further off (the tolerance is below the points' own precision)."""
    from scipy.interpolate import BSpline, make_smoothing_spline

    n = u.size
    if closed:  # periodic padding: a quarter of the loop (at least 8 points) either side
        period = u[-1] + math.hypot(x[0] - x[-1], y[0] - y[-1])
        m = min(n, max(8, n // 4))
        uf = np.concatenate((u[-m:] - period, u, u[:m] + period))
        xy = np.column_stack((np.concatenate((x[-m:], x, x[:m])), np.concatenate((y[-m:], y, y[:m]))))
        keep = slice(m, m + n)
    else:
        uf, xy, keep = u, np.column_stack((x, y)), slice(0, n)

    def fit(log_lam: float):
        spline = make_smoothing_spline(uf, xy, lam=10.0**log_lam)
        dev = np.hypot(*(spline(u) - xy[keep]).T)
        return spline, dev

    lo, hi = LOG_LAM
    best = fit(lo)
    if float(best[1].max()) > tolerance:
        return None
    top = fit(hi)
    if float(top[1].max()) <= tolerance:
        best, lo = top, hi
    else:
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            trial = fit(mid)
            if float(trial[1].max()) <= tolerance:
                lo, best = mid, trial
            else:
                hi = mid
    spline, dev = best
    c = np.asarray(spline.c)
    return BSpline(spline.t, c[:, 0], spline.k), BSpline(spline.t, c[:, 1], spline.k), dev


def fit_points(cls, x, y, speed, *, closed: bool, ds: float, name: str, tolerance: float | None = None, source: str | None = None):
    """The path of measured points: a smoothing fit within ``tolerance`` (None: chosen from the data), or, with
    ``tolerance == 0``, the interpolating spline through them (points as given). A note (PathFileWarning) says
    when the points are noisy: how noisy, and what the fit did."""
    from pathfollow.paths.builders import PathFileWarning, float_array, sample_splines, spline_waypoints, validate_waypoints, check_builder_options, speed_array

    check_builder_options(closed, ds, name)
    x = float_array("waypoints.x", x)
    y = float_array("waypoints.y", y)
    validate_waypoints(x, y, closed)
    if tolerance is not None and not (isinstance(tolerance, (int, float)) and not isinstance(tolerance, bool) and math.isfinite(tolerance) and tolerance >= 0):
        raise ValidationError("path_smoothing", tolerance, "tolerance must be a finite distance >= 0 m (0: the points as given)")
    sp = speed_array(speed, x.size)
    if closed and math.hypot(x[-1] - x[0], y[-1] - y[0]) < 1e-6:
        x, y, sp = x[:-1], y[:-1], sp[:-1]
    u = chord(x, y)
    sigma = noise_estimate(u, x, y)
    spacing = float(np.median(np.diff(u)))
    label = source or name
    if tolerance == 0 or x.size < 5:  # the smoothing spline needs 5 points; fewer are taken as given
        path = spline_waypoints(cls, x, y, sp, closed=closed, ds=ds, name=name)
        return _with_fit(path, PathFit(0.0, "exact", sigma, 0.0, 0.0, int(x.size), spacing))
    chosen = "data" if tolerance is None else "given"
    tol = data_tolerance(sigma, x.size) if tolerance is None else float(tolerance)
    fitted = fit_splines(u, x, y, tol, closed=closed)
    if fitted is None:
        if chosen == "given":
            raise ValidationError("--smooth-path", tolerance, f"tolerance too small for {label}'s own precision; give a larger one (or 0: the points as given)")
        path = spline_waypoints(cls, x, y, sp, closed=closed, ds=ds, name=name)
        return _with_fit(path, PathFit(0.0, "exact", sigma, 0.0, 0.0, int(x.size), spacing))
    sx, sy, dev = fitted
    info = PathFit(tol, chosen, sigma, float(dev.max()), float(np.sqrt(np.mean(dev**2))), int(x.size), spacing)
    kappa_noise = sigma * math.sqrt(6.0) / spacing**2
    if kappa_noise > NOISY_CURVATURE:
        warnings.warn(PathFileWarning(
            f"{label}: the points are noisy (about {_mm(sigma)} per coordinate at {spacing:.3g} m spacing: curvature noise "
            f"{kappa_noise:.2g} 1/m through them); the path is a smoothing spline {info.summary()[4:]}; "
            "--smooth-path TOL_M sets the tolerance, --smooth-path 0 takes the points as given"), stacklevel=3)
    total = u[-1] + (math.hypot(x[0] - x[-1], y[0] - y[-1]) if closed else 0.0)
    u_way = np.append(u, total) if closed else u
    sp_way = np.append(sp, sp[0]) if closed else sp
    return _with_fit(sample_splines(cls, sx, sy, total, u_way, sp_way, closed=closed, ds=ds, name=name), info)


def _with_fit(path, info: PathFit):
    import dataclasses

    return dataclasses.replace(path, fit=info)
