"""Issue 11 item 6: figures that do not mislead, checked on the figure objects (not pixels)."""

from __future__ import annotations

import types

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.patches import Rectangle

from pathfollow.reports import figures as F


class _Result(dict):
    @property
    def columns(self):
        return self


def _output(name, status, duration, amp=0.1):
    t = np.arange(0.0, duration, 0.01)
    cols = {"t": t, "x": 30 * t, "y": amp * np.sin(t), "lateral_error": amp * np.sin(t), "steer": 0.05 * np.sin(2 * t),
            "yaw_rate": 0.1 * np.cos(t), "yaw_rate_ref": 0.1 * np.cos(t) + 0.01 * duration, "beta": 0.01 * np.sin(t), "beta_est": 0.012 * np.sin(t)}
    return types.SimpleNamespace(case=types.SimpleNamespace(controller=name), metrics={"status": status}, result=_Result(cols))


@pytest.fixture()
def outputs():
    yield [_output("sta", "spun", 4.0, 0.5), _output("stanley", "completed", 9.0), _output("mpc", "completed", 7.0)]
    plt.close("all")


def test_failed_runs_carry_their_status_and_a_cross_at_their_end(outputs):
    fig = F.fig_time_series(outputs, "lateral_error", "e (m)", "t", reference="yaw_rate_ref")
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "sta (spun)" in labels and "stanley" in labels and "stanley (completed)" not in labels
    crosses = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    assert len(crosses) == 1  # only the failed run
    spun = outputs[0].result
    assert crosses[0].get_xdata()[0] == pytest.approx(spun["t"][-1]) and crosses[0].get_ydata()[0] == pytest.approx(spun["lateral_error"][-1])


def test_reference_is_drawn_from_the_longest_run_not_the_first(outputs):
    fig = F.fig_time_series(outputs, "yaw_rate", "r", "t", reference="yaw_rate_ref")
    ref = next(ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("reference"))
    assert len(ref.get_xdata()) == 900 and ref.get_xdata()[-1] == pytest.approx(8.99)  # stanley's 9 s, not sta's 4 s
    assert "stanley" in ref.get_label()


def test_steer_detail_and_sideslip_insets_have_axis_labels(outputs):
    fig = F.fig_time_series(outputs, "steer", "steer (deg)", "t", scale=F.DEG, zoom=F._zoom_window(outputs))
    (inset,) = fig.axes[0].child_axes
    assert inset.get_xlabel() == "time (s)" and inset.get_ylabel() == "steer (deg)"
    fig = F.fig_time_series(outputs, "beta", "sideslip (deg)", "t", scale=F.DEG, dashed="beta_est")
    dotted = [ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == ":"]
    assert len(dotted) == 3 and np.max(np.abs(dotted[1].get_ydata())) == pytest.approx(0.012 * F.DEG, rel=1e-3)  # estimated beside true


def test_long_course_gets_zoomed_insets_on_its_sharpest_bends(outputs):
    from pathfollow.paths.reference_path import ReferencePath

    # curvature peaks of 0.08 1/m at s = 300 m and 0.05 1/m at s = 900 m, gentle elsewhere
    s = np.array([0, 280, 300, 320, 600, 880, 900, 920, 1200.0])
    k = np.array([0, 0, 0.08, 0, 0.01, 0, -0.05, 0, 0])
    path = ReferencePath.from_curvature(s, k, 20.0)
    windows = F.hardest_sections(path, 2)
    assert [0.5 * (a + b) for a, b in windows] == pytest.approx([300.0, 900.0], abs=0.2)
    fig = F.fig_trajectory(outputs, path, None, "t", insets=2)
    insets = fig.axes[0].child_axes
    assert len(insets) == 2
    for inset in insets:
        assert inset.get_xlabel() == "X (m)" and inset.get_ylabel() == "Y (m)" and "kappa" in inset.get_title()
    i300 = np.argmin(np.abs(path.s - 300))
    x0, x1 = insets[0].get_xlim()
    assert x0 < path.x[i300] < x1
    # runs that stopped at s = 600 m: the zoom goes where they drove, not to the bend at 900 m they never reached
    assert [0.5 * (a + b) for a, b in F.hardest_sections(path, 2, s_max=600.0)] == pytest.approx([300.0, 600.0], abs=0.2)


def test_failed_variants_are_hatched_and_no_per_bar_over_zero_completed_runs():
    rows = [{"controller": c, "variant": f"{c}/m{m}", "iwpei": 0.1 + 0.01 * i, "status": st}
            for i, (c, m, st) in enumerate([("sta", 1270, "spun"), ("sta", 1670, "completed"), ("mpc", 1270, "completed"), ("mpc", 1670, "completed")])]
    ax = F.fig_iwpei_bars(rows).axes[0]
    bars = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_height() > 0]
    assert len(bars) == 4
    hatched = [b for b in bars if b.get_hatch()]
    assert len(hatched) == 1 and hatched[0].get_height() == pytest.approx(10.0)  # in %, the spun sta run
    assert "hatched: did not complete" in [t.get_text() for t in ax.get_legend().get_texts()]
    per = [{"controller": "sta", "per_pct": 33.0, "per_pct_paper": 6.8, "n_completed": 0, "n_variants": 6},
           {"controller": "mpc", "per_pct": 12.0, "per_pct_paper": 12.7, "n_completed": 6, "n_variants": 6},
           {"controller": "smc", "per_pct": 20.0, "per_pct_paper": 29.1, "n_completed": 3, "n_variants": 6}]
    ax = F.fig_per_bars(per).axes[0]
    ours = [p for p in ax.patches if p.get_height() > 0 and p.get_facecolor()[:3] != pytest.approx((0.733, 0.733, 0.733), abs=0.01)]
    assert sorted(round(p.get_height(), 6) for p in ours) == [12.0, 20.0]  # no 33 % bar over zero completed runs
    assert [p.get_height() for p in ours if p.get_hatch()] == [20.0]
    assert any(t.get_text() == "no completed run" for t in ax.texts)
    plt.close("all")


def test_compute_time_beside_the_paper_in_the_same_unit():
    rows = [{"controller": "sta", "scenario": "handling", "total_ms": 0.35, "paper_ms": 95.0},
            {"controller": "sta-rate", "scenario": "handling", "total_ms": 44.0, "paper_ms": None}]
    ax = F.fig_compute_time(rows).axes[0]
    assert ax.get_ylabel() == "compute time (ms)"
    heights = sorted(p.get_height() for p in ax.patches if np.isfinite(p.get_height()))
    assert heights == pytest.approx([0.35, 44.0, 95.0])
    plt.close("all")
