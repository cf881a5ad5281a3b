"""The body's sideslip along ``sta-rate``'s feasible reference, from the rear axle's response to the reference's
lateral acceleration (option ``reference_sideslip``; docs/paper-notes.md 5.14).

Why. The clearance rows (clearance.py) turn the design car's body with the reference's course e_r', but the body
points along its yaw, which differs from the course by the sideslip beta (course = yaw + beta). On ISO 3888-1 at
80 km/h the car runs at 3-3.7 deg of sideslip through the exit gate, which swings the rear bumper 0.13-0.16 m
towards the last cones (paper-notes 5.13). A steady sideslip, beta_ss = (lr - lf*m*V^2/(L*Cr))*rho, follows
the curvature at once and reads the weave's transient wrong (5.13 tried it: tried and not kept).

What. With the lateral acceleration a_y prescribed (the law makes the car's a_y follow V^2*rho_f), the single-
track model's sideslip no longer depends on the front axle: m*a_y = Fyf + Fyr gives Fyf, and the yaw balance
Iz*r_dot = lf*Fyf - lr*Fyr = lf*m*a_y - L*Fyr with Fyr = Cr*(-beta + lr*r/V) (eq. 1's rear axle) leaves

    beta_dot = a_y/V - r
    r_dot    = (L*Cr/Iz)*beta - (L*Cr*lr/(Iz*V))*r + (lf*m/Iz)*a_y

a lightly damped second-order system (Table I at 80 km/h: 7.5 rad/s, damping 0.32) whose steady state is
beta_ss above and r = V*rho. Design data only (Cr, Iz, lf, lr, m of eq. 1, mu in Cr as there). Checked against
the dual-track plant's sideslip fed with its own a_y on ISO 3888-1 at 80 km/h: rms 0.0036 rad, peak 0.052
against 0.060 rad (tests/controllers/test_sta_rate_body_sideslip.py holds the closed forms).

Discretised in arc length on the reference's QP points (``h`` apart, V constant over a step) by the trapezoidal
rule (A-stable; second order), for many input columns at once: the response is linear in the QP's variables.
"""

from __future__ import annotations

import numpy as np

from pathfollow.models import design_model
from pathfollow.models.design_model import DesignCoefficients


def rear_axle_matrices(speed: float, c: DesignCoefficients) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x = (beta, r) driven by a_y at speed V, for the design model's coefficients ``c``."""
    m, iz, lf, lr, cr = c.mass, c.yaw_inertia, c.cg_to_front_axle, c.cg_to_rear_axle, c.axle_stiffness_rear
    wheelbase = lf + lr
    a = np.array([[0.0, -1.0], [wheelbase * cr / iz, -wheelbase * cr * lr / (iz * speed)]])
    b = np.array([1.0 / speed, lf * m / iz])
    return a, b


def steady_state(curvature: float, speed: float, c: DesignCoefficients) -> np.ndarray:
    """(beta, r) on a circle of ``curvature`` at ``speed``: eq. 7's beta_ss = (lr - lf*m*V^2/(L*Cr))*rho, r = V*rho."""
    return np.array(design_model.steady_state(c, speed, curvature)[:2])


def sideslip_response(speed: np.ndarray, h: float, ay: np.ndarray, x0: np.ndarray, c: DesignCoefficients) -> np.ndarray:
    """beta at the m points ``h`` apart (arc length) for the a_y columns ``ay`` (m x c: a_y at the points, linear in
    between); x0: (2,) or (2, c), the state at the first point. Trapezoidal steps with V of the step's first point."""
    ay = np.asarray(ay, dtype=float)
    cols = ay.reshape(ay.shape[0], -1)
    x = np.broadcast_to(np.asarray(x0, dtype=float).reshape(2, -1), (2, cols.shape[1])).copy()
    out = np.empty_like(cols)
    out[0] = x[0]
    eye = np.eye(2)
    for k in range(cols.shape[0] - 1):
        v = max(float(speed[k]), 1e-3)
        a, b = rear_axle_matrices(v, c)
        tau = h / v
        left = np.linalg.inv(eye - 0.5 * tau * a)
        x = left @ ((eye + 0.5 * tau * a) @ x + (0.5 * tau) * b[:, None] * (cols[k] + cols[k + 1])[None, :])
        out[k + 1] = x[0]
    return out.reshape(ay.shape)
