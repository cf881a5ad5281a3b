"""Simulator: end statuses, determinism, trace contract."""

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import TRACE_COLUMNS, PlantSetup, simulate
from tests.helpers import ConstantSteer, ConstantSteerParams, SequenceSteer

LIN = PlantSetup(model="linear-single-track")
REQUIRED = ("t", "s", "x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "steer_cmd", "steer", "lateral_error", "heading_error",
            "lateral_error_rate", "curvature", "yaw_rate_ref", "ay", "step_time_us")


def straight(length=300.0, v=20.0):
    return ReferencePath.from_curvature([0.0, length], [0.0, 0.0], v)


def test_trace_has_contract_columns():
    assert set(REQUIRED) <= set(TRACE_COLUMNS)
    res = simulate(straight(), make_controller("pure-pursuit"), LIN, SimConfig(initial_offset=0.5))
    assert res.status == "completed"
    for c in REQUIRED:
        assert c in res.columns
        assert np.all(np.isfinite(res[c]))
    assert np.allclose(np.diff(res["t"]), 0.01)
    assert res["lateral_error"][0] == pytest.approx(0.5)
    assert res["s"][-1] >= 300.0 - 1e-6


def test_completed_and_deterministic():
    a = simulate(straight(), make_controller("pure-pursuit"), LIN, SimConfig(initial_offset=0.5, initial_heading=0.05))
    b = simulate(straight(), make_controller("pure-pursuit"), LIN, SimConfig(initial_offset=0.5, initial_heading=0.05))
    assert a.status == b.status == "completed"
    for c in TRACE_COLUMNS:
        if c != "step_time_us":
            assert np.array_equal(a[c], b[c]), c


def test_off_path_status():
    res = simulate(straight(), ConstantSteer(ConstantSteerParams(steer=0.1)), LIN, SimConfig())
    assert res.status == "off-path"
    assert abs(res["lateral_error"][-1]) > 2.0
    assert "lateral error" in res.message


def test_timeout_status():
    res = simulate(straight(1000.0), make_controller("pure-pursuit"), LIN, SimConfig(max_time=2.0))
    assert res.status == "timeout"
    assert res.sim_time_s == pytest.approx(2.0, abs=0.011)


def test_diverged_on_non_finite_command():
    res = simulate(straight(), SequenceSteer([0.0] * 50 + [float("nan")]), LIN, SimConfig())
    assert res.status == "diverged"


def test_spun_status():
    # a huge steer at speed on the linear model builds a sideslip beyond the limit
    res = simulate(straight(2000.0, 30.0), ConstantSteer(ConstantSteerParams(steer=0.3)), LIN,
                   SimConfig(max_lateral_error=1e4, max_sideslip=math.radians(2.0)))
    assert res.status == "spun"


def test_initial_pose_options():
    res = simulate(straight(), make_controller("pure-pursuit"), LIN, SimConfig(initial_offset=-1.0, initial_heading=math.radians(5), duration=0.02))
    assert res["lateral_error"][0] == pytest.approx(-1.0)
    assert res["heading_error"][0] == pytest.approx(math.radians(5))
    assert res["vx"][0] == pytest.approx(20.0)


def test_closed_loop_completes_one_lap():
    r = 60.0
    p = ReferencePath.from_curvature([0.0, 2 * math.pi * r], [1 / r, 1 / r], 12.0, closed=True)
    res = simulate(p, make_controller("pure-pursuit"), LIN, SimConfig())
    assert res.status == "completed"
    assert res.sim_time_s == pytest.approx(2 * math.pi * r / 12.0, rel=0.02)


def test_start_on_a_path_that_passes_its_start_again():
    # 2.1 laps of a circle: the start point is also at s = 942 m and s = 1885 m
    r = 150.0
    p = ReferencePath.from_curvature([0.0, 2000.0], [1 / r, 1 / r], 15.0)
    res = simulate(p, make_controller("pure-pursuit"), LIN, SimConfig(duration=5.0))
    assert res["s"][0] == pytest.approx(0.0, abs=1e-6)
    assert res["s"][-1] == pytest.approx(15.0 * 5.0, rel=0.01)
