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


def resample_poses(x, y, yaw, max_step: float = MAX_STEP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    if x.size < 2:
        return x, y, yaw
    step = np.hypot(np.diff(x), np.diff(y))
    n_sub = np.maximum(1, np.ceil(step / max_step).astype(int))
    # parameter u: sample index plus fractions inside each interval
    # (vectorised: i + j/k for j < k in interval i, the same floating-point operations as a loop)
    start = np.repeat(np.arange(n_sub.size, dtype=float), n_sub)
    k = np.repeat(n_sub, n_sub)
    j = np.arange(k.size) - np.repeat(np.cumsum(n_sub) - n_sub, n_sub)
    u = np.concatenate([start + j / k, np.array([x.size - 1.0])])
    idx = np.arange(x.size, dtype=float)
    return np.interp(u, idx, x), np.interp(u, idx, y), np.interp(u, idx, yaw)


def cones_hit(x, y, yaw, cone_x, cone_y, *, length: float, width: float, front_from_cg: float, max_step: float = MAX_STEP) -> np.ndarray:
    """Boolean per cone: inside the footprint at some pose of the (resampled) trajectory."""
    cx = np.asarray(cone_x, dtype=float)
    cy = np.asarray(cone_y, dtype=float)
    hit = np.zeros(cx.size, dtype=bool)
    if cx.size == 0 or np.size(x) == 0:
        return hit
    px, py, pyaw = resample_poses(x, y, yaw, max_step)
    reach = math.hypot(max(front_from_cg, length - front_from_cg), 0.5 * width)
    order = np.argsort(px, kind="stable")  # poses by x: each cone looks only at those within reach in x
    sorted_x = px[order]
    for j in range(cx.size):
        lo, hi = np.searchsorted(sorted_x, cx[j] - reach, "left"), np.searchsorted(sorted_x, cx[j] + reach, "right")
        if lo >= hi:
            continue
        sel = order[lo:hi]
        dx = cx[j] - px[sel]
        dy = cy[j] - py[sel]
        near = dx * dx + dy * dy <= reach * reach
        if not np.any(near):
            continue
        c, s = np.cos(pyaw[sel][near]), np.sin(pyaw[sel][near])
        lon = c * dx[near] + s * dy[near]  # cone in body axes
        lat = -s * dx[near] + c * dy[near]
        inside = (lon <= front_from_cg) & (lon >= front_from_cg - length) & (np.abs(lat) <= 0.5 * width)
        hit[j] = bool(np.any(inside))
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
