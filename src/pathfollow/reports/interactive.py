"""Interactive (plotly) versions of the comparison figures for report.html: zoom, pan, hover.

Each trace is thinned to at most ``MAX_POINTS`` samples (every k-th, the last kept)
and sent as float32, so a full reproduce's report stays a few MB. The same honesty
rules as the PNGs: a failed run's status is in its legend name and its end is
marked; the reference yaw rate is the longest run's.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from pathfollow.reports.figures import DEG, _color, _status, longest, run_label

MAX_POINTS = 600


def _thin(*arrays):
    n = len(arrays[0])
    step = max(1, int(np.ceil(n / MAX_POINTS)))
    idx = np.r_[np.arange(0, n, step), [n - 1]] if n and (n - 1) % step else np.arange(0, n, step)
    return [np.asarray(a, dtype=float)[idx].astype(np.float32) for a in arrays]


def _layout(fig, title: str, xlabel: str, ylabel: str, equal: bool = False):
    fig.update_layout(title=title, xaxis_title=xlabel, yaxis_title=ylabel, height=420, margin=dict(l=60, r=20, t=50, b=50),
                      legend=dict(font=dict(size=10)), template="plotly_white")
    if equal:
        fig.update_yaxes(scaleanchor="x", scaleratio=1)
    return fig


def _end_marker(fig, x, y, status: str, color: str, name: str) -> None:
    if status != "completed" and len(x):
        fig.add_trace(go.Scatter(x=[float(x[-1])], y=[float(y[-1])], mode="markers", marker=dict(symbol="x", size=11, color=color),
                                 name=f"{name}: {status} here", showlegend=False))


def plotly_trajectory(outputs, path, cone_points, title: str):
    fig = go.Figure()
    px, py = _thin(path.x, path.y)
    fig.add_trace(go.Scatter(x=px, y=py, mode="lines", name="reference", line=dict(color="black", dash="dash", width=1)))
    for o in outputs:
        st, c, name = _status(o), _color(o.case.controller), o.case.controller
        x, y = _thin(o.result["x"], o.result["y"])
        fig.add_trace(go.Scatter(x=x, y=y, mode="lines", name=run_label(name, st), line=dict(color=c, width=1.5)))
        _end_marker(fig, x, y, st, c, name)
    if cone_points is not None and len(cone_points[0]):
        fig.add_trace(go.Scatter(x=np.asarray(cone_points[0], dtype=float), y=np.asarray(cone_points[1], dtype=float), mode="markers", name="cones",
                                 marker=dict(symbol="triangle-up", color="orange", size=7)))
    return _layout(fig, title, "X (m)", "Y (m)", equal=cone_points is None)


def plotly_time_series(outputs, column: str, ylabel: str, title: str, scale: float = 1.0, reference: str | None = None, dashed: str | None = None):
    fig = go.Figure()
    if reference is not None and outputs:
        o = longest(outputs)
        t, v = _thin(o.result["t"], o.result[reference] * scale)
        fig.add_trace(go.Scatter(x=t, y=v, mode="lines", name=f"reference ({o.case.controller}'s run)", line=dict(color="black", dash="dash", width=1)))
    for o in outputs:
        st, c, name = _status(o), _color(o.case.controller), o.case.controller
        t, v = _thin(o.result["t"], o.result[column] * scale)
        fig.add_trace(go.Scatter(x=t, y=v, mode="lines", name=run_label(name, st), line=dict(color=c, width=1.3)))
        if dashed is not None and dashed in o.result.columns:
            t2, v2 = _thin(o.result["t"], o.result[dashed] * scale)
            fig.add_trace(go.Scatter(x=t2, y=v2, mode="lines", name=f"{name} estimated", line=dict(color=c, width=1, dash="dot")))
        _end_marker(fig, t, v, st, c, name)
    return _layout(fig, title, "time (s)", ylabel)


def comparison_plotly(outputs, path, cone_points, scenario: str, figure_numbers: dict[str, str]) -> list[tuple[object, str]]:
    """(figure, caption) pairs for one scenario's comparison."""
    fn = figure_numbers.get
    return [
        (plotly_trajectory(outputs, path, cone_points, f"Trajectory, {scenario} ({fn('trajectory', '')})"), f"{scenario}: trajectory"),
        (plotly_time_series(outputs, "lateral_error", "lateral deviation (m)", f"Lateral deviation, {scenario} ({fn('lateral', '')})"), f"{scenario}: lateral deviation"),
        (plotly_time_series(outputs, "steer", "front road-wheel angle (deg)", f"Steering angle, {scenario} ({fn('steer', '')})", scale=DEG), f"{scenario}: steer"),
        (plotly_time_series(outputs, "yaw_rate", "yaw rate (deg/s)", f"Yaw rate, {scenario} ({fn('yaw', '')})", scale=DEG, reference="yaw_rate_ref"),
         f"{scenario}: yaw rate"),
        (plotly_time_series(outputs, "beta", "sideslip angle (deg)", f"Sideslip, {scenario} (dotted: estimated)", scale=DEG, dashed="beta_est"),
         f"{scenario}: sideslip"),
    ]
