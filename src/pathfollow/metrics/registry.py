"""Every metric of a run, declared once: name, unit, description, how it aggregates, how it is computed.

A :class:`MetricSpec` is the single place a metric lives. ``metrics.json`` has
one key per spec (in registry order), and the tables read their columns from
:data:`VIEWS` (named column lists of metric names), so adding a metric is one
entry here (its computation may call a helper in ``tracking.py`` or
``iwpei.py``), plus its name in the views that should show it.

``aggregate`` says how the run's samples reduce to the one number (``max``
of the absolute value, time-weighted ``rms``, trapezoidal ``integral``...);
``source`` whether the number is computed from the trace columns (``trace``),
recorded by the run itself (``run``: status, times, solver counters) or judged
from the other metrics once they are all known (``verdict``: the run's
``verdict`` and its reason, :mod:`pathfollow.metrics.verdict`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from pathfollow.errors import ValidationError, unknown_name
from pathfollow.metrics import cones as cone_metrics
from pathfollow.metrics import iwpei as iw
from pathfollow.metrics import tracking as tr
from pathfollow.metrics import verdict as verdict_rules
from pathfollow.metrics.oscillation import limit_cycle
from pathfollow.registry import Registry

AGGREGATES = ("integral", "index", "normaliser", "max", "rms", "total-variation", "share", "flag", "count", "median", "p99", "sum", "duration", "ratio", "label")
SOURCES = ("trace", "run", "verdict")


@dataclasses.dataclass(frozen=True)
class TraceSignals:
    """What the trace metrics are computed from (one run's trace columns and its settings)."""

    columns: Mapping[str, np.ndarray]
    vehicle: Any
    control_dt: float
    cones: Any = None
    norm_error: float | None = None
    norm_steer: float | None = None
    weights: tuple[float, float, float] = iw.DEFAULT_WEIGHTS
    fixed_norm: tuple[float, float] | None = None  # (E, D) of the reference alone: iwpei_pct (None: not known, e.g. a bare trace)

    @functools.cached_property
    def t(self) -> np.ndarray:
        return np.asarray(self.columns["t"], dtype=float)

    @functools.cached_property
    def errors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e_trc, e_yawrate, steer) as IWPEI reads them."""
        return iw._trace_signals(self.columns)

    @functools.cached_property
    def own_normalisers(self) -> tuple[float, float]:
        return iw.own_normalisers(*self.errors)

    @functools.cached_property
    def limit_cycle(self) -> tuple[bool, float]:
        return limit_cycle(self.t, self.errors[2], self.vehicle.max_steer_angle, self.vehicle.max_steer_rate)

    @functools.cached_property
    def step_times(self) -> dict[str, Any]:
        return tr.step_time_stats(self.columns["step_time_us"], self.control_dt)


@dataclasses.dataclass(frozen=True)
class MetricSpec:
    """One metric. ``compute(signals, so_far)`` for trace metrics, ``compute(result)`` for run metrics,
    ``compute(metrics)`` (every trace and run metric of the run) for the verdict."""

    name: str
    unit: str
    description: str
    aggregate: str
    compute: Callable[..., Any]
    source: str = "trace"
    better: str | None = "lower"  # "lower", "higher" or None (not a score)

    def __post_init__(self) -> None:
        if self.aggregate not in AGGREGATES:
            raise ValidationError(f"metric {self.name}.aggregate", self.aggregate, f"known: {', '.join(AGGREGATES)}")
        if self.source not in SOURCES:
            raise ValidationError(f"metric {self.name}.source", self.source, f"known: {', '.join(SOURCES)}")
        if self.better not in ("lower", "higher", None):
            raise ValidationError(f"metric {self.name}.better", self.better, "known: lower, higher, None")


METRICS: Registry[MetricSpec] = Registry("metric")


def register_metric(spec: MetricSpec, *, replace: bool = False) -> MetricSpec:
    """Add a metric; it then appears in every run's metrics (and in the views that name it)."""
    METRICS.register(spec.name, spec, replace=replace)
    return spec


def metric(name: str) -> MetricSpec:
    return METRICS[name]


def _iwpei(s: TraceSignals, m: dict[str, Any]) -> float | None:
    ne, nd, duration = m["iwpei_norm_error"], m["iwpei_norm_steer"], m["duration_s"]
    return iw.iwpei(m["iate"], m["iape"], m["iasa"], duration, ne, nd, s.weights) if (ne > 0 and nd > 0 and duration > 0) else None


