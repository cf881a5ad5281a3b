"""Cone hits from the car's rectangular footprint.

The footprint is the body rectangle: length x width, its front edge
``cg_to_front_axle + front_overhang`` ahead of the CG and its rear edge
``length`` behind that, centred laterally, rotated by the yaw. A cone (a
point) is hit when it lies inside the footprint at any instant; each cone is
counted once. The trace is resampled by linear interpolation (yaw unwrapped)
so consecutive poses are at most 0.1 m apart: the car cannot jump over a
cone between samples (a 33 m/s car moves 0.33 m per 10 ms sample).
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np
from numba import njit

MAX_STEP = 0.1  # m between checked poses


@njit(cache=True)
def _interp_at(u, values):
    """np.interp(u, arange(n), values), operation for operation (numpy's compiled loop)."""
    n = values.size
    if u >= n - 1:
        return values[n - 1]
    j = int(math.floor(u))
    if float(j) == u:
        return values[j]
    slope = values[j + 1] - values[j]  # numpy divides by xp[j+1] - xp[j], here exactly 1.0: the same bits
    out = slope * (u - float(j)) + values[j]
    if out != out:  # numpy's second try from the right end, then the flat case
        out = slope * (u - float(j + 1)) + values[j + 1]
        if out != out and values[j] == values[j + 1]:
            out = values[j]
    return out


@njit(cache=True)
def _resample(x, y, yaw, max_step, intervals):
    # compiled: scored for every run of a course with cones; as numpy calls it cost 0.5 ms a run
    n_sub = np.empty(intervals.size, dtype=np.int64)
    total = 1
    for q in range(intervals.size):
        i = intervals[q]
        n_sub[q] = max(1, int(math.ceil(math.hypot(x[i + 1] - x[i], y[i + 1] - y[i]) / max_step)))
        total += n_sub[q]
    px, py, pyaw = np.empty(total), np.empty(total), np.empty(total)
    at = 0
    for q in range(intervals.size):
        k = n_sub[q]
        for j in range(k):
            u = float(intervals[q]) + float(j) / float(k)  # i + j/k, as the vectorised form had it
            px[at], py[at], pyaw[at] = _interp_at(u, x), _interp_at(u, y), _interp_at(u, yaw)
            at += 1
    px[at], py[at], pyaw[at] = x[-1], y[-1], yaw[-1]
    return px, py, pyaw


@njit(cache=True)
def _search(sorted_values, value, right):
    """np.searchsorted(sorted_values, value, "right" if right else "left") for a finite sorted array
    (a plain loop compiles in a fraction of the time numpy's function takes numba)."""
    lo, hi = 0, sorted_values.size
    while lo < hi:
        mid = (lo + hi) // 2
        if sorted_values[mid] < value or (right and sorted_values[mid] == value):
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _intervals_near(x, sorted_cone_x, reach):
    """Indices of the sample intervals whose x span, widened by ``reach``, holds a cone's x: a pose
    between two samples lies on the segment joining them and the footprint reaches no farther
    than ``reach`` from it, so no other interval can touch a cone. (A NaN end holds none, as numpy's
    search put it past every cone.)"""
    picked = np.empty(max(x.size - 1, 0), dtype=np.int64)
    count = 0
    for i in range(x.size - 1):
        a, b = x[i], x[i + 1]
        if a != a or b != b:
            continue
        low, high = (a, b) if a < b else (b, a)
        if _search(sorted_cone_x, high + reach, True) > _search(sorted_cone_x, low - reach, False):
            picked[count] = i
            count += 1
    return picked[:count]


@njit(cache=True)
def _unwrap(p):
    """np.unwrap(p) (period 2 pi, jumps of at least pi), operation for operation."""
    up = p.copy()
    correction = 0.0  # numpy's cumulative sum of the corrections, in the same order
    for i in range(1, p.size):
        dd = p[i] - p[i - 1]
        shifted = dd + math.pi  # dd - interval_low
        m = np.fmod(shifted, 2.0 * math.pi)  # then numpy's floor-modulo correction
        if m != 0.0:
            if m < 0.0:
                m += 2.0 * math.pi
        else:
            m = 0.0
        ddmod = m - math.pi
        if ddmod == -math.pi and dd > 0:
            ddmod = math.pi
        ph_correct = 0.0 if abs(dd) < math.pi else ddmod - dd
        correction = correction + ph_correct
        up[i] = p[i] + correction
    return up


@njit(cache=True)
def _hits(px, py, pyaw, cx, cy, order, reach, length, width, front_from_cg):
    """Per cone (``order``: the cones by x): inside the footprint at some pose."""
    hit = np.zeros(cx.size, dtype=np.bool_)
    rear, half_width, reach2 = front_from_cg - length, 0.5 * width, reach * reach
    sorted_x = cx[order]
    margin = 1e-6 * (1.0 + reach)  # candidates by x, widened beyond any rounding; the exact test follows
    for p in range(px.size):
        if px[p] != px[p]:
            continue  # no cone is within reach of a NaN pose
        c = math.nan  # cos and sin of this pose's yaw, once a cone is near
        s = math.nan
        window = reach + margin + 1e-12 * abs(px[p])
        for q in range(_search(sorted_x, px[p] - window, False), sorted_x.size):
            if sorted_x[q] > px[p] + window:
                break
            k = order[q]
            if hit[k] or not (px[p] >= cx[k] - reach and px[p] <= cx[k] + reach):
                continue
            dx, dy = cx[k] - px[p], cy[k] - py[p]
            if not dx * dx + dy * dy <= reach2:
                continue
            if c != c:
                c, s = math.cos(pyaw[p]), math.sin(pyaw[p])
            lon = c * dx + s * dy  # the cone in body axes
            lat = -s * dx + c * dy
            if lon <= front_from_cg and lon >= rear and abs(lat) <= half_width:
                hit[k] = True
    return hit


def resample_poses(x, y, yaw, max_step: float = MAX_STEP, intervals: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses at most ``max_step`` apart along the trace (linear in x, y and unwrapped yaw: interval i
    holds ceil(length / max_step) poses at i + j/k); with ``intervals`` (indices i of the sample
    intervals [i, i+1]) only those intervals' poses, each the same bits as in the whole
    resampling, and the last sample."""
    x = np.ascontiguousarray(x, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    yaw = _unwrap(np.ascontiguousarray(yaw, dtype=float))
    if x.size < 2:
        return x, y, yaw
    picked = np.arange(x.size - 1, dtype=np.int64) if intervals is None else np.ascontiguousarray(intervals, dtype=np.int64)
    return _resample(x, y, yaw, float(max_step), picked)


def cones_hit(x, y, yaw, cone_x, cone_y, *, length: float, width: float, front_from_cg: float, max_step: float = MAX_STEP) -> np.ndarray:
    """Boolean per cone: inside the footprint at some pose of the (resampled) trajectory."""
    cx = np.ascontiguousarray(cone_x, dtype=float)
    cy = np.ascontiguousarray(cone_y, dtype=float)
    if cx.size == 0 or np.size(x) == 0:
        return np.zeros(cx.size, dtype=bool)
    reach = math.hypot(max(front_from_cg, length - front_from_cg), 0.5 * width)
    x = np.ascontiguousarray(x, dtype=float)
    # only the stretches of the trace near a cone are resampled (a lane change's cones span a
    # fifth of its course)
    order = np.argsort(cx, kind="stable")
    near = _intervals_near(x, cx[order], reach) if x.size >= 2 else None
    px, py, pyaw = resample_poses(x, y, yaw, max_step, near)
    return _hits(px, py, pyaw, cx, cy, order, float(reach), float(length), float(width), float(front_from_cg))


def count_cone_hits(x, y, yaw, cone_x, cone_y, vehicle) -> int:
    """Number of cones the body of ``vehicle`` (VehicleParams) touches, each counted once."""
    front = vehicle.cg_to_front_axle + vehicle.front_overhang
    return int(np.sum(cones_hit(x, y, yaw, cone_x, cone_y, length=vehicle.length, width=vehicle.width, front_from_cg=front)))


def cone_xy(cones) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(cones, "x") and hasattr(cones, "y"):
        return np.asarray(cones.x, dtype=float), np.asarray(cones.y, dtype=float)
    if isinstance(cones, Mapping):
        return np.asarray(cones["x"], dtype=float), np.asarray(cones["y"], dtype=float)
    arr = np.asarray(cones, dtype=float).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]
