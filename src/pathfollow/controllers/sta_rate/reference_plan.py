"""A reference the rate-limited car can follow, planned at reset for ``sta-rate`` (option
``feasible_reference``; docs/paper-notes.md 5.12).

Why. The law drives sigma = e_ddot + (lambda + c)*e_dot + lambda*c*e to zero with e_ddot = a_y - rho*V^2,
so the path's lateral acceleration V^2*rho is a reference for the measured a_y. Through eq. 14 the law
moves a_y at most at about g*R (the design model's front-axle gain g = mu*Cf/m times the rate limit R:
17.2 rad^-1 m/s^2 x 0.436 rad/s = 7.5 m/s^3 for Table I); the car's own gain lies in [Km, KM]*g. Where
the path's V^2*rho changes faster than that (ISO 3888-1's arcs ask 42 m/s^3 at 80 km/h and 88 at
100 km/h, dlc-120 19), sigma jumps by what the actuator cannot deliver, the law runs into the rate limit
where its convergence argument does not hold, and tracks late and with overshoot (paper-notes 5.10-5.11:
the demand that saturates is the feedback's, not the feed-forward's). The MPC plans around it.

What. A reference trajectory beside the path, planned once along the path at its speed profile: its
curvature rho_f and its lateral offset e_r from the path, with

    e_r'' = rho_f - rho               (in arc length: the small-offset Frenet kinematics)
    |d(V^2 rho_f)/dt| = V^3 |rho_f'| <= J(V) = share*R*min(Km*g, V^2/(L + K*V^2))
    min  sum_k e_r,k^2  (+ a small weight on rho_f - rho, for a unique optimum)

a quadratic programme (DAQP, dense and condensed: solve notes in :func:`plan_window`) over windows: where the path's own V^3*|rho'| stays within J the
reference *is* the path (rho_f = rho, e_r = 0: the law is unchanged there, bit for bit, and on
paths without a violation nothing is planned), and each stretch that exceeds it is planned over a
window reaching T_w = 2*range(V^2 rho)/J (the time to ramp the path's whole a_y range twice) before
and after, with e_r = e_r' = 0 and the rate limit kept at both joins. J rests on Km: the softest car of the
law's gain band delivers J at the full rate R through its front axle; at walking pace eq. 8's steady steer binds
instead, so that the reference never asks more steer rate than R (:func:`jerk_limit`; design rule, no tuning;
``reference_jerk_share`` scales J).

The law then runs on the deviation from the reference (law.py): e - e_r(s), e_dot - V*e_r'(s), and
rho_f in place of rho (sigma, the feed-forward tables of eq. 8, the roll-forward). Tables on the path's
samples, read linearly at the measured s (:func:`deviation`).
"""

from __future__ import annotations

import math

import numpy as np

from pathfollow.controllers.sta_rate.preview import table_at
from pathfollow.controllers.sta_rate.tables import AT_REFERENCE
from pathfollow.errors import ControllerError


def jerk_limit(speed, steer_gain: float, wheelbase: float, understeer_gradient: float, rate: float, share: float = 1.0):
    """J(V) = share*R*min(Km*g, V^2/(L + K*V^2)): the smaller of the two a_y rates the actuator's R gives, through
    the front axle's transient gain (``steer_gain`` = Km*g, the softest car of the law's band) and through eq. 8's
    steady steer (L + K*V^2)*rho, so that eq. 8's steer rate along the reference is at most share*R at any speed.
    The second binds below V^2 = Km*g*L/(1 - Km*g*K) (33 km/h for Table I): at walking pace the steer a curvature
    rate asks is kinematic, L*V*rho', while the front axle's transient gain does not fade."""
    v2 = np.asarray(speed, dtype=float) ** 2
    return share * rate * np.minimum(steer_gain, v2 / (wheelbase + understeer_gradient * v2))


def allowed_steps(speed: np.ndarray, ds: float, jerk) -> np.ndarray:
    """The largest change of curvature between neighbouring samples: J*ds/V^3 (from sample k to k+1; ``jerk``
    a number or one per sample)."""
    v = np.asarray(speed, dtype=float)
    j = np.broadcast_to(np.asarray(jerk, dtype=float), v.shape)
    return j[:-1] * ds / v[:-1] ** 3


