"""The synthesized handling course meets every figure the paper gives (Sec. IV-B)."""

import math

import numpy as np
import pytest

from pathfollow.scenarios.handling import design_table
from pathfollow.scenarios.registry import get_scenario


@pytest.fixture(scope="module")
def course():
    return get_scenario("handling")


def test_length_to_a_millimetre(course):
    assert abs(course.path.length - 2273.848) < 1e-3


def test_curvature_extremes_reached_exactly(course):
    k = course.path.curvature
    assert k.max() == pytest.approx(0.0458, abs=1e-12)
    assert k.min() == pytest.approx(-0.032, abs=1e-12)


def test_curvature_continuous(course):
    k = course.path.curvature
    jumps = np.abs(np.diff(np.append(k, k[0])))
    # steepest clothoid: 0.0458 over 25 m -> 1.8e-4 per 0.1 m sample
    assert jumps.max() < 2.5e-4


def test_speed_extremes(course):
    v = course.path.speed * 3.6
    assert abs(v.min() - 32.5) < 0.05
    assert abs(v.max() - 113.6) < 0.05


def test_top_speed_on_the_main_straight(course):
    p = course.path
    at_top = p.s[p.speed >= p.speed.max() - 1e-9]
    main = course.params["straights_m"]["main"]
    assert at_top.size > 0 and at_top.max() <= main and np.all(p.curvature[p.speed >= p.speed.max() - 1e-9] == 0.0)


def test_lap_time(course):
    v = np.append(course.path.speed, course.path.speed[0])
    t = np.trapezoid(1.0 / v, dx=course.path.ds)
    assert abs(t - 141.0) <= 3.0


def test_closes(course):
    p = course.path
    assert course.closed and p.closed
    x_end, y_end = p.position(p.length - 1e-9)
    assert math.hypot(x_end - p.x[0], y_end - p.y[0]) < 0.01
    assert abs(p.total_turn - 2 * math.pi) < 1e-5


def test_speed_respects_limits(course):
    p = course.path
    v = np.append(p.speed, p.speed[0])
    a = np.diff(v**2) / (2 * p.ds)
    assert a.max() <= 1.2 + 1e-6 and a.min() >= -1.5 - 1e-6
    assert np.all(p.speed**2 * np.abs(p.curvature) <= p.speed.min() ** 2 * 0.0458 + 1e-9)


def test_design_table_sums_to_length():
    rows = design_table()
    assert sum(r["length_m"] for r in rows) == pytest.approx(2273.848, abs=1e-9)
    assert all(r["length_m"] > 0 for r in rows)
