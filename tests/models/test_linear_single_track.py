"""The design model against the paper's closed-form steady state (eqs. 7, 8)."""

import math

import numpy as np
import pytest

from pathfollow.models.linear_single_track import MODEL
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import PlantSetup, simulate
from tests.helpers import ConstantSteer, ConstantSteerParams


def steady_state_refs(v, vx, kappa):
    m, lf, lr, cf, cr, mu = v.mass, v.cg_to_front_axle, v.cg_to_rear_axle, v.cornering_stiffness_front, v.cornering_stiffness_rear, v.friction
    beta_ref = (lr - lf * m * vx**2 / (mu * cr * (lf + lr))) * kappa  # eq. 7
    delta_ref = (lf + lr) * kappa + m * vx**2 * (lr * cr - lf * cf) / (mu * cf * cr * (lf + lr)) * kappa  # eq. 8
    return beta_ref, vx * kappa, delta_ref


def test_circle_100m_at_72kmh_settles_to_eq7_eq8():
    vx, radius = 72 / 3.6, 100.0
    beta_ref, yaw_rate_ref, delta_ref = steady_state_refs(C_CLASS, vx, 1 / radius)
    # drive the reference steer of eq. 8 on a circle, starting on it (steer held from t=0)
    path = ReferencePath.from_curvature([0, 2 * math.pi * radius], [1 / radius, 1 / radius], vx, closed=True)
    ctrl = ConstantSteer(ConstantSteerParams(steer=delta_ref))
    res = simulate(path, ctrl, PlantSetup(model="linear-single-track"), SimConfig(duration=15.0, max_lateral_error=50.0))
    assert res.status == "completed"
    tail = slice(-100, None)
    assert np.allclose(res["yaw_rate"][tail], yaw_rate_ref, rtol=0.01)
    assert np.allclose(res["beta"][tail], beta_ref, rtol=0.01)
    assert np.allclose(res["steer"][tail], delta_ref, rtol=0.01)
    # and it drives a circle of radius R: the yaw rate equals V/R
    assert math.isclose(np.mean(res["vx"][tail]) / np.mean(res["yaw_rate"][tail]), radius, rel_tol=0.01)


def test_derivative_matches_eq1_matrix():
    v = C_CLASS
    p = MODEL.pack(v)
    vx, beta, r, delta = 25.0, 0.01, 0.05, 0.02
    dx = MODEL.derivative(0.0, np.array([0, 0, 0, vx, beta, r]), np.array([delta, vx]), p)
    mu, m, iz, lf, lr, cf, cr = v.friction, v.mass, v.yaw_inertia, v.cg_to_front_axle, v.cg_to_rear_axle, v.cornering_stiffness_front, v.cornering_stiffness_rear
    a11 = -mu * (cf + cr) / (m * vx)
    a12 = -1 - mu * (lf * cf - lr * cr) / (m * vx**2)
    a21 = -mu * (lf * cf - lr * cr) / iz
    a22 = -mu * (lf**2 * cf + lr**2 * cr) / (iz * vx)
    b1, b2 = mu * cf / (m * vx), mu * lf * cf / iz
    assert dx[4] == pytest.approx(a11 * beta + a12 * r + b1 * delta, rel=1e-12)
    assert dx[5] == pytest.approx(a21 * beta + a22 * r + b2 * delta, rel=1e-12)


def test_derivative_is_pure():
    p = MODEL.pack(C_CLASS)
    x = np.array([1.0, 2.0, 0.3, 20.0, 0.01, 0.1])
    u = np.array([0.05, 22.0])
    x0, u0, p0 = x.copy(), u.copy(), p.copy()
    a = MODEL.derivative(0.0, x, u, p)
    b = MODEL.derivative(0.0, x, u, p)
    assert np.array_equal(a, b)
    assert np.array_equal(x, x0) and np.array_equal(u, u0) and np.array_equal(p, p0)


def test_finite_at_standstill():
    p = MODEL.pack(C_CLASS)
    dx = MODEL.derivative(0.0, np.array([0, 0, 0, 0.0, 0.0, 0.0]), np.array([0.3, 0.0]), p)
    assert np.all(np.isfinite(dx))