def _iwpei_own_pct(s: TraceSignals, m: dict[str, Any]) -> float | None:
    ne, nd, duration = m["iwpei_own_norm_error"], m["iwpei_own_norm_steer"], m["duration_s"]
    return 100.0 * iw.iwpei(m["iate"], m["iape"], m["iasa"], duration, ne, nd, s.weights) if (ne > 0 and nd > 0 and duration > 0) else None


def _iwpei_pct(s: TraceSignals, m: dict[str, Any]) -> float | None:
    ne, nd, duration = m["iwpei_fixed_norm_error"], m["iwpei_fixed_norm_steer"], m["duration_s"]
    if ne is None or nd is None or not duration > 0:
        return None
    return 100.0 * iw.iwpei(m["iate"], m["iape"], m["iasa"], duration, ne, nd, s.weights)


def _cone_hits(s: TraceSignals, m: dict[str, Any]) -> int | None:
    if s.cones is None:
        return None
    cx, cy = cone_metrics.cone_xy(s.cones)
    c = s.columns
    return cone_metrics.count_cone_hits(c["x"], c["y"], c["yaw"], cx, cy, s.vehicle)


def _step(key: str) -> Callable[[TraceSignals, dict], Any]:
    return lambda s, m: s.step_times[key]


def _spec(name, unit, description, aggregate, compute, **kw) -> MetricSpec:
    return register_metric(MetricSpec(name, unit, description, aggregate, compute, **kw))


# ---------------------------------------------------------------- run metrics
_spec("status", "-", "how the run ended: completed, off-path, spun, diverged or timeout", "label", lambda r: r.status, source="run", better=None)
_spec("sim_time_s", "s", "simulated time at the end of the run", "duration", lambda r: r.sim_time_s, source="run", better=None)
_spec("wall_time_s", "s", "wall-clock time of the simulation loop", "duration", lambda r: r.wall_time_s, source="run")
_spec("real_time_factor", "-", "simulated time per wall-clock second", "ratio",
      lambda r: (r.sim_time_s / r.wall_time_s) if r.wall_time_s > 0 else None, source="run", better="higher")
# ---------------------------------------------------------------- trace metrics (paper eqs. 47-50 first)
_spec("duration_s", "s", "manoeuvre duration T (first to last trace sample)", "duration",
      lambda s, m: float(s.t[-1] - s.t[0]) if s.t.size else 0.0, better=None)
_spec("iate", "m*s+rad", "eq. 47: integral of |e_trc| + |e_yawrate|", "integral", lambda s, m: iw.iate(s.t, *s.errors[:2]))
_spec("iape", "m*s^2+rad*s", "eq. 48: time-weighted integral of |e_trc| + |e_yawrate|", "integral", lambda s, m: iw.iape(s.t, *s.errors[:2]))
_spec("iasa", "rad*s", "eq. 49: integral of |delta_f|", "integral", lambda s, m: iw.iasa(s.t, s.errors[2]))
_spec("iwpei_fixed_norm_error", "SI", "fixed IWPEI normaliser E of the reference alone: its peak yaw rate V*kappa, floor 0.05 (docs/paper-notes.md 7.1)",
      "normaliser", lambda s, m: None if s.fixed_norm is None else float(s.fixed_norm[0]), better=None)
_spec("iwpei_fixed_norm_steer", "rad", "fixed IWPEI normaliser D of the reference alone: its peak eq. 8 steer on the design car, floor 0.01 rad",
      "normaliser", lambda s, m: None if s.fixed_norm is None else float(s.fixed_norm[1]), better=None)
_spec("iwpei_pct", "%", "the primary IWPEI: eq. 50 in percent on the fixed normalisers of the reference (iwpei_fixed_norm_*), the same for "
      "every run on that path and speed, so comparable across runs, comparisons, sweeps and days", "index", _iwpei_pct)
_spec("iwpei_norm_error", "SI", "IWPEI normaliser E = max(|e_trc|, |e_yawrate|) (the run's own unless shared)", "normaliser",
      lambda s, m: s.own_normalisers[0] if s.norm_error is None else float(s.norm_error), better=None)
_spec("iwpei_norm_steer", "rad", "IWPEI normaliser D = max|delta_f| (the run's own unless shared)", "normaliser",
      lambda s, m: s.own_normalisers[1] if s.norm_steer is None else float(s.norm_steer), better=None)