def windows(curvature: np.ndarray, speed: np.ndarray, ds: float, jerk) -> list[tuple[int, int]]:
    """Index ranges [i0, i1] (inclusive samples) to plan: every infeasible step, widened by T_w*V on
    both sides and merged; empty when the path is feasible as it is."""
    k = np.asarray(curvature, dtype=float)
    v = np.asarray(speed, dtype=float)
    steps = allowed_steps(v, ds, jerk)
    bad = np.flatnonzero(np.abs(np.diff(k)) > steps * (1.0 + 1e-9))
    if bad.size == 0:
        return []
    ay = v**2 * k
    j = np.broadcast_to(np.asarray(jerk, dtype=float), v.shape)
    n = len(k)
    spans = []
    for i in bad:
        m = int(math.ceil(2.0 * float(ay.max() - ay.min()) / j[i] * v[i] / ds))
        spans.append((max(int(i) - m, 0), min(int(i) + 1 + m, n - 1)))
    merged = [spans[0]]
    for a, b in spans[1:]:
        if a <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


PLAN_SPACING = 0.5  # m: the QP's grid (the path's own samples are 0.1 m; the reference is linear between the QP's)


def plan_window(curvature: np.ndarray, speed: np.ndarray, h: float, kappa_before: float | None, step_before: float, join_end: bool,
                jerk):
    """The QP of the module docstring on one window, on a grid ``h`` apart: ``curvature``, ``speed``
    (n samples). Returns (rho_f, e_r, e_r') on the grid. ``kappa_before``: the path's curvature at the
    sample before the window (rho_f,0 joins it within ``step_before``, the path's own step there), None at
    an open path's start; ``join_end``: the window ends on the path (e_r = e_r' = 0 and rho_f = rho at its
    last sample), False at an open path's end.

    Condensed, with every variable of order one: rho_f,j = rho_f,0 + sum_{i<j} step_i*u_i, |u_i| <= 1
    (step_i = J*h/V_i^3), and e_r,j = h^2 sum_{l<j} (j - l - 1/2)*(rho_f,l - rho_l), e_r,j' = h sum_{l<j}
    (rho_f,l - rho_l) (e_r = e_r' = 0 at the start: the exact solution of e'' = rho_f - rho with rho_f - rho
    held over each cell)."""
    k = np.asarray(curvature, dtype=float)
    v = np.asarray(speed, dtype=float)
    n = len(k)
    step = allowed_steps(v, h, jerk)
    scale0 = float(step.max())
    lag = np.subtract.outer(np.arange(n), np.arange(n)).astype(float)
    g = np.where(lag > 0, h * h * (lag - 0.5), 0.0)  # e = g @ (rho_f - rho)
    gq = np.where(lag > 0, h, 0.0)  # e' = gq @ (rho_f - rho)
    s = np.zeros((n, n))  # rho_f = s @ z, z = [rho_f,0/scale0, u_0 .. u_{n-2}]
    s[:, 0] = scale0
    s[1:, 1:] = np.tril(np.ones((n - 1, n - 1))) * step
    e_of_z = g @ s
    e_free = -g @ k
    p = 2.0 * (e_of_z.T @ e_of_z)
    p += 1e-10 * float(np.trace(p)) / n * np.eye(n)  # strictly convex: a unique plan
    q = 2.0 * (e_of_z.T @ e_free)
    lbx, ubx = np.full(n, -1.0), np.full(n, 1.0)
    lbx[0], ubx[0] = (-np.inf, np.inf) if kappa_before is None else ((kappa_before - step_before) / scale0, (kappa_before + step_before) / scale0)
    a_eq = b_eq = None
    if join_end:  # back on the path at the last sample: offset, heading and curvature
        a_eq = np.vstack((e_of_z[-1], (gq @ s)[-1], s[-1]))
        b_eq = np.array([(g @ k)[-1], (gq @ k)[-1], k[-1]])
    z = _solve(p, q, lbx, ubx, a_eq, b_eq)
    kf = s @ z
    return kf, e_of_z @ z + e_free, gq @ (kf - k)


def plan(curvature, speed, ds: float, closed: bool, jerk):
    """(rho_f - rho, e_r, e_r') on every path sample: zero where the path is feasible. ``jerk``: J, a number or
    one per sample (:func:`jerk_limit`)."""
    k = np.asarray(curvature, dtype=float)
    v = np.asarray(speed, dtype=float)
    n = len(k)
    jerk = np.broadcast_to(np.asarray(jerk, dtype=float), v.shape)
    s_path = np.arange(n) * ds
    dk, er, eq = np.zeros(n), np.zeros(n), np.zeros(n)
    for i0, i1 in windows(k, v, ds, jerk):
        cells = max(int(round((i1 - i0) * ds / PLAN_SPACING)), 2)
        h = (i1 - i0) * ds / cells
        grid = s_path[i0] + h * np.arange(cells + 1)
        # the path as the QP sees it: its samples at the grid's points (linear between the path's)
        k_grid = np.interp(grid, s_path, k)
        v_grid = np.interp(grid, s_path, v)
        # at an open path's start the car is on the path along it, at its curvature: the reference starts there too
        before, step_before = (float(k[0]), 0.0) if (i0 == 0 and not closed) else (float(k[i0 - 1]), float(jerk[i0 - 1] * ds / v[i0 - 1] ** 3))
        kf, _, _ = plan_window(k_grid, v_grid, h, before, step_before, closed or i1 < n - 1, np.interp(grid, s_path, jerk))
        dk[i0:i1 + 1], er[i0:i1 + 1], eq[i0:i1 + 1] = _on_the_path_samples(s_path[i0:i1 + 1], grid, kf, k[i0:i1 + 1], closed or i1 < n - 1)
    return dk, er, eq


