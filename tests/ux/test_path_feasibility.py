"""Issue 11 item 13: warnings where the car cannot follow a path, and --smooth-path."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.experiments.case import Case, run_case
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.feasibility import PathWarning, smooth_path, undrivable
from pathfollow.paths.reference_path import ReferencePath

KINK_S = 100.0  # m: where the heading turns by 20 deg at once


@pytest.fixture
def kink_csv(tmp_path):
    a = np.arange(0.0, 101.0, 2.0)
    turn = math.radians(20.0)
    x = np.concatenate([a, KINK_S + a[1:] * math.cos(turn)])
    y = np.concatenate([0.0 * a, a[1:] * math.sin(turn)])
    f = tmp_path / "kink.csv"
    pd.DataFrame({"x": x, "y": y, "v_kmh": np.full(x.size, 60.0)}).to_csv(f, index=False)
    return f


def test_kink_is_named_with_its_arc_length(kink_csv):
    path = ReferencePath.from_csv(kink_csv)
    reach = math.tan(math.radians(20.0)) / (1.015 + 1.895)  # Table I: 20 deg, a + b = 2.91 m
    found = undrivable(path, C_CLASS)
    assert len(found) == 3  # reach, steer-rate jump and grip all broken at the kink
    s_named = [float(v) for text in found for v in [text.split("at s = ")[1].split(" m")[0]]]
    assert all(abs(s - KINK_S) < 1.0 for s in s_named)
    assert f"{reach:.3g} 1/m" in found[0] and "25 deg/s" in found[1]


def test_kinked_run_warns_and_goes_off_path_smoothed_run_completes(kink_csv):
    with pytest.warns(PathWarning, match=r"curvature reaches .* at s = 100\.0 m"):
        raw = run_case(Case(scenario=None, path_file=str(kink_csv), controller="stanley")).metrics
    assert raw["status"] == "off-path"
    with warnings.catch_warnings():
        warnings.simplefilter("error", PathWarning)  # the smoothed path is drivable: no warning
        smooth = run_case(Case(scenario=None, path_file=str(kink_csv), controller="stanley", path_smoothing=1.0)).metrics
    assert smooth["status"] == "completed" and smooth["max_abs_lateral_error_m"] < 0.5


def test_smoothing_stays_within_its_tolerance(kink_csv):
    path = ReferencePath.from_csv(kink_csv)
    for tol in (0.3, 1.0):
        smoothed = smooth_path(path, tol)
        sx, sy = smoothed.position(np.linspace(0.0, smoothed.length, 20001))
        gap = [np.min(np.hypot(sx - x, sy - y)) for x, y in zip(path.x[::5], path.y[::5])]
        assert max(gap) <= tol * 1.01  # every original point is within tol of the smoothed path
        assert abs(smoothed.curvature).max() < abs(path.curvature).max() / 5


def test_drivable_paths_give_no_warning():
    from pathfollow.scenarios.registry import get_scenario

    for name in ("dlc-120", "handling", "circle"):
        assert undrivable(get_scenario(name).path, C_CLASS) == []


def test_cli_smooth_path(kink_csv, tmp_path, capsys):
    assert main(["run", "--path", str(kink_csv), "--controller", "stanley", "--out", str(tmp_path / "raw")]) == 0
    out = capsys.readouterr()
    assert "off-path" in out.out and "pathfollow: warning: kink: path curvature reaches" in out.err and "--smooth-path" in out.err
    assert main(["run", "--path", str(kink_csv), "--controller", "stanley", "--smooth-path", "1.0", "--out", str(tmp_path / "smooth")]) == 0
    out = capsys.readouterr()
    assert "completed" in out.out and "warning" not in out.err
    assert main(["run", "--path", str(kink_csv), "--controller", "stanley", "--smooth-path", "-1", "--out", str(tmp_path / "bad")]) == 2