_spec("iwpei", "-", "eq. 50 as a fraction, on the normalisers in use (iwpei_normalisation): the run's own in a run, the comparison's in a comparison",
      "index", _iwpei)
_spec("iwpei_own_norm_error", "SI", "this run's own E = max(max|e_trc|, max|e_yawrate|), never shared", "normaliser",
      lambda s, m: s.own_normalisers[0], better=None)
_spec("iwpei_own_norm_steer", "rad", "this run's own D = max|delta_f|, never shared", "normaliser", lambda s, m: s.own_normalisers[1], better=None)
_spec("iwpei_own_pct", "%", "eq. 50 in percent on this run's own normalisers: comparable only with itself (a bad run is scored against its own large errors)",
      "index", _iwpei_own_pct)
_spec("iwpei_shared_pct", "%", "eq. 50 in percent on normalisers shared by every run of a comparison (None in a single run): comparable within that comparison only",
      "index", lambda s, m: None if (s.norm_error is None and s.norm_steer is None) or m["iwpei"] is None else 100.0 * m["iwpei"])
_spec("max_abs_lateral_error_m", "m", "largest |lateral error| at the CG", "max", lambda s, m: tr.max_abs(s.errors[0]))
_spec("rms_lateral_error_m", "m", "time-weighted RMS lateral error at the CG", "rms", lambda s, m: tr.time_rms(s.t, s.errors[0]))
_spec("rms_heading_error_rad", "rad", "time-weighted RMS heading error", "rms", lambda s, m: tr.time_rms(s.t, s.columns["heading_error"]))
_spec("max_abs_heading_error_rad", "rad", "largest |heading error|", "max", lambda s, m: tr.max_abs(s.columns["heading_error"]))
_spec("max_abs_yaw_rate_error_radps", "rad/s", "largest |yaw rate - reference yaw rate|", "max", lambda s, m: tr.max_abs(s.errors[1]))
_spec("max_abs_beta_rad", "rad", "largest |sideslip angle|", "max", lambda s, m: tr.max_abs(s.columns["beta"]))
_spec("max_abs_ay_mps2", "m/s^2", "largest |lateral acceleration|", "max", lambda s, m: tr.max_abs(s.columns["ay"]))
_spec("max_abs_steer_rad", "rad", "largest |applied road-wheel steer|", "max", lambda s, m: tr.max_abs(s.errors[2]))
_spec("steer_tv_per_s", "rad/s", "total variation of the applied steer per second", "total-variation", lambda s, m: tr.steer_tv_per_s(s.t, s.errors[2]))
_spec("share_at_angle_limit", "-", "share of samples with the steer at its angle limit", "share",
      lambda s, m: tr.share_at_angle_limit(s.errors[2], s.vehicle.max_steer_angle))
_spec("share_at_rate_limit", "-", "share of intervals with the steer at its rate limit", "share",
      lambda s, m: tr.share_at_rate_limit(s.t, s.errors[2], s.vehicle.max_steer_rate))
_spec("oscillation", "-", "sustained limit cycle of the steer between its limits (pathfollow.metrics.oscillation): a completed run can hide one",
      "flag", lambda s, m: s.limit_cycle[0])
_spec("oscillation_share", "-", "share of samples inside the windows that qualify as a limit cycle", "share", lambda s, m: s.limit_cycle[1])
_spec("cone_hits", "-", "cones the car body touched (None: the scenario has no cones)", "count", _cone_hits)
_spec("step_time_median_us", "us", "median controller compute time per sample", "median", _step("step_time_median_us"))
_spec("step_time_p99_us", "us", "99th percentile of the controller compute time per sample", "p99", _step("step_time_p99_us"))
_spec("step_time_max_us", "us", "largest controller compute time of one sample", "max", _step("step_time_max_us"))
_spec("step_time_total_ms", "ms", "total controller compute time of the run", "sum", _step("step_time_total_ms"))
_spec("step_count", "-", "controller samples with a measured compute time", "count", _step("step_count"), better=None)
_spec("samples_over_control_period", "-", "samples whose compute time exceeded the control period", "count", _step("samples_over_control_period"))
# ---------------------------------------------------------------- run metrics reported after the trace metrics
_spec("solver_failures", "-", "samples where the controller's solver failed and its fallback steered", "count",
      lambda r: int(r.controller_stats.get("solver_failures", 0)), source="run")
