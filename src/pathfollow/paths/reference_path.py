"""Arc-length parametrised reference path and the projection of the car onto it.

The path is stored as samples at a uniform arc-length spacing ``ds``: position,
heading (unwrapped, continuous), curvature and the speed profile. Between
samples, position is a chord (error ds^2*kappa/8: 0.06 mm at ds = 0.1 m and
kappa = 0.05 1/m) while heading, curvature and speed are interpolated
linearly, so the quantities controllers use are continuous.

Projection (the Frenet interface of HighwayEnv's ``AbstractLane``) searches a
fixed window of segments around the previous arc length, never the whole
path: it costs O(1) per step and cannot jump to another branch of a path that
comes close to itself. A global search is made once, when no hint exists.
Lateral error is positive when the point is left of the path (ISO 8855).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from pathfollow.errors import ValidationError
from pathfollow.params import limits

DEFAULT_DS = 0.1  # m
DEFAULT_WINDOW = 8.0  # m searched either side of the hint


class Projection(NamedTuple):
    s: float
    lateral_error: float
    heading: float
    curvature: float
    speed: float
    index: int  # type: ignore[assignment]  # a field, not tuple.index (mypy's NamedTuple rule)


@njit(cache=True)
def _segment(xs, ys, n_points, closed, i):
    """Endpoints of segment i (i may be any integer on a closed path)."""
    if closed:
        i = i % n_points
        j = (i + 1) % n_points
    else:
        j = i + 1
    return i, xs[i], ys[i], xs[j], ys[j]


@njit(cache=True)
def project_point(xs, ys, ds, length, closed, px, py, i_hint, window):
    """Project (px, py) onto the path; search ``window`` segments either side of ``i_hint``.

    Returns (s, lateral_error, segment_index, t). With ``i_hint < 0`` every
    segment is searched. On an open path the first and last segments extend
    past the ends, so s may be negative or above the length.
    """
    n = xs.shape[0]
    n_seg = n if closed else n - 1
    if i_hint < 0:
        lo = 0
        hi = n_seg - 1
    else:
        lo = i_hint - window
        hi = i_hint + window
        if not closed:
            lo = max(lo, 0)
            hi = min(hi, n_seg - 1)
    best_d2 = 1e300
    best_i = 0
    best_t = 0.0
    best_e = 0.0
    for k in range(lo, hi + 1):
        i, ax, ay, bx, by = _segment(xs, ys, n, closed, k)
        dx = bx - ax
        dy = by - ay
        l2 = dx * dx + dy * dy
        t = ((px - ax) * dx + (py - ay) * dy) / l2
        t_c = t
        if t_c < 0.0 and not (not closed and i == 0):
            t_c = 0.0
        if t_c > 1.0 and not (not closed and i == n_seg - 1):
            t_c = 1.0
        fx = ax + t_c * dx
        fy = ay + t_c * dy
        d2 = (px - fx) ** 2 + (py - fy) ** 2
        if d2 < best_d2:
            best_d2 = d2
            best_i = i
            best_t = t_c
            # signed distance to the segment's line: positive left of travel
            best_e = (dx * (py - ay) - dy * (px - ax)) / math.sqrt(l2)
    # at a vertex the distance is to the point; keep the sign of the line
    if best_t <= 0.0 or best_t >= 1.0:
        i, ax, ay, bx, by = _segment(xs, ys, n, closed, best_i)
        fx = ax + best_t * (bx - ax)
        fy = ay + best_t * (by - ay)
        dist = math.sqrt((px - fx) ** 2 + (py - fy) ** 2)
        best_e = dist if best_e >= 0.0 else -dist
    s = (best_i + best_t) * ds
    if closed:
        s = s % length
    return s, best_e, best_i, best_t


@njit(cache=True)
def interp_uniform(values, ds, closed, s):
    """Linear interpolation of samples at uniform spacing ``ds`` (clamped on open paths)."""
    n = values.shape[0]
    if closed:
        length = n * ds
        s = s % length
        f = s / ds
        i = int(math.floor(f))
        t = f - i
        i = i % n
        j = (i + 1) % n
        return values[i] + t * (values[j] - values[i])
    f = s / ds
    if f <= 0.0:
        return values[0]
    if f >= n - 1:
        return values[n - 1]
    i = int(math.floor(f))
    t = f - i
    return values[i] + t * (values[i + 1] - values[i])


@njit(cache=True)
def position_scalar(xs, ys, ds, closed, s, lateral):
    """Point at arc length s offset ``lateral`` to the left of the chord (scalar, compiled)."""
    n = xs.shape[0]
    if closed:
        length = n * ds
        s = s % length
        n_seg = n
    else:
        n_seg = n - 1
    f = s / ds
    i = int(math.floor(f))
    if i < 0:
        i = 0
    elif i > n_seg - 1:
        i = n_seg - 1
    t = f - i
    j = (i + 1) % n if closed else i + 1
    dx = xs[j] - xs[i]
    dy = ys[j] - ys[i]
    norm = math.sqrt(dx * dx + dy * dy)
    return xs[i] + t * dx - lateral * dy / norm, ys[i] + t * dy + lateral * dx / norm


@njit(cache=True)
def interp_heading(heading, ds, closed, turn, s):
    """Heading at s; on a closed path the unwrapped heading gains ``turn`` per lap."""
    n = heading.shape[0]
    if closed:
        length = n * ds
        laps = math.floor(s / length)
        s = s - laps * length
        f = s / ds
        i = int(math.floor(f))
        t = f - i
        i = i % n
        if i == n - 1:
            h0 = heading[i]
            h1 = heading[0] + turn
        else:
            h0 = heading[i]
            h1 = heading[i + 1]
        return h0 + t * (h1 - h0)
    return interp_uniform(heading, ds, closed, s)


@dataclass(frozen=True, eq=False)
class ReferencePath:
    """Reference path sampled at uniform arc length.

    Build it with :meth:`from_waypoints`, :meth:`from_curvature` or
    :meth:`from_csv`. On a closed path the samples do not repeat the first
    point; the last segment joins the last sample to the first.
    """

    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    speed: np.ndarray
    ds: float
    closed: bool = False
    name: str = "path"
    fit: Any = None  # PathFit: how the loader read measured points (tolerance, deviations), None for a built path
    obstacles: np.ndarray | None = None  # (N, 2) world-frame points beside the path the car's body must clear (a course's cones)

    def __post_init__(self) -> None:
        n = self.x.shape[0]
        for field in ("y", "heading", "curvature", "speed"):
            if getattr(self, field).shape != (n,):
                raise ValidationError(f"path.{field}", getattr(self, field).shape, f"must have shape ({n},)")
        if n < 2:
            raise ValidationError("path", n, "needs at least two samples")
        for field in ("x", "y", "heading", "curvature", "speed"):
            arr = getattr(self, field)
            if not np.all(np.isfinite(arr)):
                raise ValidationError(f"path.{field}", "non-finite", "all values must be finite")
            arr.setflags(write=False)
        if self.obstacles is not None:
            pts = np.ascontiguousarray(self.obstacles, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2:
                raise ValidationError("path.obstacles", pts.shape, "must be an (N, 2) array of x, y points")
            if not np.all(np.isfinite(pts)):
                raise ValidationError("path.obstacles", "non-finite", "all points must be finite")
            pts.setflags(write=False)
            object.__setattr__(self, "obstacles", pts)
        top = float(np.max(self.speed))
        if top > limits.MAX_SPEED + 1e-9:
            raise ValidationError("path.speed", f"{top * 3.6:g} km/h", limits.speed_kmh_text())
        if float(np.min(self.speed)) < 0.0:
            raise ValidationError("path.speed", f"{float(np.min(self.speed)) * 3.6:g} km/h", "speeds must be >= 0")

    # ------------------------------------------------------------------ geometry
    @property
    def n_points(self) -> int:
        return int(self.x.shape[0])

    @property
    def length(self) -> float:
        n_seg = self.n_points if self.closed else self.n_points - 1
        return n_seg * self.ds

    @property
    def total_turn(self) -> float:
        """Heading gained over the whole path (2*pi*k on a closed loop)."""
        if self.closed:
            return float(self.heading[-1] - self.heading[0] + self.curvature[-1] * self.ds)
        return float(self.heading[-1] - self.heading[0])

    @functools.cached_property
    def s(self) -> np.ndarray:
        s = np.arange(self.n_points) * self.ds
        s.setflags(write=False)
        return s

    def _interp(self, values: np.ndarray, s: np.ndarray | float) -> np.ndarray | float:
        if self.closed:
            s = np.mod(s, self.length)
            xp = np.append(self.s, self.length)
            fp = np.append(values, values[0])
            return np.interp(s, xp, fp)
        return np.interp(s, self.s, values)

    def position(self, s: np.ndarray | float, lateral: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray] | tuple[float, float]:
        """Point at arc length s, offset ``lateral`` to the left (chord normal)."""
        if isinstance(s, float) and isinstance(lateral, float):
            return position_scalar(self.x, self.y, self.ds, self.closed, s, lateral)
        s_arr = np.asarray(s, dtype=float)
        if self.closed:
            s_arr = np.mod(s_arr, self.length)
            n_seg = self.n_points
        else:
            n_seg = self.n_points - 1
        f = s_arr / self.ds
        i = np.clip(np.floor(f).astype(int), 0, n_seg - 1)
        t = f - i
        j = (i + 1) % self.n_points if self.closed else i + 1
        dx = self.x[j] - self.x[i]
        dy = self.y[j] - self.y[i]
        norm = np.hypot(dx, dy)
        px = self.x[i] + t * dx - lateral * dy / norm
        py = self.y[i] + t * dy + lateral * dx / norm
        if np.ndim(s) == 0 and np.ndim(lateral) == 0:
            return float(px), float(py)
        return px, py

    def heading_at(self, s: np.ndarray | float) -> np.ndarray | float:
        if self.closed:
            s_arr = np.asarray(s, dtype=float)
            laps = np.floor(s_arr / self.length)
            xp = np.append(self.s, self.length)
            fp = np.append(self.heading, self.heading[0] + self.total_turn)
            out = np.interp(s_arr - laps * self.length, xp, fp) + laps * self.total_turn
            return float(out) if np.ndim(s) == 0 else out
        out = np.interp(s, self.s, self.heading)
        return float(out) if np.ndim(s) == 0 else out

    def curvature_at(self, s: np.ndarray | float) -> np.ndarray | float:
        out = self._interp(self.curvature, s)
        return float(out) if np.ndim(s) == 0 else out

    def speed_at(self, s: np.ndarray | float) -> np.ndarray | float:
        out = self._interp(self.speed, s)
        return float(out) if np.ndim(s) == 0 else out

    def window_segments(self, window_m: float = DEFAULT_WINDOW) -> int:
        return max(2, int(math.ceil(window_m / self.ds)))

    def project(self, x: float, y: float, s_hint: float | None = None, window_m: float = DEFAULT_WINDOW) -> Projection:
        """Nearest path point to (x, y): near ``s_hint`` when given, else a global search."""
        if s_hint is None:
            i_hint = -1
        else:
            i_hint = int(math.floor((s_hint % self.length if self.closed else s_hint) / self.ds))
        s, e, i, _t = project_point(self.x, self.y, self.ds, self.length, self.closed, float(x), float(y), i_hint, self.window_segments(window_m))
        return Projection(s, e, interp_heading(self.heading, self.ds, self.closed, self.total_turn, s), interp_uniform(self.curvature, self.ds, self.closed, s), interp_uniform(self.speed, self.ds, self.closed, s), i)

    def kernel_arrays(self) -> tuple:
        """Arrays and scalars the compiled simulator kernel needs."""
        return (self.x, self.y, self.heading, self.curvature, self.speed, self.ds, self.length, self.closed, self.total_turn)

    def with_speed(self, speed: np.ndarray | float) -> "ReferencePath":
        sp = np.broadcast_to(np.asarray(speed, dtype=float), self.x.shape).copy()
        if np.any(sp < 0):
            raise ValidationError("path.speed", float(sp.min()), "speeds must be >= 0")
        return ReferencePath(self.x.copy(), self.y.copy(), self.heading.copy(), self.curvature.copy(), sp, self.ds, self.closed, self.name, self.fit,
                             self.obstacles)

    def with_obstacles(self, points) -> "ReferencePath":
        """This path with ``points`` ((N, 2), world frame; None: none) as the points its car's body must clear."""
        return dataclasses.replace(self, obstacles=None if points is None else np.asarray(points, dtype=float))

    def to_frame(self):
        import pandas as pd

        return pd.DataFrame({"s": self.s, "x": self.x, "y": self.y, "heading": self.heading, "kappa": self.curvature, "v_mps": self.speed})

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_curvature(
        cls,
        s_knots: np.ndarray,
        kappa_knots: np.ndarray,
        speed: float | np.ndarray | None = None,
        *,
        x0: float = 0.0,
        y0: float = 0.0,
        heading0: float = 0.0,
        ds: float = DEFAULT_DS,
        closed: bool = False,
        name: str = "path",
        speed_s: np.ndarray | None = None,
    ) -> "ReferencePath":
        """Path from a piecewise-linear curvature profile kappa(s) (clothoids between knots).

        ``speed`` is a constant (m/s), or values at ``speed_s`` (default: the knots).
        """
        from pathfollow.paths.builders import integrate_curvature

        return integrate_curvature(cls, s_knots, kappa_knots, speed, x0=x0, y0=y0, heading0=heading0, ds=ds, closed=closed, name=name, speed_s=speed_s)

    @classmethod
    def from_waypoints(
        cls,
        x: np.ndarray,
        y: np.ndarray,
        speed: float | np.ndarray | None = None,
        *,
        closed: bool = False,
        ds: float = DEFAULT_DS,
        name: str = "path",
    ) -> "ReferencePath":
        """Curvature-continuous path through waypoints (cubic spline on chord length).

        ``speed`` is a constant or one value per waypoint (m/s).
        """
        from pathfollow.paths.builders import spline_waypoints

        return spline_waypoints(cls, x, y, speed, closed=closed, ds=ds, name=name)

    @classmethod
    def from_csv(cls, filename, speed_kmh: float | None = None, *, closed: bool | None = None, ds: float = DEFAULT_DS,
                 smoothing: float | None = None) -> "ReferencePath":
        """Path from a CSV with columns x, y and a speed column v_mps (m/s) or v_kmh (km/h) (see load_waypoints_csv):
        a smoothing fit of the points within ``smoothing`` m (None: a tolerance chosen from their noise; 0: through them)."""
        from pathfollow.paths.csv_files import load_waypoints_csv

        return load_waypoints_csv(cls, filename, speed_kmh, closed=closed, ds=ds, smoothing=smoothing)
