"""State layout shared by the single-track models (linear and nonlinear).

States x, y, yaw, vx, beta, yaw_rate; vy = vx*tan(beta). The models differ only
in their lateral dynamics; the pose kinematics, the output vector and the
initial state are assembled here once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

STATE_NAMES = ("x", "y", "yaw", "vx", "beta", "yaw_rate")
S_X, S_Y, S_YAW, S_VX, S_BETA, S_R = range(6)


@njit(cache=True)
def state_derivative(x, vx_dot, beta_dot, r_dot):
    """dx of the six states from the model's (vx_dot, beta_dot, r_dot) and the pose kinematics."""
    yaw = x[S_YAW]
    vx = x[S_VX]
    vy = vx * math.tan(x[S_BETA])
    dx = np.empty(6)
    dx[S_X] = vx * math.cos(yaw) - vy * math.sin(yaw)
    dx[S_Y] = vx * math.sin(yaw) + vy * math.cos(yaw)
    dx[S_YAW] = x[S_R]
    dx[S_VX] = vx_dot
    dx[S_BETA] = beta_dot
    dx[S_R] = r_dot
    return dx


@njit(cache=True)
def output_vector(x, ay, vx_dot):
    """The OUTPUT_NAMES vector (vx, vy, yaw_rate, beta, ay, ax) of a single-track state."""
    vx = x[S_VX]
    beta = x[S_BETA]
    r = x[S_R]
    vy = vx * math.tan(beta)
    out = np.empty(6)
    out[0] = vx
    out[1] = vy
    out[2] = r
    out[3] = beta
    out[4] = ay
    out[5] = vx_dot - vy * r
    return out


def initial_state(x: float, y: float, yaw: float, speed: float, p: np.ndarray) -> np.ndarray:
    """Rolling straight at ``speed``: no sideslip, no yaw rate."""
    return np.array([x, y, yaw, speed, 0.0, 0.0])