# ---------------------------------------------------------------- the verdict, judged from the metrics above (metrics/verdict.py)
_spec("verdict", "-", "pass, or fail: completed, no oscillation flagged, no cone hit (pathfollow.metrics.verdict)", "label",
      lambda m: verdict_rules.judge(m)[0], source="verdict", better=None)
_spec("verdict_reason", "-", "why the run failed (off-path, spun, oscillation, cones, ...; None when it passed)", "label",
      lambda m: verdict_rules.judge(m)[1], source="verdict", better=None)

# The trace columns the trace metrics read (a streamed run keeps only these in memory; cones add CONE_INPUTS).
TRACE_INPUTS = ("t", "lateral_error", "yaw_rate", "yaw_rate_ref", "steer", "heading_error", "beta", "ay", "step_time_us")
CONE_INPUTS = ("x", "y", "yaw")

# Metrics that depend on the IWPEI normalisers: rescaled when a comparison shares them
# (renormalise also sets iwpei_shared_pct and iwpei_normalisation; the iwpei_own_* never change).
NORMALISED = ("iwpei_norm_error", "iwpei_norm_steer", "iwpei")

# Named column lists of the tables (metric names only; each table adds its own labels).
VIEWS: dict[str, tuple[str, ...]] = {
    # `pathfollow run` summary line
    "run": ("status", "verdict", "sim_time_s", "wall_time_s", "max_abs_lateral_error_m", "rms_lateral_error_m", "iwpei_pct", "steer_tv_per_s",
            "cone_hits", "step_time_median_us"),
    # compare/robustness table.csv: the printed columns, then the detail columns
    "compare": ("status", "iwpei", "iate", "iape", "iasa", "max_abs_lateral_error_m", "rms_lateral_error_m", "steer_tv_per_s",
                "cone_hits", "step_time_median_us", "verdict", "verdict_reason", "iwpei_pct"),
    "compare-detail": ("iwpei_fixed_norm_error", "iwpei_fixed_norm_steer", "iwpei_shared_pct", "iwpei_norm_error", "iwpei_norm_steer", "iwpei_own_pct", "iwpei_own_norm_error", "iwpei_own_norm_steer", "rms_heading_error_rad", "max_abs_beta_rad", "max_abs_ay_mps2",
                       "step_time_p99_us", "step_time_max_us", "step_time_total_ms", "solver_failures", "share_at_rate_limit",
                       "sim_time_s", "wall_time_s", "share_at_angle_limit", "oscillation", "oscillation_share"),
    # sweep results.csv (tidy: one row per case and metric)
    "sweep": ("iwpei", "iate", "iape", "iasa", "max_abs_lateral_error_m", "rms_lateral_error_m", "rms_heading_error_rad",
              "max_abs_beta_rad", "max_abs_ay_mps2", "steer_tv_per_s", "cone_hits", "step_time_median_us", "step_time_p99_us",
              "solver_failures", "sim_time_s", "share_at_angle_limit", "share_at_rate_limit", "oscillation", "oscillation_share", "iwpei_pct"),
    # reproduce Tables III/IV: the metrics beside the paper's columns
    "paper-table": ("iate", "iape", "iasa", "max_abs_lateral_error_m", "rms_lateral_error_m", "steer_tv_per_s", "cone_hits",
                    "share_at_angle_limit", "share_at_rate_limit", "oscillation"),
    # reproduce report: tracking columns of Tables III/IV
    "report": ("max_abs_lateral_error_m", "rms_lateral_error_m", "steer_tv_per_s", "share_at_angle_limit", "share_at_rate_limit", "oscillation"),
}


def view(name: str) -> tuple[str, ...]:
    """The metric names of table ``name`` (see :data:`VIEWS`)."""
    if name not in VIEWS:
        raise unknown_name("metric view", name, "view", VIEWS)
    return VIEWS[name]


def describe_metrics() -> list[dict[str, Any]]:
    """Name, unit, description, aggregate and source of every metric."""
    return [{"name": s.name, "unit": s.unit, "description": s.description, "aggregate": s.aggregate, "source": s.source, "better": s.better}
            for s in METRICS.values()]


def _check_views(views: Mapping[str, Sequence[str]]) -> None:
    for vname, names in views.items():
        for n in names:
            if n not in METRICS:
                raise ValidationError(f"metric view {vname}", n, f"unknown metric; known: {', '.join(METRICS)}")


_check_views(VIEWS)
