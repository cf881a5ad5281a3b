"""All metrics of one run in one flat dict of plain numbers.

Inputs are the simulator's trace columns (``SimResult.columns``). IWPEI uses
the given normalisers, or the run's own (max error, max steer) when None;
see :mod:`pathfollow.metrics.iwpei`. Any value that comes out NaN or
infinite (e.g. IWPEI of a run with zero error and zero steer) is reported as
None, never as NaN.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from pathfollow.io import clean_json as _plain
from pathfollow.metrics import cones as cone_metrics
from pathfollow.metrics import iwpei as iw
from pathfollow.metrics import tracking as tr


def _cone_xy(cones) -> tuple[np.ndarray, np.ndarray]:
    if hasattr(cones, "x") and hasattr(cones, "y"):
        return np.asarray(cones.x, dtype=float), np.asarray(cones.y, dtype=float)
    if isinstance(cones, Mapping):
        return np.asarray(cones["x"], dtype=float), np.asarray(cones["y"], dtype=float)
    arr = np.asarray(cones, dtype=float).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]


def compute_metrics(columns: Mapping[str, np.ndarray], *, vehicle, cones=None, norm_error: float | None = None, norm_steer: float | None = None, weights: Sequence[float] = iw.DEFAULT_WEIGHTS, control_dt: float) -> dict[str, Any]:
    weights = iw.check_weights(weights)
    t = np.asarray(columns["t"], dtype=float)
    e_trc, e_yaw, steer = iw._trace_signals(columns)
    duration = float(t[-1] - t[0]) if t.size else 0.0
    m: dict[str, Any] = {"duration_s": duration}
    m["iate"] = iw.iate(t, e_trc, e_yaw)
    m["iape"] = iw.iape(t, e_trc, e_yaw)
    m["iasa"] = iw.iasa(t, steer)
    own_e, own_d = iw.own_normalisers(e_trc, e_yaw, steer)
    ne = own_e if norm_error is None else float(norm_error)
    nd = own_d if norm_steer is None else float(norm_steer)
    m["iwpei_norm_error"] = ne
    m["iwpei_norm_steer"] = nd
    m["iwpei"] = iw.iwpei(m["iate"], m["iape"], m["iasa"], duration, ne, nd, weights) if (ne > 0 and nd > 0 and duration > 0) else None
    m["max_abs_lateral_error_m"] = tr.max_abs(e_trc)
    m["rms_lateral_error_m"] = tr.time_rms(t, e_trc)
    m["rms_heading_error_rad"] = tr.time_rms(t, columns["heading_error"])
    m["max_abs_heading_error_rad"] = tr.max_abs(columns["heading_error"])
    m["max_abs_yaw_rate_error_radps"] = tr.max_abs(e_yaw)
    m["max_abs_beta_rad"] = tr.max_abs(columns["beta"])
    m["max_abs_ay_mps2"] = tr.max_abs(columns["ay"])
    m["max_abs_steer_rad"] = tr.max_abs(steer)
    m["steer_tv_per_s"] = tr.steer_tv_per_s(t, steer)
    m["share_at_angle_limit"] = tr.share_at_angle_limit(steer, vehicle.max_steer_angle)
    m["share_at_rate_limit"] = tr.share_at_rate_limit(t, steer, vehicle.max_steer_rate)
    if cones is None:
        m["cone_hits"] = None
    else:
        cx, cy = _cone_xy(cones)
        m["cone_hits"] = cone_metrics.count_cone_hits(columns["x"], columns["y"], columns["yaw"], cx, cy, vehicle)
    m.update(tr.step_time_stats(columns["step_time_us"], control_dt))
    return {k: _plain(v) for k, v in m.items()}
