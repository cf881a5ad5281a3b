"""The paper's figures from comparison results (the only matplotlib user with html.py).

Figures 7/11 trajectory (with cones), 8 lateral deviation, 9/12 steer with a
zoomed detail, 10/13 yaw rate, 14 lateral acceleration, 15 IWPEI bars of the
robustness test. Degrees and km/h appear here only, at the edge.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLORS = {"stanley": "#1f77b4", "smc": "#ff7f0e", "mpc": "#2ca02c", "mpc-ipopt": "#17becf", "ltv-mpc": "#bcbd22",
          "sta": "#d62728", "sta-literal": "#9467bd", "sta-rate": "#e377c2", "lqr": "#8c564b", "pure-pursuit": "#7f7f7f"}


def _color(name: str) -> str:
    return COLORS.get(name, "#333333")


def _save(fig, path: Path) -> Path:
    """Render to memory, then write atomically (no temp file left on failure)."""
    import io

    from pathfollow.io import write_bytes

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format=path.suffix.lstrip(".") or "png", dpi=110, bbox_inches="tight")
    finally:
        plt.close(fig)
    write_bytes(path, buf.getvalue())
    return path


def trajectory(outputs, path, cones, out: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(path.x, path.y, "k--", lw=1.0, label="reference")
    for o in outputs:
        ax.plot(o.result["x"], o.result["y"], lw=1.2, color=_color(o.case.controller), label=o.case.controller)
    if cones is not None:
        frame = cones if hasattr(cones, "columns") else None
        if frame is not None:
            ax.plot(frame["x"], frame["y"], "^", color="orange", ms=4, label="cones")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    if cones is None:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    return _save(fig, out)


def time_series(outputs, column: str, ylabel: str, out: Path, title: str, scale: float = 1.0, reference: str | None = None,
                zoom: tuple[float, float] | None = None) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4))
    if reference is not None and outputs:
        o = outputs[0]
        ax.plot(o.result["t"], o.result[reference] * scale, "k--", lw=1.0, label="reference")
    for o in outputs:
        ax.plot(o.result["t"], o.result[column] * scale, lw=1.0, color=_color(o.case.controller), label=o.case.controller)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if zoom is not None:
        inset = ax.inset_axes([0.62, 0.08, 0.35, 0.38])
        for o in outputs:
            t = o.result["t"]
            sel = (t >= zoom[0]) & (t <= zoom[1])
            inset.plot(t[sel], o.result[column][sel] * scale, lw=0.9, color=_color(o.case.controller))
        inset.set_title("detail", fontsize=7)
        inset.tick_params(labelsize=6)
        inset.grid(alpha=0.3)
        ax.indicate_inset_zoom(inset, edgecolor="gray")
    return _save(fig, out)


def _zoom_window(outputs) -> tuple[float, float] | None:
    """A 3 s window around the largest steer activity, for the zoomed detail."""
    if not outputs:
        return None
    o = outputs[0]
    t = o.result["t"]
    if len(t) < 10:
        return None
    rate = np.abs(np.gradient(o.result["steer"], t))
    k = int(np.argmax(rate))
    return (max(t[0], t[k] - 1.5), min(t[-1], t[k] + 1.5))


def comparison_figures(outputs, path, cones_frame, out_dir: Path, scenario: str, figure_numbers: dict[str, str]) -> list[Path]:
    out_dir = Path(out_dir)
    deg = 180.0 / math.pi
    files = [
        trajectory(outputs, path, cones_frame, out_dir / "trajectory.png", f"Trajectory, {scenario} ({figure_numbers.get('trajectory', '')})"),
        time_series(outputs, "lateral_error", "lateral deviation (m)", out_dir / "lateral_deviation.png", f"Lateral deviation, {scenario} ({figure_numbers.get('lateral', '')})"),
        time_series(outputs, "steer", "front road-wheel angle (deg)", out_dir / "steer.png", f"Steering angle, {scenario} ({figure_numbers.get('steer', '')})", scale=deg, zoom=_zoom_window(outputs)),
        time_series(outputs, "yaw_rate", "yaw rate (deg/s)", out_dir / "yaw_rate.png", f"Yaw rate, {scenario} ({figure_numbers.get('yaw', '')})", scale=deg, reference="yaw_rate_ref"),
        time_series(outputs, "ay", "lateral acceleration (m/s^2)", out_dir / "lateral_acceleration.png", f"Lateral acceleration, {scenario} ({figure_numbers.get('ay', '')})"),
    ]
    return files


def iwpei_bars(rows: Sequence[dict], out: Path, title: str = "IWPEI in the robustness test (Fig. 15)") -> Path:
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    variants = list(dict.fromkeys(r.get("variant", "").split("/")[-1] for r in rows))
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(len(variants), 1)
    for j, var in enumerate(variants):
        vals = []
        for c in controllers:
            v = next((r.get("iwpei") for r in rows if r["controller"] == c and r.get("variant", "").endswith(var)), None)
            vals.append(np.nan if v is None else 100.0 * v)
        ax.bar(np.arange(len(controllers)) + j * width, vals, width, label=var)
    ax.set_xticks(np.arange(len(controllers)) + 0.4 - width / 2)
    ax.set_xticklabels(controllers)
    ax.set_ylabel("IWPEI (%)")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, out)


def run_overview(trace, path, cones_frame, *, title: str, max_steer: float | None = None, status: str = "", out: Path | None = None):
    """One run on one page: trajectory with path and cones, lateral error, steer with its limit, yaw rate
    with its reference. ``trace`` is a run's trace (columns by name). Saved to ``out`` (returns the
    path) or, without ``out``, returned as an open matplotlib Figure."""
    deg = 180.0 / math.pi
    t = np.asarray(trace["t"])
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5))
    ax = axes[0, 0]
    ax.plot(path.x, path.y, "k--", lw=1.0, label="reference")
    ax.plot(trace["x"], trace["y"], lw=1.2, label=f"car ({status})" if status else "car")
    ax.plot(np.asarray(trace["x"])[-1:], np.asarray(trace["y"])[-1:], "x", color="red", ms=7, label="end")
    if cones_frame is not None and len(cones_frame):
        ax.plot(cones_frame["x"], cones_frame["y"], "^", color="orange", ms=4, label="cones")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.legend(fontsize=7)
    panels = ((axes[0, 1], "lateral_error", None, 1.0, "lateral error (m)"),
              (axes[1, 0], "steer", None, deg, "steer (deg)"),
              (axes[1, 1], "yaw_rate", "yaw_rate_ref", deg, "yaw rate (deg/s)"))
    for ax, column, reference, scale, label in panels:
        if reference is not None:
            ax.plot(t, np.asarray(trace[reference]) * scale, "k--", lw=0.9, label="reference")
        ax.plot(t, np.asarray(trace[column]) * scale, lw=1.0, label=column)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(label)
    if max_steer is not None:
        for sign in (1.0, -1.0):
            axes[1, 0].axhline(sign * max_steer * deg, color="red", lw=0.8, ls=":", label="angle limit" if sign > 0 else None)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    for ax in axes.flat[1:]:
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    if out is None:
        return fig
    return _save(fig, Path(out))
