"""The ``min-curvature`` reference line of ISO 3888 (the default of scenario v1.1; see
:mod:`pathfollow.scenarios.iso3888` for the lanes and the problem): a segment of width b, square
to the line, kept inside every lane with ``margin_m`` to spare at the least peak curvature, then
the smoothest line within ``MINCURV_PEAK_SLACK`` of that peak (sequential LPs, HiGHS).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from pathfollow.errors import ValidationError

MINCURV_GRID = 0.25  # m, largest x step of the min-curvature LP grid (and of the waypoints)
MINCURV_PEAK_SLACK = 0.02  # the smoothing LP may exceed the minimum peak curvature by this share
MINCURV_PASSES = 2  # sequential-LP passes updating the slope weights (1 + y'^2)^-1.5
MINCURV_GUARD = 1e-3  # m, on top of margin_m against grid and spline interpolation error
MINCURV_MAX_SLOPE = 0.35  # |dy/dx| bound of the min-curvature line (19.3 deg); sets how far beyond a lane the corridor holds


def _mincurv_grid(lanes: list, h: float, ext: float) -> np.ndarray:
    """x grid from 0 to the end of the last lane, steps <= h, a node on every lane end and at +- ext from it."""
    x_end = lanes[-1].x_end
    pts = sorted({min(max(xb, 0.0), x_end) for lane in lanes for xb in (lane.x_start - ext, lane.x_start, lane.x_end, lane.x_end + ext)} | {0.0})
    breaks = [0.0]
    for xb in pts:
        if xb > breaks[-1] + 1e-9:
            breaks.append(xb)
    parts = [np.array([0.0])]
    for a, c in zip(breaks[:-1], breaks[1:]):
        parts.append(np.linspace(a, c, int(math.ceil((c - a) / h - 1e-9)) + 1)[1:])
    return np.concatenate(parts)


def kinematic_rows(x: np.ndarray, nv: int):
    """Equality rows A z = 0 over z = [y (n), y' (n), y'' (n), extra...] (nv columns): y, y' the exact integrals of a
    piecewise-linear y'' on the grid x, straight at both ends (y = y' = y'' = 0 at x_0, y' = y'' = 0 at x_n)."""
    from scipy import sparse

    n, h = x.size, np.diff(x)
    iy, ip, im = 0, n, 2 * n
    k = np.arange(n - 1)
    ones = np.ones(n - 1)
    # y'_{k+1} - y'_k - h/2 (y''_k + y''_{k+1}) = 0;  y_{k+1} - y_k - h y'_k - h^2/3 y''_k - h^2/6 y''_{k+1} = 0
    rows = np.concatenate([k] * 4 + [n - 1 + k] * 5)
    cols = np.concatenate([ip + k + 1, ip + k, im + k, im + k + 1, iy + k + 1, iy + k, ip + k, im + k, im + k + 1])
    vals = np.concatenate([ones, -ones, -h / 2, -h / 2, ones, -ones, -h, -h * h / 3, -h * h / 6])
    a_eq = sparse.coo_matrix((vals, (rows, cols)), shape=(2 * (n - 1), nv)).tocsr()
    fixed = sparse.coo_matrix((np.ones(5), (np.arange(5), [iy, ip, im, ip + n - 1, im + n - 1])), shape=(5, nv)).tocsr()
    a_eq = sparse.vstack([a_eq, fixed]).tocsr()
    return a_eq, np.zeros(a_eq.shape[0])


@functools.lru_cache(maxsize=32)
def min_curvature_offsets(lanes: tuple, vehicle_width: float, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid x and lateral offset y(x) of the min-peak-curvature line (see the module doc).

    Variables z = [y (n), y' (n), y'' (n), t]; y, y' are the exact integrals of
    the piecewise-linear y''. Raises ValidationError when no line fits.
    """
    # a body end inside a lane can belong to a line point up to b/2*|sin(heading)| outside
    # it: with |y'| <= MINCURV_MAX_SLOPE that is at most ext, so the corridor is kept ext
    # beyond both lane ends (the straights hold it where that reaches into the lead-in or run-out)
    from scipy.optimize import linprog  # scipy loads on first use: a plain run never needs it
    from scipy import sparse
    ext = 0.5 * vehicle_width * MINCURV_MAX_SLOPE / math.hypot(1.0, MINCURV_MAX_SLOPE)
    x = _mincurv_grid(list(lanes), MINCURV_GRID, ext)
    n = x.size
    h = np.diff(x)
    lo, hi = np.full(n, -np.inf), np.full(n, np.inf)
    for lane in lanes:
        inside = (x >= lane.x_start - ext - 1e-9) & (x <= lane.x_end + ext + 1e-9)
        lo[inside] = np.maximum(lo[inside], lane.right + 0.5 * vehicle_width + margin + MINCURV_GUARD)
        hi[inside] = np.minimum(hi[inside], lane.left - 0.5 * vehicle_width - margin - MINCURV_GUARD)
    if np.any(lo > hi):
        raise ValidationError("margin_m", margin, f"leaves no room: a lane is narrower than vehicle_width + 2*margin_m + {2 * MINCURV_GUARD:g} m")
    iy, ip, it = 0, n, 3 * n
    nv = 3 * n + 1
    a_eq, b_eq = kinematic_rows(x, nv)
    free = (None, None)
    slope = [(-MINCURV_MAX_SLOPE, MINCURV_MAX_SLOPE)] * n
    y_bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(c) else c) for a, c in zip(lo, hi)]
    diff = sparse.diags([-1.0 / h, 1.0 / h], [0, 1], shape=(n - 1, n))
    w = np.ones(n)
    for _ in range(MINCURV_PASSES):
        # LP 1: minimise t with |w y''| <= t
        wd = sparse.diags(w)
        a_ub = sparse.vstack([sparse.hstack([sparse.csr_matrix((n, 2 * n)), wd, -np.ones((n, 1))]),
                              sparse.hstack([sparse.csr_matrix((n, 2 * n)), -wd, -np.ones((n, 1))])]).tocsr()
        c = np.zeros(nv)
        c[it] = 1.0
        res = linprog(c, A_ub=a_ub, b_ub=np.zeros(2 * n), A_eq=a_eq, b_eq=b_eq, bounds=y_bounds + slope + [free] * n + [(0.0, None)], method="highs")
        if res.status != 0:
            raise ValidationError("margin_m", margin, f"no reference line fits the lanes ({res.message})")
        cap = (1.0 + MINCURV_PEAK_SLACK) * res.x[it] / w
        # LP 2: within the capped peak, minimise the peak rate r >= |dy''/dx|
        a_ub2 = sparse.vstack([sparse.hstack([sparse.csr_matrix((n - 1, 2 * n)), diff, -np.ones((n - 1, 1))]),
                               sparse.hstack([sparse.csr_matrix((n - 1, 2 * n)), -diff, -np.ones((n - 1, 1))])]).tocsr()
        res2 = linprog(c, A_ub=a_ub2, b_ub=np.zeros(2 * (n - 1)), A_eq=a_eq, b_eq=b_eq,
                       bounds=y_bounds + slope + [(-cp, cp) for cp in cap] + [(0.0, None)], method="highs")
        if res2.status != 0:
            raise ValidationError("margin_m", margin, f"no reference line fits the lanes ({res2.message})")
        y, yp = res2.x[iy:iy + n], res2.x[ip:ip + n]
        w = (1.0 + yp * yp) ** -1.5
    y = np.clip(y, lo, hi)  # remove solver round-off at active bounds
    x.setflags(write=False)
    y.setflags(write=False)
    return x, y
