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
    min  sum_k e_r,k^2  (+ 1e-10 of the Hessian's trace on the diagonal, for a unique optimum)

a quadratic programme (DAQP, dense and condensed: :func:`plan_window`; rho_f linear between every fifth path
sample, e_r', e_r its trapezoidal integrals on every sample, so the optimum is the law's tables) over windows:
where the path's own V^3*|rho'| stays within J the reference *is* the path (rho_f = rho, e_r = 0: the law is unchanged there, bit for bit, and on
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

from pathfollow.controllers.sta_rate import body_sideslip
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


PLAN_STRIDE_M = 0.5  # m: the QP's grid, every few of the path's samples (0.1 m); the reference is linear between its points


def plan_stride(ds: float) -> int:
    """The QP's grid in path samples ``ds`` apart: every PLAN_STRIDE_M, at least every sample (the clearance rows
    sit on the same grid)."""
    return max(int(round(PLAN_STRIDE_M / ds)), 1)


def _trapezoids(values: np.ndarray, ds: float) -> np.ndarray:
    """Cumulative trapezoidal integral along axis 0 from 0 (the path's samples ``ds`` apart)."""
    out = np.zeros_like(values, dtype=float)
    out[1:] = np.cumsum(0.5 * (values[1:] + values[:-1]) * ds, axis=0)
    return out


def plan_window(curvature: np.ndarray, speed: np.ndarray, ds: float, stride: int, kappa_before: float, step_before: float,
                join_end: bool, jerk, rows=None, sideslip=None):
    """The QP of the module docstring on one window of the path's samples (``curvature``, ``speed``, ``jerk``:
    n = m*stride + 1 samples ``ds`` apart). Returns (rho_f - rho, e_r, e_r') on those samples.

    rho_f is linear between every ``stride``-th sample (the QP's points, stride*ds apart) and keeps J between
    them; e_r' and e_r are the trapezoidal integrals of rho_f - rho on the path's samples from e_r = e_r' = 0,
    exactly as the law's tables hold them, so the QP's optimum *is* the tables (no resampling between them).
    ``kappa_before``: the path's curvature at the sample before the window (rho_f,0 joins it within
    ``step_before``; at an open path's start, its own curvature with step 0); ``join_end``: the window ends on the path (e_r = e_r' = 0, rho_f = rho at its
    last sample). Condensed, every variable of order one: rho_f at the points = rho_f,0 + cumulative steps
    step_j*u_j, |u_j| <= 1, step_j = J*h/V^3 at the point (h = stride*ds). ``sideslip``: the design model's
    coefficients (design_model.DesignCoefficients); the rows then turn the body by its sideslip along the reference
    (body_sideslip.py), e_r + a*(e_r' - beta) instead of e_r + a*e_r'; None: by the course alone."""
    k = np.asarray(curvature, dtype=float)
    n = len(k)
    if (n - 1) % stride:
        raise ValueError(f"a window of {n} samples is not a whole number of strides of {stride}")
    m = (n - 1) // stride + 1  # the QP's points
    at = np.arange(m) * stride
    v, jk = np.asarray(speed, dtype=float)[at], np.broadcast_to(np.asarray(jerk, dtype=float), k.shape)[at]
    h = stride * ds
    step = jk[:-1] * h / v[:-1] ** 3
    scale0 = float(step.max())
    lin = np.zeros((n, m))  # rho_f on the samples from rho_f at the points: linear between them
    x = np.arange(n) / stride
    j = np.minimum(np.floor(x).astype(int), m - 2)
    frac = x - j
    lin[np.arange(n), j] = 1.0 - frac
    lin[np.arange(n), j + 1] += frac
    cum = np.zeros((m, m))  # rho_f at the points = cum @ z, z = [rho_f,0/scale0, u_0 .. u_{m-2}]
    cum[:, 0] = scale0
    cum[1:, 1:] = np.tril(np.ones((m - 1, m - 1))) * step
    d_of_z = lin @ cum
    q_of_z, q_free = _trapezoids(d_of_z, ds), _trapezoids(-k, ds)
    e_of_z, e_free = _trapezoids(q_of_z, ds), _trapezoids(q_free, ds)
    p = 2.0 * (e_of_z.T @ e_of_z) * ds
    p += 1e-10 * float(np.trace(p)) / m * np.eye(m)  # strictly convex: a unique plan
    q = 2.0 * (e_of_z.T @ e_free) * ds
    lbx, ubx = np.full(m, -1.0), np.full(m, 1.0)
    lbx[0], ubx[0] = (kappa_before - step_before) / scale0, (kappa_before + step_before) / scale0
    a_eq = b_eq = None
    if join_end:  # back on the path at the last sample: offset, heading and curvature
        a_eq = np.vstack((e_of_z[-1], q_of_z[-1], cum[-1]))
        b_eq = np.array([-e_free[-1], -q_free[-1], k[-1]])
    a_in = l_in = u_in = None
    if rows is not None and len(rows[0]):  # clearance rows: lower <= e_r[i] + arm*e_r'[i] <= upper
        idx, arm, lower, upper = rows
        slope_of_z, slope_free = q_of_z[idx], q_free[idx]
        if sideslip is not None:  # the body points along the course less its sideslip, from sample 0 steady on kappa_before
            beta_of_z = body_sideslip.sideslip_response(v, h, v[:, None] ** 2 * cum, np.zeros(2), sideslip)
            beta_free = body_sideslip.sideslip_response(v, h, np.zeros(m), body_sideslip.steady_state(kappa_before, float(v[0]), sideslip), sideslip)
            slope_of_z, slope_free = slope_of_z - lin[idx] @ beta_of_z, slope_free - lin[idx] @ beta_free
        a_in = e_of_z[idx] + arm[:, None] * slope_of_z
        free = e_free[idx] + arm * slope_free
        l_in, u_in = lower - free, upper - free
    z = _solve(p, q, lbx, ubx, a_eq, b_eq, a_in, l_in, u_in)
    dk = d_of_z @ z - k
    return dk, e_of_z @ z + e_free, q_of_z @ z + q_free


def plan(curvature, speed, ds: float, closed: bool, jerk, rows=None, shares=(1.0,), sideslip=None, relaxed=()):
    """(rho_f - rho, e_r, e_r') on every path sample: zero where the path is feasible. ``jerk``: J, a number or
    one per sample (:func:`jerk_limit`). A closed path is planned from the sample farthest from any infeasible
    step (the seam included), so that no window straddles the seam, and turned back.

    ``rows``: clearance rows (:func:`pathfollow.controllers.sta_rate.clearance.clearance_rows`: sample index,
    arm, lower, upper; lower <= e_r + arm*e_r' <= upper). A window is planned with its rows at the first of
    ``shares`` x J that keeps them all; where none does, without them at J (the reference of no clearance).
    ``sideslip``: the design model's coefficients to turn the body by its sideslip in the rows
    (:func:`plan_window`); ``relaxed``: further (lower, upper) bounds of the same rows, tried in order at each
    share before the next (clearance.py's ladder of smaller clearances)."""
    k = np.asarray(curvature, dtype=float)
    v = np.asarray(speed, dtype=float)
    jerk = np.array(np.broadcast_to(np.asarray(jerk, dtype=float), v.shape))
    if not closed:
        return _plan_windows(k, v, ds, False, jerk, rows, shares, sideslip, relaxed)
    n = len(k)
    step_next = jerk * ds / v**3  # from sample i to i + 1, the last to the first
    bad = np.flatnonzero(np.abs(np.roll(k, -1) - k) > step_next * (1.0 + 1e-9))
    if bad.size == 0:
        return np.zeros(n), np.zeros(n), np.zeros(n)
    idx = np.arange(n)
    gap = np.min(np.minimum(np.abs(idx[:, None] - bad[None, :]), n - np.abs(idx[:, None] - bad[None, :])), axis=1)
    start = int(np.argmax(gap))  # the loop's new first sample
    if rows is not None:
        rows = ((np.asarray(rows[0]) - start) % n, *rows[1:])
    out = _plan_windows(np.roll(k, -start), np.roll(v, -start), ds, True, np.roll(jerk, -start), rows, shares, sideslip, relaxed)
    return tuple(np.roll(x, start) for x in out)


def plan_cached(curvature, speed, ds: float, closed: bool, jerk, rows=None, shares=(1.0,), sideslip=None, relaxed=()):
    """:func:`plan`, remembered in the process and on disk (pathfollow.cache) by its inputs' bytes, this file and
    CasADi's version: a sweep resets the same plan for every case of a path and speed (0.1-0.4 s each on
    ISO 3888-1 and dlc-120). The tables come back bit for bit."""
    from pathfollow.cache import cached_arrays, package_version

    v = np.asarray(speed, dtype=float)
    j = np.broadcast_to(np.asarray(jerk, dtype=float), v.shape)
    inputs = [np.asarray(curvature, dtype=float), v, j] + ([] if rows is None else [np.asarray(r) for r in rows])
    inputs += [np.asarray(b) for pair in relaxed for b in pair]
    key = {"ds": float(ds), "closed": bool(closed), "rows": rows is not None, "shares": [float(x) for x in shares],
           "casadi": package_version("casadi")}
    if sideslip is not None:  # only then in the key: the plans cached without it keep their keys
        key.update(sideslip=[float(x) for x in sideslip], relaxed=len(relaxed))
    return cached_arrays("sta-rate-reference", __file__, key, inputs,
                         lambda: plan(curvature, speed, ds, closed, jerk, rows, shares, sideslip, relaxed))


def escalation(top: float) -> tuple[float, ...]:
    """J's shares tried for a window with clearance rows: 1.5^k up to ``top`` (the gain band's KM/Km), and ``top``."""
    out = [1.0]
    while out[-1] * 1.5 < top * (1.0 - 1e-9):
        out.append(out[-1] * 1.5)
    if top > out[-1] * (1.0 + 1e-9):
        out.append(float(top))
    return tuple(out)


def _plan_windows(k, v, ds: float, closed: bool, jerk, rows=None, shares=(1.0,), sideslip=None, relaxed=()):
    """:func:`plan` on a path whose seam (if closed) lies outside every window."""
    n = len(k)
    stride = plan_stride(ds)
    dk, er, eq = np.zeros(n), np.zeros(n), np.zeros(n)
    spans: list[tuple[int, int]] = []
    for i0, i1 in windows(k, v, ds, jerk):
        if spans and i0 <= spans[-1][1]:  # grown into the last one: one window
            i0 = spans.pop()[0]
        # a whole number of strides, at least two; past the path's end its last sample is held (dropped after)
        spans.append((i0, i0 + stride * max(-(-(i1 - i0) // stride), 2)))
    for i0, i1 in spans:
        pad = max(i1 - (n - 1), 0)
        take = np.r_[i0:i1 + 1 - pad, np.full(pad, n - 1)].astype(int)
        # at an open path's start the car is on the path along it, at its curvature: the reference starts there too
        before, step_before = (float(k[0]), 0.0) if (i0 == 0 and not closed) else (float(k[i0 - 1]), float(jerk[i0 - 1] * ds / v[i0 - 1] ** 3))
        join_end = closed or i1 < n - 1
        ladder: list[tuple] = []  # the window's rows, with each set of bounds to try at a share
        if rows is not None:
            inside = (rows[0] >= i0) & (rows[0] <= i1 - pad)
            if inside.any():
                ladder = [(rows[0][inside] - i0, rows[1][inside], lo[inside], up[inside]) for lo, up in ((rows[2], rows[3]), *relaxed)]
        out = None
        for share in (shares if ladder else ()):
            out = _first_that_holds(ladder, lambda local: plan_window(k[take], v[take], ds, stride, before, step_before, join_end,
                                                                     share * jerk[take], local, sideslip))
            if out is not None:
                break
        if out is None:
            out = plan_window(k[take], v[take], ds, stride, before, step_before, join_end, jerk[take])
        end = i1 + 1 - pad
        dk[i0:end], er[i0:end], eq[i0:end] = (x[:end - i0] for x in out)
    return dk, er, eq


def _first_that_holds(ladder: list, planned):
    """``planned(rows)`` for the first rows of ``ladder`` whose plan holds (None: none). The ladder's bounds only
    loosen along it, so where its last rows fail every one fails: after the first rows, the last are tried, and the
    ones between only where the last hold (two QPs, not five, at a share that cannot keep any)."""
    def attempt(rows):
        try:
            return planned(rows)
        except ControllerError:  # the clearance and this J cannot both hold here
            return None

    out = attempt(ladder[0])
    if out is not None or len(ladder) == 1:
        return out
    last = attempt(ladder[-1])
    if last is None:
        return None
    for rows in ladder[1:-1]:
        out = attempt(rows)
        if out is not None:
            return out
    return last


def _solve(p, q, lbx, ubx, a_eq, b_eq, a_in=None, l_in=None, u_in=None):
    """min 1/2 z'Pz + q'z on lbx <= z <= ubx, a_eq z = b_eq: a dense active-set QP (DAQP through CasADi)."""
    import casadi as ca

    n = len(q)
    values = {"h": p, "g": q, "lbx": lbx, "ubx": ubx}
    spec = {"h": ca.Sparsity.dense(n, n)}
    blocks = [(a_eq, b_eq, b_eq)] if a_eq is not None else []
    if a_in is not None:
        blocks.append((a_in, l_in, u_in))
    if blocks:
        am = np.vstack([b[0] for b in blocks])
        spec["a"] = ca.Sparsity.dense(*am.shape)
        values.update(a=am, lba=np.concatenate([b[1] for b in blocks]), uba=np.concatenate([b[2] for b in blocks]))
    # DAQP's default of 1,000 active-set iterations is short for a window of 700 samples with most rate bounds active
    solver = ca.conic("reference_plan", "daqp", spec, {"error_on_fail": False, "print_time": False, "daqp": {"iter_limit": 100000}})
    # the arrays bound to the call (Function.buffer): a DM of the dense Hessian alone cost 50 ms; the same
    # numbers reach DAQP (every nonzero, column-major; the defaults where no value is given), bit for bit
    buf, evaluate = solver.buffer()
    inputs = [np.ascontiguousarray(np.ravel(values[solver.name_in(i)], order="F"), dtype=float) if solver.name_in(i) in values
              else np.full(solver.nnz_in(i), solver.default_in(i)) for i in range(solver.n_in())]
    outputs = [np.zeros(solver.nnz_out(i)) for i in range(solver.n_out())]
    for i, a in enumerate(inputs):
        buf.set_arg(i, memoryview(a))
    for i, r in enumerate(outputs):
        buf.set_res(i, memoryview(r))
    evaluate()
    z = outputs[solver.index_out("x")].copy()
    feasible = np.all(np.isfinite(z)) and np.all(z >= lbx - 1e-6) and np.all(z <= ubx + 1e-6)
    if a_eq is not None and feasible:  # a plan that misses its joins is no plan (checked: DAQP may report success)
        feasible = bool(np.max(np.abs(a_eq @ z - b_eq) / np.maximum(np.abs(a_eq).sum(axis=1), 1e-300)) <= 1e-6)
    if a_in is not None and feasible:
        scale = np.maximum(np.abs(a_in).sum(axis=1), 1e-300)
        feasible = bool(np.all((a_in @ z - l_in) / scale >= -1e-6) and np.all((u_in - a_in @ z) / scale >= -1e-6))
    stats = buf.stats()
    if not stats.get("success", False) or not feasible:
        raise ControllerError(f"sta-rate's feasible reference: the QP over {n} samples failed (DAQP status {stats.get('return_status')})")
    return z


def deviation(tay, n: int, ds: float, length: float, closed: bool, s: float, v: float, curvature: float, e: float, e_dot: float):
    """The reading as the deviation from the reference at arc length s (law.py's tables, tables.py):
    (rho + (rho_f - rho)(s), e - e_r(s), e_dot - v*e_r'(s)). Plain arithmetic, compiled with the law."""
    at = AT_REFERENCE * n
    dk = table_at(tay, at, tay, 0, n, ds, length, closed, s, 0.0)
    er = table_at(tay, at + n, tay, 0, n, ds, length, closed, s, 0.0)
    eq = table_at(tay, at + 2 * n, tay, 0, n, ds, length, closed, s, 0.0)
    return curvature + dk, e - er, e_dot - v * eq
