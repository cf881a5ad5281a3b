"""Clearance rows for ``sta-rate``'s feasible reference (option ``reference_clearance``; docs/paper-notes.md 5.13).

Why. The feasible reference (reference_plan.py) leaves the path where the path asks more a_y rate than J, and
minimises its offset in least squares without knowing what lies beside the path. On a course of cones that
the path passes closely (ISO 3888-1's default line keeps about 0.12 m to its cones at 80 km/h, a slalom's
path 0.10 m to each cone), a smoothed weave cuts towards the cones: on ISO 3888-1 at 80 km/h the law tracked the
reference within 1-2 cm where it struck them, so the reference itself took the car there.

What. Points the body must clear (``ReferencePath.obstacles``: a course's cones) become linear rows of the
reference's QP. The body is the design car's rectangle (``width`` b, ``length``, ``front_from_cg`` to the front
bumper), centred on the reference at a path sample i and turned with it by e_r' from the path's heading. A
point at (a, d) in the path's frame at sample i (a ahead, d to the left), alongside the body
(-(length - front_from_cg) <= a <= front_from_cg), is cleared by

    e_r(i) + a*e_r'(i) <= d - b/2 - c     for a point on the left (d > 0),
    e_r(i) + a*e_r'(i) >= d + b/2 + c     on the right,

the body's edge at the point's station, with c the clearance kept. Rule, no constant: c is the path's own
smallest clearance over all rows (min |d| - b/2, at least 0), so the reference never comes closer to any point
than the path comes to its closest one; where the path itself is closer than c to a point, the row only keeps
the reference from coming closer than the path (bound 0). Rows every ``stride`` samples (the QP's grid) and
only for points within ``reach`` of the body's side (farther ones cannot bind: the reference leaves the path
by decimetres).

The body's sideslip (option ``reference_sideslip``, paper-notes 5.14): the body points along the course less
its sideslip beta, so the rows read e_r + a*(e_r' - beta), with beta the rear axle's response to the
reference's a_y (body_sideslip.py; reference_plan.plan_window builds it). A body that swings can ask more than
the softest car can weave at J while keeping c; before J is raised the window then tries the :func:`ladder` of
smaller clearances c/1.5^k (k = 1..3, J's escalation's ratio) and 0, the body's edge on the point, and keeps
the first that holds (reference_plan tries 0 second: where it fails, so does every other).
"""

from __future__ import annotations

import weakref

import numpy as np

from pathfollow.controllers.sta_rate import reference_plan
from pathfollow.models import design_model

REACH_M = 1.0  # m beside the body: rows for points nearer than this (the reference's offsets are decimetres)


def alongside(x, y, heading, points, *, width: float, length: float, front_from_cg: float, stride: int = 1, reach: float = REACH_M):
    """Every (sample, point) pair with the point alongside the body at the sample (every ``stride``-th) and within
    ``reach`` of its side: (sample index, arm a, across d, free |d| - b/2) as arrays. Blocks of samples against
    the points inside each block's box, so that a long path with many points stays small in memory."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    at = np.arange(0, len(x), max(int(stride), 1))
    out: list[tuple] = []
    radius = max(front_from_cg, length - front_from_cg) + 0.5 * width + reach  # no point beyond this can make a row
    for lo in range(0, at.size if pts.shape[0] else 0, 256):
        i = at[lo:lo + 256]
        xi, yi, hi = np.asarray(x)[i], np.asarray(y)[i], np.asarray(heading)[i]
        box = ((pts[:, 0] >= xi.min() - radius) & (pts[:, 0] <= xi.max() + radius)
               & (pts[:, 1] >= yi.min() - radius) & (pts[:, 1] <= yi.max() + radius))
        near_pts = pts[box]
        if near_pts.shape[0] == 0:
            continue
        c, s = np.cos(hi)[:, None], np.sin(hi)[:, None]
        dx, dy = near_pts[None, :, 0] - xi[:, None], near_pts[None, :, 1] - yi[:, None]
        arm = dx * c + dy * s
        across = -dx * s + dy * c
        free = np.abs(across) - 0.5 * width
        r, j = np.nonzero((arm >= -(length - front_from_cg)) & (arm <= front_from_cg) & (free <= reach))
        out.append((i[r].astype(np.int64), arm[r, j], across[r, j], free[r, j]))
    if not out:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0), np.zeros(0)
    return tuple(np.concatenate([o[k] for o in out]) for k in range(4))


def clearance_rows(x, y, heading, points, *, width: float, length: float, front_from_cg: float, stride: int = 1,
                   reach: float = REACH_M):
    """(rows, c): rows = (sample index, arm a, lower, upper), one per point alongside the body at every
    ``stride``-th sample (lower = -inf for a point on the left, upper = +inf on the right), and c the clearance
    kept (module docstring). ``points``: (N, 2) world-frame positions."""
    return _rows_of(*alongside(x, y, heading, points, width=width, length=length, front_from_cg=front_from_cg, stride=stride,
                               reach=reach))


def _rows_of(idx, arm, across, free):
    if idx.size == 0:
        return (idx, arm, free, free), 0.0
    kept = max(float(free.min()), 0.0)
    return (idx, arm, *bounds_keeping(across, free, kept)), kept


def bounds_keeping(across, free, kept: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the rows that keep ``kept`` of clearance (the module docstring's rows; a row the path itself
    comes closer than ``kept`` keeps the path's own)."""
    room = np.maximum(np.asarray(free) - kept, 0.0)
    left = np.asarray(across) > 0.0
    return np.where(left, -np.inf, -room), np.where(left, room, np.inf)


