"""The design model: the linear single-track model of the paper and what follows from it.

One place for eq. 1 (sideslip and yaw-rate dynamics), eq. 5 (lateral-error
acceleration), eq. 6 (the error-dynamics matrices), eqs. 7-8 (the steady state
on a circle) and eq. 10 (eq. 6 about that steady state: the same A and B1).
Every consumer (the linear single-track plant, LQR, the MPCs' prediction model,
the sideslip observer, the equivalent command of SMC/STA) takes its numbers
from here, so changing a coefficient changes them all.

Coefficients are the axle stiffnesses mu*Cf and mu*Cr (Table I's Cf, Cr are
already those of an axle, "twice a single tyre"). The formulas that run in a
hot path (:func:`eq1_rates`, :func:`steady_state_steer`) use only + - * /, so
the same code runs on floats, compiled by numba (the plant) and on CasADi
expressions (:func:`symbolic_derivatives`, the MPC). Speed floors are the
caller's business: every function divides by the speed it is given.

Sign note: eq. 6 as printed has +mu(lf Cf - lr Cr)/Iz in A[1, 0], eq. 1 has
the minus sign; eq. 6 is derived from eq. 1, so :func:`error_dynamics_matrices`
follows eq. 1 (``printed_sign=True`` gives the printed matrix; see
docs/paper-notes.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class DesignCoefficients(NamedTuple):
    """Everything eq. 1 needs, from one :class:`~pathfollow.params.vehicle.VehicleParams`."""

    mass: float  # kg
    yaw_inertia: float  # kg m^2
    cg_to_front_axle: float  # m (lf)
    cg_to_rear_axle: float  # m (lr)
    axle_stiffness_front: float  # N/rad, mu*Cf
    axle_stiffness_rear: float  # N/rad, mu*Cr


def coefficients_of(mass, yaw_inertia, lf, lr, cornering_stiffness_front, cornering_stiffness_rear, friction):
    """The six coefficients (as a plain tuple) from Table I's seven numbers: the axle
    stiffnesses times the friction. Plain arithmetic: the compiled plant calls it on its
    parameter vector (whose friction entry faults change at run time)."""
    return mass, yaw_inertia, lf, lr, friction * cornering_stiffness_front, friction * cornering_stiffness_rear


def coefficients(vehicle) -> DesignCoefficients:
    """The design-model coefficients of ``vehicle`` (axle stiffnesses times its friction)."""
    return DesignCoefficients(*coefficients_of(
        vehicle.mass, vehicle.yaw_inertia, vehicle.cg_to_front_axle, vehicle.cg_to_rear_axle,
        vehicle.cornering_stiffness_front, vehicle.cornering_stiffness_rear, vehicle.friction,
    ))


# ---------------------------------------------------------------------------- eq. 1


def eq1_rates(m, iz, lf, lr, cf, cr, v, beta, r, delta):
    """Eq. 1 on the coefficients one by one: (beta_dot, r_dot).

    Plain arithmetic only: numba compiles it for the plant, CasADi traces it for the MPC.
    """
    beta_dot = -(cf + cr) / (m * v) * beta - (1.0 + (lf * cf - lr * cr) / (m * v * v)) * r + cf / (m * v) * delta
    r_dot = -(lf * cf - lr * cr) / iz * beta - (lf * lf * cf + lr * lr * cr) / (iz * v) * r + lf * cf / iz * delta
    return beta_dot, r_dot


def derivatives(c: DesignCoefficients, speed, beta, yaw_rate, steer):
    """Eq. 1: (beta_dot, yaw_rate_dot) at ``speed`` (m/s)."""
    return eq1_rates(c[0], c[1], c[2], c[3], c[4], c[5], speed, beta, yaw_rate, steer)


def symbolic_derivatives(c, speed, beta, yaw_rate, steer):
    """Eq. 1 on CasADi expressions (any of the arguments, ``c``'s entries included, may be
    SX/MX symbols): the very formula of :func:`derivatives`, so the MPC predicts with the
    same coefficients as every other consumer. Needs no CasADi import: the formula is
    plain arithmetic, which CasADi's types overload."""
    return eq1_rates(c[0], c[1], c[2], c[3], c[4], c[5], speed, beta, yaw_rate, steer)


def lateral_velocity_terms(c: DesignCoefficients) -> tuple[float, float, float, float, float, float]:
    """The speed-independent factors of :func:`lateral_velocity_coefficients`:
    (a11*V, a12_model*V, b1, a21*V, a22*V, b2) with a12 = a12_model*V/V - V; a per-sample
    caller (the observer) computes them once and divides by the speed itself."""
    m, iz, lf, lr, cf, cr = c
    diff = lf * cf - lr * cr
    return -(cf + cr) / m, -diff / m, cf / m, -diff / iz, -(lf * lf * cf + lr * lr * cr) / iz, lf * cf / iz


