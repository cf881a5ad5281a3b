"""CommonRoad's multi-body model as a plant: mapping, guards, and cross-validation against dual-track."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("vehiclemodels")

from pathfollow.controllers.registry import make_controller  # noqa: E402
from pathfollow.experiments.cross_validation import commonroad_pair, step_response  # noqa: E402
from pathfollow.models.commonroad_mb import COMMONROAD_GRAVITY, adapt_vehicle, commonroad_parameters, dual_track_equivalent  # noqa: E402
from pathfollow.params.tyres import TIRE_A  # noqa: E402
from pathfollow.params.vehicle import C_CLASS  # noqa: E402
from pathfollow.paths.reference_path import ReferencePath  # noqa: E402
from pathfollow.sim.config import SimConfig  # noqa: E402
from pathfollow.sim.simulator import PlantSetup, simulate  # noqa: E402

SPEED = 20.0
LINEAR_STEER = math.radians(0.5)  # ay ~ 1.4 m/s^2: the linear range


def test_c_class_adaptation_keeps_mass_and_static_axle_loads():
    p = adapt_vehicle(C_CLASS, TIRE_A)
    g = COMMONROAD_GRAVITY
    assert p.m_s + p.m_uf + p.m_ur == pytest.approx(C_CLASS.mass, rel=1e-12)
    # CommonRoad's static front axle load (init_mb): m_s*g*b/L + m_uf*g; ours m*g*lr/L
    front_cr = p.m_s * g * p.b / (p.a + p.b) + p.m_uf * g
    assert front_cr == pytest.approx(C_CLASS.mass * g * C_CLASS.cg_to_rear_axle / C_CLASS.wheelbase, rel=1e-12)
    assert p.a + p.b == pytest.approx(C_CLASS.wheelbase, rel=1e-12)
    # the cornering stiffness per load lies between tyre A's at the rear and at the front static wheel loads
    front, rear = (0.5 * f for f in C_CLASS.static_axle_loads())
    ratios = sorted(TIRE_A.cornering_stiffness_at(fz) / fz for fz in (front, rear))
    assert ratios[0] < -p.tire.p_ky1 < ratios[1]
    assert p.tire.p_dy1 == pytest.approx(C_CLASS.friction * TIRE_A.lateral_peak_friction + C_CLASS.friction * TIRE_A.lateral_peak_friction_load_sensitivity * ((front + rear) / 2 - TIRE_A.nominal_load) / TIRE_A.nominal_load)


def test_dual_track_equivalent_tyre_is_commonroads_pure_slip_curve():
    from vehiclemodels.utils.tire_model import formula_lateral

    from pathfollow.models.tyres import lateral_force, pack_tire

    _, tire = dual_track_equivalent(1)
    cr = commonroad_parameters(1).tire
    for fz in (1500.0, 3000.0, 4500.0):
        for alpha in (0.005, 0.03, 0.1):
            # CommonRoad's slip angle is the negative of ISO's; at zero camber its shifts vanish
            expected = formula_lateral(-alpha, 0.0, fz, cr)[0]
            assert lateral_force(math.tan(alpha), fz, 1.0, pack_tire(tire)) == pytest.approx(expected, rel=2e-3)


def test_start_at_standstill_is_a_status():
    path = ReferencePath.from_curvature(np.array([0.0, 200.0]), np.zeros(2), 10.0)
    r = simulate(path, make_controller("stanley"), PlantSetup(model="commonroad-mb"), SimConfig(initial_speed=0.5))
    assert r.status == "plant-limit"
    assert r.message.startswith("standstill: commonroad-mb cannot start at 0.50 m/s")
    assert r.n_samples == 1


def test_stopping_is_a_status_not_a_traceback():
    s = np.linspace(0.0, 60.0, 7)
    path = ReferencePath.from_curvature(s, np.zeros(7), np.array([8.0, 8.0, 6.0, 4.0, 2.0, 0.0, 0.0]), speed_s=s)
    r = simulate(path, make_controller("stanley"), PlantSetup(model="commonroad-mb"), SimConfig())
    assert r.status == "plant-limit"
    assert "standstill" in r.message and float(r["vx"][-1]) < 1.5
    assert r["s"][-1] > 30.0  # it drove most of the way first


def test_wheel_lift_beyond_the_limit_is_a_status():
    """CommonRoad's vehicle 1 on its own tyre: a 4 deg step at 25 m/s takes a wheel's spring load below zero."""
    figures, r = step_response(PlantSetup(model="commonroad-mb-vehicle1"), math.radians(4.0), 25.0, duration=2.0)
    assert r.status == "plant-limit"
    assert r.message.startswith("wheel-lift:")
    assert np.max(np.abs(r["ay"])) > 0.8 * 9.81  # it got there at the limit, not by a start-up glitch


@pytest.fixture(scope="module")
def linear_step():
    dual, mb = commonroad_pair(1)
    return step_response(dual, LINEAR_STEER, SPEED)[0], step_response(mb, LINEAR_STEER, SPEED)[0], dual.vehicle


def test_cross_validation_linear_range(linear_step):
    """Same car (CommonRoad vehicle 1: mass, inertia, geometry, tyre) in both plants.

    Steady yaw-rate gain: our dual-track is neutral with a tyre whose stiffness is linear in load
    (gain = V/L, closed form); CommonRoad's MB takes the tyre forces' moments about the sprung
    mass's CG (a_s, b_s), which the closed-form bicycle with those arms predicts as ~5 % less gain.
    Tolerance: that closed-form residue to 1.5 % (roll, compliance and the unsprung masses are the
    rest), the two plants within 7 % of each other; response times within 5 % (our 0.1 m
    relaxation length adds ~5 ms lag at 20 m/s, CommonRoad's compliant joints a similar amount).
    """
    dual, mb, vehicle = linear_step
    assert dual.status == mb.status == "completed"
    length = vehicle.wheelbase
    assert dual.yaw_rate_gain == pytest.approx(SPEED / length, rel=5e-3)
    p = adapt_vehicle(vehicle, dual_track_equivalent(1)[1])
    k = -p.tire.p_ky1
    lf, lr = vehicle.cg_to_front_axle, vehicle.cg_to_rear_axle
    # delta = L*r/V + m*V*r/L*(b/Cf - a/Cr), Cf = k*m*g*lr/L, Cr = k*m*g*lf/L
    understeer = length / (k * COMMONROAD_GRAVITY) * (p.b / lr - p.a / lf)
    gain_bicycle = SPEED / (length + SPEED**2 * understeer / length)
    assert mb.yaw_rate_gain == pytest.approx(gain_bicycle, rel=0.015)
    gain_diff = mb.yaw_rate_gain / dual.yaw_rate_gain - 1.0
    assert -0.07 < gain_diff < -0.03  # the sprung-mass reference must show, and no more than it explains
    assert mb.response_time == pytest.approx(dual.response_time, rel=0.05)
    assert 0.1 < dual.response_time < 0.4