RELAX_RATIO = 1.5  # the clearance ladder's ratio: J's escalation's (reference_plan.escalation)


def ladder(kept: float, steps: int = 3) -> tuple[float, ...]:
    """The smaller clearances tried where a window cannot keep ``kept`` at a share of J: kept/1.5^k, k = 1..steps,
    then 0 (the body's edge on the point)."""
    return tuple(kept / RELAX_RATIO**k for k in range(1, steps + 1)) + (0.0,)


def clearance_of(x, y, heading, points, e_r, e_r_slope, *, width: float, length: float, front_from_cg: float,
                 stride: int = 1, reach: float = REACH_M) -> float:
    """The smallest clearance of the body on a reference (offset ``e_r`` and slope ``e_r_slope`` on every sample)
    to the points alongside it, as the rows measure it: min of |d| - b/2 - side*(e_r + a*e_r') (inf: none)."""
    idx, arm, across, free = alongside(x, y, heading, points, width=width, length=length, front_from_cg=front_from_cg,
                                       stride=stride, reach=reach)
    if idx.size == 0:
        return float("inf")
    edge = np.asarray(e_r)[idx] + arm * np.asarray(e_r_slope)[idx]
    return float(np.min(free - np.sign(across) * edge))


_PATH_ROWS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # path -> {body and stride: (rows, c)}


def path_clearance_rows(path, *, width: float, length: float, front_from_cg: float, stride: int = 1):
    """:func:`clearance_rows` of a path's own samples and ``obstacles``, remembered per path object while it
    lives (the scenario registry hands every case of a sweep the same path: 0.4 ms a reset on ISO 3888-1);
    the arrays read-only."""
    return _path_rows(path, width, length, front_from_cg, stride)[:2]


def path_relaxed_bounds(path, *, width: float, length: float, front_from_cg: float, stride: int = 1) -> tuple:
    """The (lower, upper) bounds of :func:`path_clearance_rows`' rows at each clearance of :func:`ladder`,
    remembered with them."""
    return _path_rows(path, width, length, front_from_cg, stride)[2]


def _path_rows(path, width: float, length: float, front_from_cg: float, stride: int):
    memo = _PATH_ROWS.setdefault(path, {})
    key = (float(width), float(length), float(front_from_cg), int(stride))
    if key not in memo:
        idx, arm, across, free = alongside(path.x, path.y, path.heading, path.obstacles, width=width, length=length,
                                           front_from_cg=front_from_cg, stride=stride)
        rows, kept = _rows_of(idx, arm, across, free)
        relaxed = tuple(bounds_keeping(across, free, c) for c in ladder(kept)) if idx.size else ()
        for r in (*rows, *(b for pair in relaxed for b in pair)):
            r.setflags(write=False)
        memo[key] = (rows, kept, relaxed)
    return memo[key]


def reference_clearance(path, vehicle, top_share: float, sideslip: bool) -> tuple:
    """What sta-rate's reference plan takes for a path with obstacles (reference_plan.plan's rows, shares, sideslip,
    relaxed): the design car's rows on the QP's grid, J's escalation up to ``top_share`` (KM/Km) and, with
    ``sideslip``, the design model's coefficients with the ladder's bounds (body_sideslip.py)."""
    body = {"width": float(vehicle.width), "length": float(vehicle.length), "front_from_cg": float(vehicle.cg_to_front_axle + vehicle.front_overhang)}
    stride = reference_plan.plan_stride(path.ds)
    rows = path_clearance_rows(path, **body, stride=stride)[0]
    shares = reference_plan.escalation(top_share)
    if not sideslip:
        return rows, shares, None, ()
    return rows, shares, design_model.coefficients(vehicle), path_relaxed_bounds(path, **body, stride=stride)
