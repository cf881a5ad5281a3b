"""The ``max-clearance`` reference line of ISO 3888 (the default since scenario v1.2).

The ``min-curvature`` line (:mod:`pathfollow.scenarios.iso3888`) keeps a fixed 5 cm between a
segment of width b, square to the line, and the cone lines: it ignores the body's length and
yaw, so a car that tracks it to a few centimetres still touches cones (0.4.0, 80 km/h: the
MPC 3 cones at max |e| 0.07 m). This line instead keeps the car's whole footprint (the
rectangle the cone check uses: ``length`` x b, its front edge ``front_from_cg`` ahead of the
CG) inside every lane, at the heading the car has on it, with as much room as the curvature
budget allows:

    minimise kappa_max                                   (LP 1: the least peak curvature, kappa*)
    maximise m    s.t. kappa_max <= K                    (LP 2: the largest smallest clearance, m*)
    minimise kappa_max  s.t. clearance >= m* - 2 mm      (LP 2b: kappa_2 <= K)
    minimise max|dkappa/dx| s.t. kappa_max <= 1.02 kappa_2, clearance >= m* - 2 mm   (LP 3: smooth)

with the curvature budget K = max((1 + S) kappa*, min((1 + S_max) kappa*, A / V^2)): room is
bought with curvature up to S_max = ``curvature_slack_max`` (50 %) above the least and with
lateral acceleration up to A = ``lat_accel_share`` * mu * g (0.5: half the nominal car's grip),
whichever is less, and always S = ``curvature_slack`` (5 %) above the least. Measured
on ISO 3888-1 at 80 km/h (kappa* needs 2.81 m/s^2): S alone buys 2.0 cm at 5 %, 4.0 at 10 %,
6.8 at 20 %, 12 cm at 50 % (4.2 m/s^2); a car that tracks to the MPC's 7 cm needs more than
"a few percent", and half the grip is still far from the limit (the `dlc-120` margin is 0.7).
Without S_max the grip alone set the budget at low speed (60 km/h: a line 2.4 times as curved
as the least for 21 cm), sharper transitions that a rate-limited car tracks worse (sta-rate at
60 km/h: 0.88 m, against 0.1 m on the least-curvature line). Footprint constraint, small-angle as the min-curvature LP (kappa ~ w*y'',
y cubic on a <= 0.25 m grid): with the CG at grid node x_j, the body's axis has the slope
y'_j - beta_j, where beta_j = c_beta * kappa_j is the design car's steady-state sideslip
(eq. 7, beta_ref = (lr - lf m V^2 / (mu Cr L)) kappa: at 80 km/h the rear swings out by about
-5.5 kappa rad, 8 cm at the rear bumper on ISO 3888-1). Its vertical slice at station
x_j + d (d from -rear to +front) spans the axis +- (b/2) sqrt(1 + slope^2) (the slope taken
from the previous pass). For every lane whose x range meets [x_j - rear, x_j + front], the
two extreme stations d inside the lane (the constraint is linear in d) must keep that slice
within the lane's lines with m to spare:

    y_j + d (y'_j - c_beta w_j y''_j) + (b/2) sec_j + m <= left      (and the mirror for right)

The slice through a tilted rectangle is widest across its middle, so taking the full slice
at the ends is conservative by at most (b/2) |sin| of the body angle. Every lane gets the same
m (the LP maximises the smallest); what each lane actually keeps is measured afterwards on the
final spline with the true rectangle (:func:`lane_clearances`) and stated in the scenario's
description and params. The line depends on the speed only through the sideslip.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from pathfollow.errors import ValidationError
from pathfollow.scenarios.iso3888_mincurv import kinematic_rows  # the same y, y', y'' integrals as the min-curvature LP

GRID = 0.25  # m, the LP grid (as the min-curvature line)
PASSES = 3  # sequential-LP passes updating the curvature weights and the body's angle
POINTS_ALONG = 9  # outline points per long edge of the footprint (corners included)
MAX_SLOPE = 0.35  # |dy/dx| bound of the line
SMOOTH_GIVE = 0.002  # m of clearance LPs 2b and 3 may give up for a smoother line
SMOOTH_PEAK_SLACK = 0.02  # LP 3 may exceed LP 2b's peak curvature by this share (as the min-curvature line)
GUARD = 1e-3  # m, against the grid's and the spline's interpolation error


def _grid(lanes, rear: float, front: float) -> np.ndarray:
    """x from 0 to the end of the last lane, steps <= GRID, a node on every lane end and where a body end meets one."""
    x_end = lanes[-1].x_end
    marks = {0.0, x_end}
    for lane in lanes:
        for xb in (lane.x_start, lane.x_end):
            marks.update((xb, xb - front, xb + rear))
    pts = sorted(min(max(v, 0.0), x_end) for v in marks)
    parts, last = [np.array([0.0])], 0.0
    for v in pts:
        if v > last + 1e-9:
            parts.append(np.linspace(last, v, int(math.ceil((v - last) / GRID - 1e-9)) + 1)[1:])
            last = v
    return np.concatenate(parts)


def _footprint_rows(x, lanes, width, rear, front, c_beta, prev, nv):
    """Rows A z <= b keeping the car's outline inside every lane with clearance m (variable nv - 1).

    ``prev`` = (y', kappa) of the previous pass: its body angle theta0 = atan(y') - c_beta*kappa
    places each outline point (along a, across c) at X = x_j + a cos(theta0) - c sin(theta0),
    deciding which lane it is in; its lateral position, linear in the LP's variables about theta0,
    Y ~ y_j + a sin(theta0) + c cos(theta0) + (a cos(theta0) - c sin(theta0)) * dtheta with
    dtheta = (y'_j - y'0_j)/(1 + y'0_j^2) - c_beta (w_j y''_j - kappa0_j), must keep m to its line."""
    from scipy import sparse

    n = x.size
    iy, ip, im, i_m = 0, n, 2 * n, nv - 1
    slope0, kappa0 = prev
    w = (1.0 + slope0 * slope0) ** -1.5
    theta0 = np.arctan(slope0) - c_beta * kappa0
    along = np.linspace(-rear, front, POINTS_ALONG)
    rows, cols, vals, rhs = [], [], [], []
    r = 0
    for j in range(n):
        ct, st = math.cos(theta0[j]), math.sin(theta0[j])
        dslope = 1.0 / (1.0 + slope0[j] ** 2)
        for sign, across in ((1.0, 0.5 * width), (-1.0, -0.5 * width)):  # left edge against left lines, right against right
            # the edge's points at every lane end too: a straight edge is most outside at the ends of its part in a lane
            ends = [(xe - x[j] + across * st) / ct for ln in lanes for xe in (ln.x_start, ln.x_end)]
            for a in np.concatenate([along, [e for e in ends if -rear <= e <= front]]):
                px = x[j] + a * ct - across * st
                lane = next((ln for ln in lanes if ln.x_start - 1e-9 <= px <= ln.x_end + 1e-9), None)
                if lane is None:
                    continue
                base = a * st + across * ct  # the point's offset from y_j at theta0
                arm = a * ct - across * st  # dY/dtheta
                # sign*(y_j + base + arm*(dslope*(y' - y'0) - c_beta*(w y'' - kappa0))) + m <= sign*line - GUARD
                const = base + arm * (-dslope * slope0[j] + c_beta * kappa0[j])
                rows += [r] * 4
                cols += [iy + j, ip + j, im + j, i_m]
                vals += [sign, sign * arm * dslope, -sign * arm * c_beta * w[j], 1.0]
                rhs.append(sign * (lane.left if sign > 0 else lane.right) - sign * const - GUARD)
                r += 1
    return sparse.coo_matrix((vals, (rows, cols)), shape=(r, nv)).tocsr(), np.array(rhs)


def _solve(c, a_ub, b_ub, a_eq, b_eq, bounds, what: str):
    from scipy.optimize import linprog

    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status != 0:
        raise ValidationError("iso3888 max-clearance line", what, f"no line fits the lanes with the car's footprint ({res.message})")
    return res.x


@functools.lru_cache(maxsize=32)
def max_clearance_offsets(lanes: tuple, width: float, length: float, front: float, c_beta: float, slack: float,
                          kappa_budget: float = 0.0, slack_max: float = 0.5) -> tuple[np.ndarray, np.ndarray, float]:
    """Grid x, lateral offset y(x) and the clearance m* the LP kept (see the module docstring); the LPs'
    result is remembered on disk (:mod:`pathfollow.cache`, keyed by every input and this file): about 1 s to solve."""
    from pathfollow.cache import cached_floats

    x = _grid(list(lanes), length - front, front)
    key = [[[ln.x_start, ln.x_end, ln.right, ln.width] for ln in lanes], width, length, front, c_beta, slack, kappa_budget, slack_max]
    values = cached_floats("iso3888-max-clearance", __file__, key, lambda: _solve_line(x, lanes, width, length, front, c_beta, slack, kappa_budget, slack_max))
    y = np.array(values[1:])
    x.setflags(write=False)
    y.setflags(write=False)
    return x, y, float(values[0])


def _solve_line(x, lanes, width, length, front, c_beta, slack, kappa_budget, slack_max) -> list[float]:
    """[m*, y_0 .. y_{n-1}] from the sequence of LPs."""
    from scipy import sparse

    rear = length - front
    n = x.size
    nv = 3 * n + 2  # y, y', y'', t (peak |w y''| or peak rate), m (clearance)
    it, i_m = 3 * n, 3 * n + 1
    a_eq, b_eq = kinematic_rows(x, nv)
    zeros = sparse.csr_matrix((n, 2 * n))
    diff = sparse.diags([-1.0 / np.diff(x), 1.0 / np.diff(x)], [0, 1], shape=(n - 1, n))
    free_y = [(None, None)] * n
    slope = [(-MAX_SLOPE, MAX_SLOPE)] * n
    slope0, kappa0 = np.zeros(n), np.zeros(n)
    for _ in range(PASSES):
        w = (1.0 + slope0 * slope0) ** -1.5
        a_fp, b_fp = _footprint_rows(x, lanes, width, rear, front, c_beta, (slope0, kappa0), nv)
        wd = sparse.diags(w)
        peak_rows = sparse.vstack([sparse.hstack([zeros, wd, -np.ones((n, 1)), sparse.csr_matrix((n, 1))]),
                                   sparse.hstack([zeros, -wd, -np.ones((n, 1)), sparse.csr_matrix((n, 1))])]).tocsr()
        # LP 1: the least peak curvature with the footprint inside (m >= 0)
        c = np.zeros(nv)
        c[it] = 1.0
        z = _solve(c, sparse.vstack([peak_rows, a_fp]).tocsr(), np.concatenate([np.zeros(2 * n), b_fp]), a_eq, b_eq,
                   free_y + slope + [(None, None)] * n + [(0.0, None), (0.0, None)], "least curvature")
        cap = max((1.0 + slack) * z[it], min((1.0 + slack_max) * z[it], kappa_budget)) / w
        curvature = [(-cp, cp) for cp in cap]
        # LP 2: the largest clearance within the curvature budget
        c = np.zeros(nv)
        c[i_m] = -1.0
        z = _solve(c, a_fp, b_fp, a_eq, b_eq, free_y + slope + curvature + [(0.0, None), (0.0, None)], "largest clearance")
        m_star = z[i_m]
        keep = [(0.0, None), (max(m_star - SMOOTH_GIVE, 0.0), None)]
        # LP 2b: the least peak curvature that keeps it (where the lanes, not the budget, cap the clearance, less than K)
        c = np.zeros(nv)
        c[it] = 1.0
        z = _solve(c, sparse.vstack([peak_rows, a_fp]).tocsr(), np.concatenate([np.zeros(2 * n), b_fp]), a_eq, b_eq,
                   free_y + slope + curvature + keep, "least curvature at that clearance")
        curvature = [(-cp, cp) for cp in (1.0 + SMOOTH_PEAK_SLACK) * z[it] / w]
        # LP 3: the smoothest line that keeps it (peak dkappa/dx)
        rate_rows = sparse.vstack([sparse.hstack([sparse.csr_matrix((n - 1, 2 * n)), diff, -np.ones((n - 1, 1)), sparse.csr_matrix((n - 1, 1))]),
                                   sparse.hstack([sparse.csr_matrix((n - 1, 2 * n)), -diff, -np.ones((n - 1, 1)), sparse.csr_matrix((n - 1, 1))])]).tocsr()
        c = np.zeros(nv)
        c[it] = 1.0
        z = _solve(c, sparse.vstack([rate_rows, a_fp]).tocsr(), np.concatenate([np.zeros(2 * (n - 1)), b_fp]), a_eq, b_eq,
                   free_y + slope + curvature + keep, "smooth line")
        y, slope0 = z[:n], z[n:2 * n]
        kappa0 = w * z[2 * n:3 * n]
    return [float(m_star), *map(float, y)]


def sideslip_gain(vehicle, speed: float) -> float:
    """c_beta of eq. 7's beta_ref = c_beta * kappa for the design car at ``speed`` (rad per 1/m)."""
    from pathfollow.models import design_model as dm

    m, _iz, lf, lr, _cf, cr = dm.coefficients(vehicle)
    return lr - lf * m * speed * speed / (cr * (lf + lr))


def lane_clearances(path, lanes, *, width: float, length: float, front: float, c_beta: float, step: float = 0.02) -> list[float]:
    """Smallest distance (m) between the car's rectangle and each lane's cone lines, the car on the path at
    yaw = heading - c_beta*kappa: every corner and edge point of the rectangle within a lane's x range."""
    s = np.arange(path.x.size) * path.ds
    sf = np.arange(0.0, s[-1], step)
    px, py = np.interp(sf, s, path.x), np.interp(sf, s, path.y)
    yaw = np.interp(sf, s, path.heading) - c_beta * np.interp(sf, s, path.curvature)
    cos, sin = np.cos(yaw), np.sin(yaw)
    # the rectangle's outline: both long edges and both short ones, in body coordinates (along, across)
    along = np.linspace(front - length, front, 41)
    across = np.linspace(-0.5 * width, 0.5 * width, 11)
    pa = np.concatenate([along, along, np.full(11, front), np.full(11, front - length)])
    pc = np.concatenate([np.full(41, -0.5 * width), np.full(41, 0.5 * width), across, across])
    ex = px[:, None] + pa[None, :] * cos[:, None] - pc[None, :] * sin[:, None]
    ey = py[:, None] + pa[None, :] * sin[:, None] + pc[None, :] * cos[:, None]
    out = []
    for lane in lanes:
        inside = (ex >= lane.x_start) & (ex <= lane.x_end)
        out.append(min(float(np.min(np.where(inside, ey - lane.right, np.inf))), float(np.min(np.where(inside, lane.left - ey, np.inf)))))
    return out