def _on_the_path_samples(fine, grid, kf, kappa, join_end: bool):
    """(rho_f - rho, e_r, e_r') on the path's own samples ``fine`` from the QP's rho_f on ``grid``: rho_f linear
    between the grid's points (so within J), e_r' and e_r its trapezoidal integrals on the path's samples, so that
    the law's tables agree with one another (e_r'' = rho_f - rho) and not only with the QP's coarser cells. At a
    join the integrals' residual at the end (from the cells' sampling: about 1e-4 rad) is taken out by adding
    alpha*x*(1 - x) + beta*x^2*(1 - x), x = (s - s0)/L_w, to rho_f - rho: zero at both ends (the joins stay
    continuous), its rate of the order of 1e-5 J."""
    dk = np.interp(fine, grid, kf) - kappa

    def integrals(d):
        ds = np.diff(fine)
        q = np.concatenate(([0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * ds)))
        return q, np.concatenate(([0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * ds)))

    q, e = integrals(dk)
    if join_end and len(fine) > 2:
        length = float(fine[-1] - fine[0])
        x = (fine - fine[0]) / length
        # q(1) = L*(alpha/6 + beta/12), e(1) = L^2*(alpha/12 + beta/30) for the two shapes
        shapes = np.array([[length / 6.0, length / 12.0], [length**2 / 12.0, length**2 / 30.0]])
        for _ in range(3):  # the shapes' trapezoidal integrals differ from these by O(ds^2): the residual falls a few decades a pass
            alpha, beta = np.linalg.solve(shapes, np.array([-q[-1], -e[-1]]))
            dk = dk + alpha * x * (1.0 - x) + beta * x * x * (1.0 - x)
            q, e = integrals(dk)
    return dk, e, q


def _solve(p, q, lbx, ubx, a_eq, b_eq):
    """min 1/2 z'Pz + q'z on lbx <= z <= ubx, a_eq z = b_eq: a dense active-set QP (DAQP through CasADi)."""
    import casadi as ca

    n = len(q)
    h = ca.DM(p)
    spec = {"h": h.sparsity()}
    args = {"h": h, "g": ca.DM(q), "lbx": ca.DM(lbx), "ubx": ca.DM(ubx)}
    if a_eq is not None:
        am = ca.DM(a_eq)
        spec["a"] = am.sparsity()
        args.update(a=am, lba=ca.DM(b_eq), uba=ca.DM(b_eq))
    # DAQP's default of 1,000 active-set iterations is short for a window of 700 samples with most rate bounds active
    solver = ca.conic("reference_plan", "daqp", spec, {"error_on_fail": False, "print_time": False, "daqp": {"iter_limit": 100000}})
    out = solver(**args)
    z = np.asarray(out["x"], dtype=float).reshape(n)
    if not solver.stats().get("success", False) or not np.all(np.isfinite(z)):
        raise ControllerError(f"sta-rate's feasible reference: the QP over {n} samples failed (DAQP status {solver.stats().get('return_status')})")
    return z


def deviation(tay, n: int, ds: float, length: float, closed: bool, s: float, v: float, curvature: float, e: float, e_dot: float):
    """The reading as the deviation from the reference at arc length s (law.py's tables, tables.py):
    (rho + (rho_f - rho)(s), e - e_r(s), e_dot - v*e_r'(s)). Plain arithmetic, compiled with the law."""
    at = AT_REFERENCE * n
    dk = table_at(tay, at, tay, 0, n, ds, length, closed, s, 0.0)
    er = table_at(tay, at + n, tay, 0, n, ds, length, closed, s, 0.0)
    eq = table_at(tay, at + 2 * n, tay, 0, n, ds, length, closed, s, 0.0)
    return curvature + dk, e - er, e_dot - v * eq
