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

MAX_STEP = 0.1  # m between checked poses


def resample_poses(x, y, yaw, max_step: float = MAX_STEP, intervals: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses at most ``max_step`` apart along the trace (linear in x, y and unwrapped yaw); with
    ``intervals`` (indices i of the sample intervals [i, i+1]) only those intervals' poses, each
    the same bits as in the whole resampling, and the last sample."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    if x.size < 2:
        return x, y, yaw
    step = np.hypot(np.diff(x), np.diff(y))
    n_sub = np.maximum(1, np.ceil(step / max_step).astype(int))
    first = np.arange(n_sub.size, dtype=float)
    if intervals is not None:
        first, n_sub = first[intervals], n_sub[intervals]
    # parameter u: sample index plus fractions inside each interval
    # (vectorised: i + j/k for j < k in interval i, the same floating-point operations as a loop)
    start = np.repeat(first, n_sub)
    k = np.repeat(n_sub, n_sub)
    j = np.arange(k.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)
    u = np.concatenate([start + j / k, np.array([x.size - 1.0])])
    idx = np.arange(x.size, dtype=float)
    return np.interp(u, idx, x), np.interp(u, idx, y), np.interp(u, idx, yaw)


def _intervals_near(x: np.ndarray, cone_x: np.ndarray, reach: float) -> np.ndarray:
    """Indices of the sample intervals whose x span, widened by ``reach``, holds a cone's x: a
    pose between two samples lies on the segment joining them and the footprint reaches no
    farther than ``reach`` from it, so no other interval can touch a cone."""
    sorted_cones = np.sort(cone_x)
    a, b = x[:-1], x[1:]
    lo = np.searchsorted(sorted_cones, np.minimum(a, b) - reach, "left")
    hi = np.searchsorted(sorted_cones, np.maximum(a, b) + reach, "right")
    return np.flatnonzero(hi > lo)


def cones_hit(x, y, yaw, cone_x, cone_y, *, length: float, width: float, front_from_cg: float, max_step: float = MAX_STEP) -> np.ndarray:
    """Boolean per cone: inside the footprint at some pose of the (resampled) trajectory."""
    cx = np.asarray(cone_x, dtype=float)
    cy = np.asarray(cone_y, dtype=float)
    hit = np.zeros(cx.size, dtype=bool)
    if cx.size == 0 or np.size(x) == 0:
        return hit
    reach = math.hypot(max(front_from_cg, length - front_from_cg), 0.5 * width)
    x = np.asarray(x, dtype=float)
    # only the stretches of the trace near a cone are resampled (a lane change's cones span a
    # fifth of its course)
    px, py, pyaw = resample_poses(x, y, yaw, max_step, _intervals_near(x, cx, reach) if x.size >= 2 else None)
    order = np.argsort(px, kind="stable")  # poses by x: each cone looks only at those within reach in x
    sorted_x = px[order]
    lo = np.searchsorted(sorted_x, cx - reach, "left")
    hi = np.searchsorted(sorted_x, cx + reach, "right")
    count = np.maximum(hi - lo, 0)
    if not count.any():
        return hit
    # every (cone, pose) pair within reach in x, flattened: cone ids and pose indices
    cone = np.repeat(np.arange(cx.size), count)
    offset = np.arange(cone.size) - np.repeat(np.cumsum(count) - count, count)
    pose = order[np.repeat(lo, count) + offset]
    dx = cx[cone] - px[pose]
    dy = cy[cone] - py[pose]
    near = dx * dx + dy * dy <= reach * reach
    cone, pose, dx, dy = cone[near], pose[near], dx[near], dy[near]
    c, s = np.cos(pyaw[pose]), np.sin(pyaw[pose])
    lon = c * dx + s * dy  # cone in body axes
    lat = -s * dx + c * dy
    inside = (lon <= front_from_cg) & (lon >= front_from_cg - length) & (np.abs(lat) <= 0.5 * width)
    hit[cone[inside]] = True
    return hit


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
