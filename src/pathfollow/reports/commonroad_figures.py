"""Figures of the dual-track / commonroad-mb cross-validation (docs/figures/commonroad/).

Input: the rows of :func:`pathfollow.experiments.cross_validation.compare_plants`
(``StepResponse``) and, for the traces, (label, SimResult) pairs. Degrees and g
appear here only, at the edge.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pathfollow.reports.figures import _save  # noqa: E402
from pathfollow.units import GRAVITY  # noqa: E402

STYLE = {"dual-track": ("#1f77b4", "o-"), "commonroad-mb": ("#d62728", "s--")}


def _series(rows, plant: str, attr: str):
    mine = [r for r in rows if r.plant == plant]
    steer = np.array([math.degrees(r.steer) for r in mine])
    value = np.array([getattr(r, attr) for r in mine], dtype=float)
    failed = [(math.degrees(r.steer), r.status) for r in mine if r.status != "completed"]
    return steer, value, failed


def _plot_attr(ax, rows, attr: str, scale: float = 1.0) -> None:
    for plant, (color, style) in STYLE.items():
        steer, value, failed = _series(rows, plant, attr)
        ax.plot(steer, value * scale, style, color=color, lw=1.3, ms=4, label=plant)
        for deg, status in failed:
            ax.axvline(deg, color=color, lw=0.8, alpha=0.5, ls=":")
            ax.annotate(status, (deg, ax.get_ylim()[1]), fontsize=7, color=color, rotation=90, va="top", ha="right")
    ax.grid(alpha=0.3)
    ax.set_xlabel("road-wheel step (deg)")


def gain_figure(rows: Sequence, out: Path, speed: float) -> Path:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    _plot_attr(top, rows, "yaw_rate_gain")
    top.set_ylabel("steady yaw-rate gain r/delta (1/s)")
    top.set_title(f"Steady yaw-rate gain, step steer at {speed * 3.6:.0f} km/h (CommonRoad vehicle 1 in both)")
    top.legend(fontsize=8)
    _difference(bottom, rows, "yaw_rate_gain")
    bottom.set_ylabel("commonroad-mb / dual-track - 1 (%)")
    return _save(fig, out)


def _difference(ax, rows, attr: str) -> None:
    s_a, a, _ = _series(rows, "dual-track", attr)
    s_b, b, _ = _series(rows, "commonroad-mb", attr)
    common = sorted(set(s_a) & set(s_b))
    rel = [100.0 * (b[list(s_b).index(s)] / a[list(s_a).index(s)] - 1.0) for s in common]
    ax.plot(common, rel, "k.-", lw=1.0)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.grid(alpha=0.3)
    ax.set_xlabel("road-wheel step (deg)")


def response_figure(rows: Sequence, out: Path, speed: float) -> Path:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    _plot_attr(top, rows, "response_time", 1e3)
    top.set_ylabel("yaw-rate response time, 90 % (ms)")
    top.set_title(f"Step-steer response time at {speed * 3.6:.0f} km/h")
    top.legend(fontsize=8)
    _plot_attr(bottom, rows, "overshoot", 100.0)
    bottom.set_ylabel("yaw-rate overshoot (%)")
    return _save(fig, out)


def handling_figure(rows: Sequence, out: Path, speed: float) -> Path:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    _plot_attr(top, rows, "lateral_acceleration", 1.0 / GRAVITY)
    top.set_ylabel("steady lateral acceleration (g)")
    top.set_title(f"Handling: steady response to a held step at {speed * 3.6:.0f} km/h")
    top.legend(fontsize=8)
    _plot_attr(bottom, rows, "sideslip", 180.0 / math.pi)
    bottom.set_ylabel("steady sideslip beta (deg)")
    return _save(fig, out)


def traces_figure(traces: Sequence, out: Path) -> Path:
    """Yaw rate over time; ``traces`` is a list of (plant, steer in rad, SimResult)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for plant, steer, result in traces:
        color, style = STYLE.get(plant, ("#333333", "-"))
        ax.plot(result["t"], result["yaw_rate"] / steer, style[1:] or "-", color=color, lw=1.2, alpha=0.6 + 0.4 * (steer == min(s for _, s, _ in traces)),
                label=f"{plant}, {math.degrees(steer):g} deg ({result.status})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("yaw rate / steer (1/s)")
    ax.set_title("Step steer: yaw rate normalised by the step")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, out)
