"""Library scenarios and the registry."""

import math

import numpy as np
import pytest

from pathfollow.errors import ValidationError
from pathfollow.scenarios.registry import describe_scenarios, get_scenario, scenario_names

ALL = ["handling", "iso3888-1", "iso3888-2", "dlc-120", "circle", "slalom", "straight", "curvy", "corner"]


def test_registry_names_and_description():
    assert scenario_names() == ALL
    d = describe_scenarios()
    assert [x["name"] for x in d] == ALL
    for x in d:
        assert x["version"] and x["description"]
        for p in x["parameters"]:
            assert {"name", "default", "unit", "doc"} <= set(p)


def test_unknown_scenario():
    with pytest.raises(ValidationError, match="unknown scenario; known: handling"):
        get_scenario("moose")


def test_cached_and_deterministic():
    assert get_scenario("circle", radius_m=30) is get_scenario("circle", radius_m=30.0)
    a = get_scenario("curvy")
    from pathfollow.scenarios.library import build_curvy

    b = build_curvy(3000.0, 0.01, 60.0, 90.0, 7)
    assert np.array_equal(a.path.x, b.path.x) and np.array_equal(a.path.speed, b.path.speed)


def test_circle():
    sc = get_scenario("circle", radius_m=40, speed_kmh=36)
    p = sc.path
    assert sc.closed and p.length == pytest.approx(2 * math.pi * 40)
    assert np.allclose(np.hypot(p.x, p.y - 40), 40, atol=1e-3)
    assert np.allclose(p.speed, 10.0)
    assert not get_scenario("circle", laps=2).closed


def test_slalom():
    sc = get_scenario("slalom", cone_spacing_m=18, n_cones=6)
    df = sc.cones_frame()
    assert len(df) == 6 and np.allclose(np.diff(df.x), 18) and np.allclose(df.y, 0)
    # the line passes each cone on the side the label says
    p = sc.path
    for _, c in df.iterrows():
        y = np.interp(c.x, p.x, p.y)
        assert (y < -0.5) if c.side == "left" else (y > 0.5)


def test_straight():
    p = get_scenario("straight", length_m=150, speed_kmh=72).path
    assert p.length == pytest.approx(150) and np.allclose(p.y, 0) and np.allclose(p.speed, 20)


def test_curvy():
    sc = get_scenario("curvy")
    p = sc.path
    v = p.speed * 3.6
    assert v.min() >= 60 - 1e-6 and v.max() <= 90 + 1e-6 and v.max() > 85
    assert np.abs(p.curvature).max() == pytest.approx(0.01)
    assert np.abs(np.diff(p.curvature)).max() < 1e-3
