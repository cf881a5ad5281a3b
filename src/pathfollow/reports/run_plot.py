"""Plots and animations of one run (``pathfollow plot``, ``pathfollow animate``, ``r.plot()``).

A run is a run directory (``trace.csv`` or ``trace.parquet`` with ``metrics.json``), a
:class:`~pathfollow.experiments.case.RunOutput`, or any object with ``trace`` (a
DataFrame or a dict of columns) and ``metrics`` (a dict; its ``config`` is the case)
attributes. The reference path and cones are rebuilt from the recorded configuration;
where that is impossible (a path file that has moved) the plot says so and shows the
car's trace alone.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pathfollow.errors import ValidationError  # noqa: E402
from pathfollow.reports.figures import DEG, _save, mark_end, run_label  # noqa: E402


@dataclasses.dataclass
class LoadedRun:
    columns: dict[str, np.ndarray]
    metrics: dict[str, Any]
    case: Any  # Case or None
    path: Any  # ReferencePath or None
    cone_points: Any  # (x, y) arrays or None
    note: str = ""

    @property
    def status(self) -> str:
        return str(self.metrics.get("status", "completed"))

    @property
    def controller(self) -> str:
        return str(self.metrics.get("controller") or getattr(self.case, "controller", "run"))

    @property
    def vehicle(self):
        from pathfollow.params.vehicle import C_CLASS

        return getattr(self.case, "vehicle", C_CLASS)


def _columns(trace) -> dict[str, np.ndarray]:
    if hasattr(trace, "columns") and hasattr(trace, "to_numpy"):  # a DataFrame
        return {str(c): trace[c].to_numpy(dtype=float) for c in trace.columns}
    if hasattr(trace, "columns") and isinstance(trace.columns, dict):  # a SimResult
        return {k: np.asarray(v, dtype=float) for k, v in trace.columns.items()}
    return {k: np.asarray(v, dtype=float) for k, v in dict(trace).items()}


def load_run(run: Any) -> LoadedRun:
    """Trace, metrics, case, path and cones of a run directory or a run object."""
    from pathfollow.experiments.case import Case, RunOutput, build_path_and_cones

    if isinstance(run, (str, Path)):
        from pathfollow.io import read_trace

        from pathfollow.io import check_input_dir

        from pathfollow.io import read_run_metrics

        run_dir = check_input_dir("RUN_DIR", run)
        metrics = read_run_metrics(run_dir)
        columns = read_trace(run_dir)
        case = None
    elif isinstance(run, RunOutput):
        columns, metrics, case = _columns(run.result), dict(run.metrics), run.case
    elif hasattr(run, "trace") and hasattr(run, "metrics"):
        columns, metrics, case = _columns(run.trace), dict(run.metrics), getattr(run, "case", None)
    else:
        raise ValidationError("run", type(run).__name__, "give a run directory, a RunOutput or an object with trace and metrics")
    for name in ("t", "x", "y", "lateral_error", "steer"):
        if name not in columns:
            raise ValidationError("trace", name, "column missing")
    note = ""
    if case is None and isinstance(metrics.get("config"), dict):
        try:
            case = Case.from_dict(metrics["config"])
        except ValidationError as exc:
            note = f"configuration not readable ({exc})"
    path = cone_points = None
    if case is not None:
        try:
            path, cones = build_path_and_cones(case)
            if cones is not None:
                from pathfollow.metrics.cones import cone_xy

                cone_points = cone_xy(cones)
        except (ValidationError, OSError) as exc:
            note = f"reference path not available: {exc}"
    return LoadedRun(columns, metrics, case, path, cone_points, note)


def _plot_track(ax, run: LoadedRun) -> None:
    c = run.columns
    if run.path is not None:
        ax.plot(run.path.x, run.path.y, "k--", lw=1.0, label="reference")
    ax.plot(c["x"], c["y"], lw=1.3, color="C0", label=run_label(run.controller, run.status))
    mark_end(ax, c["x"], c["y"], run.status, "C3")
    if run.cone_points is not None and len(run.cone_points[0]):
        ax.plot(run.cone_points[0], run.cone_points[1], "^", color="orange", ms=4, label="cones")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    if run.cone_points is None:
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


def _panel(ax, t, series, ylabel: str, run: LoadedRun) -> None:
    for values, label, style in series:
        ax.plot(t, values, style, lw=1.0, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=7)
    if run.status != "completed" and len(t):
        ax.axvline(t[-1], color="C3", lw=0.8, ls=":")


def fig_run(run: Any):
    """Trajectory, lateral and heading error, steer with its limits, yaw rate with its reference, sideslip, speed."""
    r = run if isinstance(run, LoadedRun) else load_run(run)
    c, t = r.columns, r.columns["t"]
    fig = plt.figure(figsize=(11, 12))
    grid = fig.add_gridspec(4, 2, height_ratios=[1.4, 1, 1, 1])
    _plot_track(fig.add_subplot(grid[0, :]), r)
    _panel(fig.add_subplot(grid[1, 0]), t, [(c["lateral_error"], "lateral error", "C0-")], "lateral error (m)", r)
    if "heading_error" in c:
        _panel(fig.add_subplot(grid[1, 1]), t, [(c["heading_error"] * DEG, "heading error", "C0-")], "heading error (deg)", r)
    ax = fig.add_subplot(grid[2, 0])
    steer = [(c["steer"] * DEG, "applied", "C0-")] + ([(c["steer_cmd"] * DEG, "command", "C1:")] if "steer_cmd" in c else [])
    _panel(ax, t, steer, "road-wheel steer (deg)", r)
    limit = r.vehicle.max_steer_angle * DEG
    for sign in (1, -1):
        ax.axhline(sign * limit, color="k", lw=0.8, ls="--", label=f"limit +-{limit:.0f} deg" if sign > 0 else None)
    ax.legend(fontsize=7)
    if "yaw_rate" in c:
        yaw = [(c["yaw_rate"] * DEG, "yaw rate", "C0-")] + ([(c["yaw_rate_ref"] * DEG, "reference vx*kappa", "k--")] if "yaw_rate_ref" in c else [])
        _panel(fig.add_subplot(grid[2, 1]), t, yaw, "yaw rate (deg/s)", r)
    if "beta" in c:
        beta = [(c["beta"] * DEG, "true", "C0-")]
        if "beta_est" in c and np.any(np.isfinite(c["beta_est"])):
            beta.append((c["beta_est"] * DEG, "estimated", "C1--"))
        _panel(fig.add_subplot(grid[3, 0]), t, beta, "sideslip (deg)", r)
    if "vx" in c:
        speed = [(c["vx"] * 3.6, "vx", "C0-")] + ([(c["speed_ref"] * 3.6, "reference", "k--")] if "speed_ref" in c else [])
        _panel(fig.add_subplot(grid[3, 1]), t, speed, "speed (km/h)", r)
    scen = getattr(r.case, "scenario", None) or Path(str(getattr(r.case, "path_file", "") or "path")).stem
    fig.suptitle(f"{r.controller} on {scen}: {r.status}" + (f" -- {r.note}" if r.note else ""), fontsize=11)
    fig.tight_layout()
    return fig


def plot_run(run_dir_or_result: Any, out: str | Path | None = None):
    """The run's figure (a matplotlib Figure); saved as PNG (or any matplotlib format by suffix) when ``out`` is given.

    ``run_dir_or_result``: a run directory, a RunOutput, or an object with ``trace`` and ``metrics``.
    """
    fig = fig_run(run_dir_or_result)
    if out is not None:
        import io

        from pathfollow.io import write_bytes

        buf = io.BytesIO()
        fig.savefig(buf, format=Path(out).suffix.lstrip(".") or "png", dpi=100)
        write_bytes(Path(out), buf.getvalue())
    return fig


def save_run_plot(run: Any, out: Path) -> Path:
    """Write the run's figure and close it (the CLI's path)."""
    return _save(fig_run(run), Path(out))


def car_outline(x: float, y: float, yaw: float, steer: float, vehicle) -> tuple[np.ndarray, list[np.ndarray]]:
    """Body rectangle (5 x 2, closed) and the two steered front wheels, in world coordinates, to scale."""
    lf, lr = vehicle.cg_to_front_axle, vehicle.cg_to_rear_axle
    front, rear = lf + vehicle.front_overhang, lr + vehicle.rear_overhang
    half = 0.5 * vehicle.width
    body = np.array([[front, half], [-rear, half], [-rear, -half], [front, -half], [front, half]])
    wheel = np.array([[0.33, 0.11], [-0.33, 0.11], [-0.33, -0.11], [0.33, -0.11], [0.33, 0.11]])
    cs, sn = math.cos(steer), math.sin(steer)
    wheels = []
    for side in (1, -1):
        w = wheel @ np.array([[cs, sn], [-sn, cs]]) + np.array([lf, side * 0.5 * vehicle.track_front])
        wheels.append(w)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rot = np.array([[cy, sy], [-sy, cy]])
    return body @ rot + (x, y), [w @ rot + (x, y) for w in wheels]