def lateral_velocity_coefficients(c: DesignCoefficients, speed: float) -> tuple[float, float, float, float, float, float]:
    """Eq. 1 with the lateral velocity vy = speed*beta as state (small angles):
    vy_dot = a11 vy + a12 r + b1 delta, r_dot = a21 vy + a22 r + b2 delta.

    Returns (a11, a12, b1, a21, a22, b2); then the lateral acceleration is
    ay = vy_dot + speed*r = a11 vy + (a12 + speed) r + b1 delta.
    """
    n11, n12, b1, n21, n22, b2 = lateral_velocity_terms(c)
    inv = 1.0 / speed
    return n11 * inv, n12 * inv - speed, b1, n21 * inv, n22 * inv, b2


def state_matrices(c: DesignCoefficients, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 1 as d/dt (beta, r) = A (beta, r) + B delta: A (2x2), B (2,)."""
    m, iz, lf, lr, cf, cr = c
    v = speed
    diff = lf * cf - lr * cr
    a = np.array([
        [-(cf + cr) / (m * v), -1.0 - diff / (m * v * v)],
        [-diff / iz, -(lf * lf * cf + lr * lr * cr) / (iz * v)],
    ])
    b = np.array([cf / (m * v), lf * cf / iz])
    return a, b


# ---------------------------------------------------------------------------- eqs. 5, 6, 10


def steer_gain(c: DesignCoefficients) -> float:
    """mu*Cf/m: d e_ddot / d delta of eq. 5 (b1*V of eq. 1)."""
    return c.axle_stiffness_front / c.mass


def lateral_error_acceleration(c: DesignCoefficients, speed, beta, yaw_rate, steer, curvature):
    """Eq. 5: e_ddot = -mu(Cf+Cr)/m beta - mu(lf Cf - lr Cr)/(m V) r - kappa V^2 + mu Cf/m delta."""
    m, _iz, lf, lr, cf, cr = c
    return -(cf + cr) / m * beta - (lf * cf - lr * cr) / (m * speed) * yaw_rate - curvature * speed * speed + cf / m * steer


def error_dynamics_matrices(c: DesignCoefficients, speed: float, *, printed_sign: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 6: d/dt x = A x + B1 delta + B2 kappa with x = (beta, r, e_dot, e).

    Eq. 10 (the same about the steady state of eqs. 7-8) has the same A and B1.
    ``printed_sign`` flips A[1, 0] to the sign printed in eq. 6 (see the module docstring).
    """
    a2, b = state_matrices(c, speed)
    (a11, a12), (a21, a22) = a2
    m, _iz, lf, lr, cf, cr = c
    if printed_sign:
        a21 = -a21
    a = np.array([
        [a11, a12, 0.0, 0.0],
        [a21, a22, 0.0, 0.0],
        [-(cf + cr) / m, -(lf * cf - lr * cr) / (m * speed), 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ])
    b1 = np.array([b[0], b[1], cf / m, 0.0])
    b2 = np.array([0.0, 0.0, -speed * speed, 0.0])
    return a, b1, b2


# ---------------------------------------------------------------------------- eqs. 7, 8


def understeer_gradient(c: DesignCoefficients):
    """K (rad per m/s^2) of eq. 8: delta_ref = L kappa + K V^2 kappa, K = m/L (lr/(mu Cf) - lf/(mu Cr))."""
    m, _iz, lf, lr, cf, cr = c
    return m / (lf + lr) * (lr / cf - lf / cr)


def steady_state_steer(c, speed, curvature):
    """Eq. 8: delta_ref = L kappa + K V^2 kappa (plain arithmetic: floats, numpy or CasADi)."""
    wheelbase = c[2] + c[3]
    return wheelbase * curvature + understeer_gradient(c) * speed * speed * curvature


def steady_state(c: DesignCoefficients, speed, curvature) -> tuple[float, float, float]:
    """Eqs. 7, 8: (beta_ref, yaw_rate_ref, steer_ref) on a circle of ``curvature`` at ``speed``."""
    m, _iz, lf, lr, _cf, cr = c
    beta_ref = (lr - lf * m * speed * speed / (cr * (lf + lr))) * curvature
    return beta_ref, speed * curvature, steady_state_steer(c, speed, curvature)


def zero_dynamics_coefficients(c: DesignCoefficients, speed: float) -> tuple[float, float]:
    """Eqs. 11-13: the zero dynamics (e = e_dot = 0) of eq. 10 are s^2 + a1 s + a0 with
    a1 = mu lr Cr L/(Iz V), a0 = mu Cr L/Iz; returns (a1, a0)."""
    _m, iz, lf, lr, _cf, cr = c
    wheelbase = lf + lr
    return lr * cr * wheelbase / (iz * speed), cr * wheelbase / iz
