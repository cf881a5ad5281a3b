"""Reference path: geometry against closed forms, projection properties (hypothesis)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pathfollow.errors import ValidationError
from pathfollow.paths.reference_path import ReferencePath


def test_arc_from_curvature_matches_closed_form():
    r = 50.0
    p = ReferencePath.from_curvature([0.0, 100.0], [1 / r, 1 / r], 10.0)
    theta = 100.0 / r
    assert p.length == pytest.approx(100.0, abs=1e-9)
    assert p.x[-1] == pytest.approx(r * math.sin(theta), abs=1e-8)
    assert p.y[-1] == pytest.approx(r * (1 - math.cos(theta)), abs=1e-8)
    assert p.heading[-1] == pytest.approx(theta, abs=1e-12)


def test_clothoid_heading_is_exact_integral():
    # kappa rising linearly 0 -> 0.02 over 100 m: heading = kappa' s^2 / 2
    p = ReferencePath.from_curvature([0.0, 100.0], [0.0, 0.02], 10.0)
    s = p.s
    assert np.allclose(p.heading, 0.5 * 0.02 / 100.0 * s**2, atol=1e-12)


def test_waypoint_circle_has_constant_curvature_and_closes():
    r = 80.0
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    p = ReferencePath.from_waypoints(r * np.cos(th), r * np.sin(th), 20.0, closed=True)
    assert p.closed
    assert p.length == pytest.approx(2 * math.pi * r, rel=1e-4)
    assert np.allclose(p.curvature, 1 / r, rtol=2e-3)
    assert p.total_turn == pytest.approx(2 * math.pi, abs=1e-3)


def test_speed_profile_from_waypoints():
    p = ReferencePath.from_waypoints([0, 50, 100], [0, 0, 0], [10.0, 20.0, 30.0])
    assert p.speed_at(50.0) == pytest.approx(20.0, rel=1e-6)
    assert p.speed_at(0.0) == pytest.approx(10.0)


def test_csv_loader(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y,v\n0,0,36\n50,2,36\n100,0,72\n")
    p = ReferencePath.from_csv(f)
    assert p.speed_at(0.0) == pytest.approx(10.0)
    assert p.speed_at(p.length) == pytest.approx(20.0)
    g = tmp_path / "bad.csv"
    g.write_text("x,z\n0,0\n1,1\n")
    with pytest.raises(ValidationError, match="column 'y'"):
        ReferencePath.from_csv(g, 30.0)


@pytest.mark.parametrize(
    "x,y,match",
    [([0.0], [0.0], "at least two"), ([0, 1, 1, 2], [0, 0, 0, 0], "repeats"), ([0, float("nan"), 2], [0, 0, 0], "finite"),
     ([0, 10, 0], [0, 0, 0], "cusps")],
)
def test_bad_waypoints(x, y, match):
    with pytest.raises(ValidationError, match=match):
        ReferencePath.from_waypoints(np.array(x, float), np.array(y, float), 10.0)


# --------------------------------------------------------------------------- properties
profiles = st.lists(st.floats(-0.05, 0.05), min_size=2, max_size=6)


def _path_from(kappas, seg=60.0, closed=False):
    s = np.arange(len(kappas)) * seg
    return ReferencePath.from_curvature(s, np.array(kappas), 10.0, closed=closed)


@settings(max_examples=150, deadline=None)
@given(kappas=profiles, frac=st.floats(0.02, 0.98), lateral=st.floats(-2.0, 2.0), noise=st.floats(-3.0, 3.0))
def test_round_trip_position_project(kappas, frac, lateral, noise):
    p = _path_from(kappas)
    s = frac * p.length
    x, y = p.position(s, lateral)
    proj = p.project(x, y, s_hint=s + noise)
    assert proj.s == pytest.approx(s, abs=0.02)
    assert proj.lateral_error == pytest.approx(lateral, abs=2e-3)
    # a global search finds this point or a nearer one (the path may cross itself)
    glob = p.project(x, y)
    assert abs(glob.lateral_error) <= abs(lateral) + 2e-3


@settings(max_examples=100, deadline=None)
@given(frac=st.floats(0.0, 1.0), lateral=st.floats(-2.0, 2.0), radius=st.floats(20.0, 200.0))
def test_closed_loop_wraps(frac, lateral, radius):
    p = ReferencePath.from_curvature([0.0, 2 * math.pi * radius], [1 / radius, 1 / radius], 10.0, closed=True)
    s = frac * p.length
    x, y = p.position(s, lateral)
    # a hint on the other side of the seam still finds the point
    proj = p.project(x, y, s_hint=(s + 1.0) % p.length)
    ds = (proj.s - s + 0.5 * p.length) % p.length - 0.5 * p.length
    assert abs(ds) < 0.02
    assert proj.lateral_error == pytest.approx(lateral, abs=2e-3)
    assert 0.0 <= proj.s < p.length
    assert math.hypot(x, y - radius) == pytest.approx(radius - lateral, abs=2e-3)


@settings(max_examples=100, deadline=None)
@given(frac=st.floats(0.05, 0.95), lateral=st.floats(-3.5, 1.0), gap=st.floats(3.0, 8.0))
def test_near_self_path_never_jumps_branch(frac, lateral, gap):
    # hairpin: straight out, U-turn of radius gap/2, straight back gap metres to the right
    r = gap / 2.0
    straight = 100.0
    turn = math.pi * r
    s_knots = [0.0, straight, straight + 1e-3, straight + turn, straight + turn + 1e-3, 2 * straight + turn]
    k = [0.0, 0.0, -1 / r, -1 / r, 0.0, 0.0]
    p = ReferencePath.from_curvature(s_knots, k, 10.0, ds=0.05)
    s = frac * straight
    x, y = p.position(s, lateral)
    proj = p.project(x, y, s_hint=s)
    # the returning branch may be nearer than the outgoing one: the hint keeps us on ours
    assert proj.s == pytest.approx(s, abs=0.05)
    assert proj.lateral_error == pytest.approx(lateral, abs=1e-2)


def test_projection_is_local_work():
    # O(1): projection cost does not grow with path length
    import time

    def cost(length):
        p = ReferencePath.from_curvature([0.0, length], [0.001, 0.001], 10.0)
        s = 0.5 * length
        x, y = p.position(s, 0.3)
        p.project(x, y, s_hint=s)
        t0 = time.perf_counter()
        for _ in range(2000):
            p.project(x, y, s_hint=s)
        return time.perf_counter() - t0

    short, long = cost(200.0), cost(20000.0)
    assert long < 3.0 * short
