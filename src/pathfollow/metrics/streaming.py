"""The trace metrics of the registry from a trace that arrives in chunks (a streamed run).

A long run streams its trace to disk (:class:`pathfollow.io.TraceWriter`); holding every
metric input in memory would cost 72 bytes a sample (260 MB for 200 km at 20 km/h).
:class:`StreamingMetrics` folds each chunk into running sums, maxima and counts, carrying
the chunk's last sample into the next so the trapezoids, differences and cone sweeps
across a chunk boundary are those of the whole trace. What cannot be folded keeps a
compact per-sample record: the time and the step times (float64, for the median and
the 99th percentile) and the steer's saturation side (int8, for the limit-cycle windows).
The numbers equal :func:`pathfollow.metrics.summary.compute_metrics` on the whole trace
up to the order of floating-point summation (tested).

Only the registry's own trace metrics are known here: :func:`supported` says whether
every registered trace metric is (a run with a metric registered by a user keeps the
metric inputs in memory instead).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from pathfollow.io import clean_json
from pathfollow.metrics import cones as cone_metrics
from pathfollow.metrics import iwpei as iw
from pathfollow.metrics import tracking as tr
from pathfollow.metrics.oscillation import limit_cycle_of_side, saturation_side
from pathfollow.metrics.registry import METRICS

_MAX = {"max_abs_lateral_error_m": "e", "max_abs_heading_error_rad": "heading", "max_abs_yaw_rate_error_radps": "eyaw",
        "max_abs_beta_rad": "beta", "max_abs_ay_mps2": "ay", "max_abs_steer_rad": "steer"}
KNOWN = frozenset({"duration_s", "iate", "iape", "iasa", "iwpei_fixed_norm_error", "iwpei_fixed_norm_steer", "iwpei_pct",
                   "iwpei_norm_error", "iwpei_norm_steer", "iwpei", *_MAX,
                   "iwpei_own_norm_error", "iwpei_own_norm_steer", "iwpei_own_pct", "iwpei_shared_pct",
                   "rms_lateral_error_m", "rms_heading_error_rad", "steer_tv_per_s", "share_at_angle_limit", "share_at_rate_limit",
                   "oscillation", "oscillation_share", "cone_hits", "step_time_median_us", "step_time_p99_us", "step_time_max_us",
                   "step_time_total_ms", "step_count", "samples_over_control_period"})


def supported() -> bool:
    return all(spec.name in KNOWN for spec in METRICS.values() if spec.source == "trace")


def _trapz_sum(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if y.size > 1 else 0.0


class StreamingMetrics:
    """``update(columns)`` per chunk (the trace columns of :data:`TRACE_INPUTS`, plus x, y, yaw with cones),
    then ``result()``: the registry's trace metrics, as ``compute_metrics`` gives them."""

    def __init__(self, *, vehicle, control_dt: float, cones=None, norm_error: float | None = None, norm_steer: float | None = None,
                 weights: Sequence[float] = iw.DEFAULT_WEIGHTS, fixed_norm: tuple[float, float] | None = None) -> None:
        self.vehicle, self.control_dt, self.cones, self.fixed_norm = vehicle, control_dt, cones, fixed_norm
        self.norm_error, self.norm_steer, self.weights = norm_error, norm_steer, iw.check_weights(weights)
        self.prev: dict[str, np.ndarray] | None = None
        self.t0: float | None = None
        self.n = 0
        self.sums = dict.fromkeys(("iate", "iape", "iasa", "e2", "heading2", "e2_plain", "heading2_plain", "tv", "at_angle", "at_rate", "rate_intervals"), 0.0)
        self.maxima = dict.fromkeys(_MAX.values(), 0.0)
        self.t_parts: list[np.ndarray] = []
        self.step_parts: list[np.ndarray] = []
        self.side_parts: list[np.ndarray] = []
        self.cone_x, self.cone_y = cone_metrics.cone_xy(cones) if cones is not None else (None, None)
        self.cone_hit = np.zeros(0 if cones is None else self.cone_x.size, dtype=bool)

    def update(self, columns) -> None:
        c = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
        c["e"], c["eyaw"], c["steer"] = iw._trace_signals(c)
        m = c["t"].size
        if m == 0:
            return
        if self.t0 is None:
            self.t0 = float(c["t"][0])
        keys = ("t", "e", "eyaw", "steer", "heading_error", *(("x", "y", "yaw") if self.cones is not None else ()))
        # with the previous chunk's last sample in front: intervals across the boundary count once
        w = {k: (np.concatenate((self.prev[k], c[k])) if self.prev is not None else c[k]) for k in keys}
        rel = w["t"] - self.t0
        combined = np.abs(w["e"]) + np.abs(w["eyaw"])
        s = self.sums
        s["iate"] += _trapz_sum(combined, rel)
        s["iape"] += _trapz_sum(rel * combined, rel)
        s["iasa"] += _trapz_sum(np.abs(w["steer"]), rel)
        s["e2"] += _trapz_sum(w["e"] ** 2, w["t"])
        s["heading2"] += _trapz_sum(w["heading_error"] ** 2, w["t"])
        s["e2_plain"] += float(np.sum(c["e"] ** 2))
        s["heading2_plain"] += float(np.sum(c["heading_error"] ** 2))
        s["tv"] += float(np.sum(np.abs(np.diff(w["steer"]))))
        s["at_angle"] += float(np.sum(np.abs(c["steer"]) >= (1.0 - tr.LIMIT_TOL) * self.vehicle.max_steer_angle))
        dt = np.diff(w["t"])
        ok = dt > 0
        if np.any(ok):
            rate = np.abs(np.diff(w["steer"])[ok]) / dt[ok]
            s["at_rate"] += float(np.sum(rate >= (1.0 - tr.LIMIT_TOL) * self.vehicle.max_steer_rate))
            s["rate_intervals"] += float(rate.size)
        for name in ("e", "eyaw", "steer"):
            self.maxima[name] = max(self.maxima[name], float(np.max(np.abs(c[name]))))
        for name, col in (("heading", "heading_error"), ("beta", "beta"), ("ay", "ay")):
            self.maxima[name] = max(self.maxima[name], float(np.max(np.abs(c[col]))))
        side = saturation_side(w["t"], w["steer"], self.vehicle.max_steer_angle, self.vehicle.max_steer_rate)
        self.side_parts.append(side[-m:].astype(np.int8))
        self.t_parts.append(c["t"].copy())
        self.step_parts.append(c["step_time_us"].copy())
        if self.cones is not None and self.cone_x.size:
            v = self.vehicle
            self.cone_hit |= cone_metrics.cones_hit(w["x"], w["y"], w["yaw"], self.cone_x, self.cone_y, length=v.length, width=v.width,
                                                    front_from_cg=v.cg_to_front_axle + v.front_overhang)
        self.n += m
        self.prev = {k: c[k][-1:] for k in keys}

    def result(self) -> dict[str, Any]:
        t = np.concatenate(self.t_parts) if self.t_parts else np.zeros(0)
        self.t_parts = []
        duration = float(t[-1] - t[0]) if t.size else 0.0
        s, mx = self.sums, self.maxima
        own_e, own_d = max(mx["e"], mx["eyaw"]), mx["steer"]
        e_norm = own_e if self.norm_error is None else float(self.norm_error)
        d_norm = own_d if self.norm_steer is None else float(self.norm_steer)

        def index(ne: float, nd: float) -> float | None:
            return iw.iwpei(s["iate"], s["iape"], s["iasa"], duration, ne, nd, self.weights) if (ne > 0 and nd > 0 and duration > 0) else None

        n_t = t.size
        fixed_index = None if self.fixed_norm is None else index(*self.fixed_norm)

        def rms(trapz_key: str, plain_key: str) -> float:
            if n_t >= 2 and duration > 0:
                return float(np.sqrt(s[trapz_key] / duration))
            return float(np.sqrt(s[plain_key] / n_t)) if n_t else 0.0

        side = np.concatenate(self.side_parts) if self.side_parts else np.zeros(0, dtype=np.int8)
        self.side_parts = []
        flag, share = limit_cycle_of_side(t, side)
        del side, t
        values: dict[str, Any] = {
            "duration_s": duration, "iate": s["iate"], "iape": s["iape"], "iasa": s["iasa"],
            "iwpei_fixed_norm_error": None if self.fixed_norm is None else float(self.fixed_norm[0]),
            "iwpei_fixed_norm_steer": None if self.fixed_norm is None else float(self.fixed_norm[1]),
            "iwpei_pct": None if fixed_index is None else 100.0 * fixed_index,
            "iwpei_norm_error": e_norm, "iwpei_norm_steer": d_norm,
            "iwpei": index(e_norm, d_norm),
            "iwpei_own_norm_error": own_e, "iwpei_own_norm_steer": own_d,
            "iwpei_own_pct": None if index(own_e, own_d) is None else 100.0 * index(own_e, own_d),
            "iwpei_shared_pct": None if (self.norm_error is None and self.norm_steer is None) or index(e_norm, d_norm) is None else 100.0 * index(e_norm, d_norm),
            **{name: mx[key] for name, key in _MAX.items()},
            "rms_lateral_error_m": rms("e2", "e2_plain"), "rms_heading_error_rad": rms("heading2", "heading2_plain"),
            "steer_tv_per_s": s["tv"] / duration if duration > 0 else 0.0,
            "share_at_angle_limit": s["at_angle"] / self.n if self.n else 0.0,
            "share_at_rate_limit": s["at_rate"] / s["rate_intervals"] if s["rate_intervals"] else 0.0,
            "oscillation": flag, "oscillation_share": share,
            "cone_hits": int(np.sum(self.cone_hit)) if self.cones is not None else None,
        }
        steps = np.concatenate(self.step_parts) if self.step_parts else np.zeros(0)
        self.step_parts = []
        values.update(tr.step_time_stats(steps, self.control_dt))
        return {spec.name: clean_json(values[spec.name]) for spec in METRICS.values() if spec.source == "trace"}
