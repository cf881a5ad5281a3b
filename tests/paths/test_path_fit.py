"""Issue 25: the default path loader reads what maps deliver (a smoothing fit within a stated tolerance),
checks a file's heading/kappa columns against its x, y, and the speed profile of a user path."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from pathfollow.experiments.case import Case, run_case
from pathfollow.paths.builders import PathFileWarning
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.paths.speed_profile import speed_profile

LENGTH = 1200.0  # m of the `curvy` road (peak curvature 0.01 1/m)


def _road(tmp_path, name, *, noise=0.0, round_m=0.0, spacing=1.0, kmh=80.0):
    """The `curvy` road sampled every ``spacing`` m as a map gives it: seeded noise, then rounding."""
    from pathfollow.scenarios.registry import get_scenario

    truth = get_scenario("curvy", length_m=LENGTH, seed=7).path
    s = np.arange(0.0, truth.length, spacing)
    x, y = (np.array(a, dtype=float) for a in truth.position(s))
    if noise:
        rng = np.random.default_rng(1)
        x, y = x + rng.normal(0.0, noise, s.size), y + rng.normal(0.0, noise, s.size)
    if round_m:
        x, y = np.round(x / round_m) * round_m, np.round(y / round_m) * round_m
    f = tmp_path / f"{name}.csv"
    pd.DataFrame({"x": x, "y": y, "v_kmh": np.full(s.size, kmh)}).to_csv(f, index=False, float_format="%.9f")
    return f


def _load(f, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = ReferencePath.from_csv(f, **kw)
    return path, [str(w.message) for w in caught if issubclass(w.category, PathFileWarning)]


@pytest.mark.parametrize("controller", ["sta-rate", "lqr"])
def test_rounded_and_noisy_roads_drive_like_the_clean_one(tmp_path, controller):
    # measured on 0.4.0 (a spline through the points): the 2 cm copy leaves the road within 4 s for every controller
    tv = {}
    for name, kw in (("clean", {}), ("round1mm", {"round_m": 1e-3}), ("noise2cm", {"noise": 0.02})):
        m = run_case(Case(scenario=None, path_file=str(_road(tmp_path, name, **kw)), controller=controller)).metrics
        assert m["status"] == "completed", (name, m["status"])
        tv[name] = m["steer_tv_per_s"]
    for name in ("round1mm", "noise2cm"):
        assert abs(tv[name] / tv["clean"] - 1.0) <= 0.2, tv


def test_the_fit_keeps_its_tolerance_and_says_when_points_are_noisy(tmp_path):
    clean, clean_notes = _load(_road(tmp_path, "clean"))
    noisy_file = _road(tmp_path, "noisy", noise=0.02)
    noisy, notes = _load(noisy_file)
    assert clean_notes == [] and clean.fit.chosen == "data"
    assert len(notes) == 1 and "noisy" in notes[0] and "cm per coordinate" in notes[0] and "--smooth-path 0" in notes[0]
    assert 0.015 < noisy.fit.noise_m < 0.025  # the estimate finds the 2 cm it was given
    pts = pd.read_csv(noisy_file)
    for path, frame in ((clean, pd.read_csv(tmp_path / "clean.csv")), (noisy, pts)):
        fit = path.fit
        assert f"max deviation {fit.max_deviation_m * 100:.3g} cm" in notes[0] if path is noisy else True
        # every point's distance from the sampled path: the fit's deviation bound plus the chords' sag (ds^2 kappa / 8)
        dist = np.array([abs(path.project(x, y).lateral_error) for x, y in zip(frame["x"], frame["y"])])
        sag = path.ds**2 * float(np.max(np.abs(path.curvature))) / 8.0
        assert dist.max() <= fit.tolerance_m + sag + 1e-9 and fit.max_deviation_m <= fit.tolerance_m
        assert fit.rms_deviation_m <= fit.max_deviation_m
    assert abs(noisy.curvature).max() < 0.012  # the road's own peak is 0.01 1/m (0.42 through the points)
    exact, exact_notes = _load(noisy_file, smoothing=0.0)  # the points as given: the 0.4.0 spline
    assert exact.fit.chosen == "exact" and abs(exact.curvature).max() > 0.2 and exact_notes == []
    given, _ = _load(noisy_file, smoothing=0.2)
    assert given.fit.chosen == "given" and given.fit.tolerance_m == 0.2 and given.fit.max_deviation_m <= 0.2


def test_a_wrong_kappa_column_is_named_and_not_used(tmp_path):
    from pathfollow.scenarios.registry import get_scenario

    frame = get_scenario("curvy", length_m=600.0, seed=7).path.to_frame()
    good = tmp_path / "good.csv"
    frame.to_csv(good, index=False, float_format="%.12g")
    replay, notes = _load(good)
    assert notes == [] and replay.fit is None  # consistent: the samples themselves (the export round trip)
    wrong = frame.copy()
    wrong.loc[wrong["s"] > 300.0, "kappa"] *= -1.0  # sign flipped on the second half
    bad = tmp_path / "bad.csv"
    wrong.to_csv(bad, index=False, float_format="%.12g")
    path, notes = _load(bad)
    assert len(notes) == 1 and "column 'kappa'" in notes[0] and "built from x, y" in notes[0]
    at = float(notes[0].split("at s = ")[1].split(" m")[0])
    largest = float(notes[0].split("by up to ")[1].split(" 1/m")[0])
    assert at > 300.0 and largest == pytest.approx(2.0 * np.abs(frame["kappa"][frame["s"] > 300.0]).max(), rel=0.1)
    assert np.allclose(path.curvature_at(path.s), np.interp(path.s, frame["s"], frame["kappa"]), atol=2e-4)  # the geometry's, not the column's
    turned = frame.copy()
    turned["heading"] = np.degrees(turned["heading"])  # degrees where radians are meant
    deg = tmp_path / "deg.csv"
    turned.to_csv(deg, index=False, float_format="%.12g")
    assert any("column 'heading'" in n for n in _load(deg)[1])


def test_speed_profile_against_the_closed_form():
    radius, a_lat, a_dec, v0, s_arc = 50.0, 2.0, 2.0, 25.0, 200.0
    path = ReferencePath.from_curvature(np.array([0.0, s_arc, s_arc + 0.1, 400.0]), np.array([0.0, 0.0, 1 / radius, 1 / radius]), v0)
    v = speed_profile(path.curvature, path.ds, v_max=path.speed, lat_accel=a_lat, accel=1.5, decel=a_dec, closed=False)
    s = path.s
    on_arc = s >= s_arc + 0.1
    v_arc = math.sqrt(a_lat * radius)  # 10 m/s
    assert np.all(v[on_arc] <= v_arc * (1 + 1e-12)) and v[on_arc].min() == pytest.approx(v_arc, rel=1e-9)
    ramp = (s < s_arc) & (v < v0 - 1e-9)
    d = s_arc + 0.1 - s[ramp]
    assert ramp.sum() > 100
    np.testing.assert_allclose(v[ramp] ** 2, v_arc**2 + 2.0 * a_dec * d, rtol=2e-3)  # v^2 = v0^2 - 2 a d, read backwards from the arc
    assert v[0] == pytest.approx(v0)  # the straight starts at the path's own speed


def test_speed_profile_is_a_case_field(tmp_path):
    f = _road(tmp_path, "road", kmh=120.0)
    plain = run_case(Case(scenario=None, path_file=str(f), controller="lqr")).result.columns["speed_ref"]
    capped = run_case(Case(scenario=None, path_file=str(f), controller="lqr", speed_profile="auto", profile_lat_accel=0.5)).result.columns["speed_ref"]
    assert np.max(plain) == pytest.approx(120 / 3.6) and np.max(capped) < np.max(plain)
    assert np.min(capped) == pytest.approx(math.sqrt(0.5 / 0.01), rel=0.05)  # sqrt(a_lat / kappa_peak)
