"""Kinematic single-track (bicycle) model: no tyre slip, the motion set by the steer angle.

The kinematic bicycle of CommonRoad's KS model (Althoff et al., *CommonRoad: Vehicle Models*,
2020, sec. 5) and of PythonRobotics' ``State.update``: neither wheel slips sideways, so the
rear axle moves along the heading and the car turns about the point where the wheel axes meet.
About the rear axle (speed v, wheelbase L = lf + lr, steer angle delta):

    x_r' = v*cos(yaw),   y_r' = v*sin(yaw),   yaw' = r = v*tan(delta)/L,   v' = a

with beta = 0 and a_y = v*r at the rear axle. Constant delta and v: the rear axle runs on a
circle of radius L/tan(delta) at yaw rate v*tan(delta)/L.

Pose at the CG, as every pathfollow plant's (the kernel projects the CG and the front axle,
lf ahead of it, onto the path): the same rigid motion written for x = x_r + lr*cos(yaw),
y = y_r + lr*sin(yaw), whose body-frame velocity is (v, lr*r):

    x' = v*cos(yaw) - lr*r*sin(yaw),   y' = v*sin(yaw) + lr*r*cos(yaw)

so the CG runs on the concentric circle of radius sqrt((L/tan(delta))^2 + lr^2). The outputs are
the CG's, as for the other plants: vy = lr*r, beta = atan(lr*tan(delta)/L), a_y = vy' + v*r
with vy' = lr*v'*tan(delta)/L (the steer rate is no input of a right-hand side: its term
lr*v*delta'/(L*cos^2 delta) is left out; at the rear axle beta = 0 and a_y = v*r exactly).
This sideslip is geometric, not a loss of grip: it reaches atan(lr*tan(delta_max)/L), 13.3 deg
for the C-class car at eq. 14's 20 deg; a run with a steer limit past about 29 deg needs
``sim.max_sideslip`` above its 20 deg, or its 'spun' end condition ends the run at full lock.

States: x, y, yaw, vx (v, the longitudinal speed, the same at every point of the body).
Yaw rate and sideslip are no states: they follow the steer angle at once (``ModelTags.kinematic``).
Speed: a = (speed_target - v)/tau, the first-order lag of the single-track models (0.5 s).
Steering: the simulator's actuator (eq. 14's angle and rate limits, optional lag), as for every
native plant. No forces act: the model takes no external force or moment (a crosswind fault is
ignored, and says so in the run's log), and friction, mass and tyres do not enter it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pathfollow.models.base import SPEED_TARGET, STEER, ModelTags, VehicleModel

STATE_NAMES = ("x", "y", "yaw", "vx")
S_X, S_Y, S_YAW, S_VX = range(4)
N_STATES = 4

SPEED_TIME_CONSTANT = 0.5  # s, as the single-track models

# parameter vector layout
P_LF = 0
P_LR = 1
P_SPEED_TAU = 2
N_PARAMS = 3


def pack(vehicle, tire=None, friction: float | None = None) -> np.ndarray:
    """Parameter vector: the axle distances and the speed lag (tyre and friction do not enter)."""
    p = np.zeros(N_PARAMS)
    p[P_LF] = vehicle.cg_to_front_axle
    p[P_LR] = vehicle.cg_to_rear_axle
    p[P_SPEED_TAU] = SPEED_TIME_CONSTANT
    return p


@njit(error_model="numpy")
def derivative_into(t, x, u, p, dx):
    """The right-hand side written into ``dx`` (the integrator's preallocated buffer)."""
    lr = p[P_LR]
    v = x[S_VX]
    yaw = x[S_YAW]
    r = v * math.tan(u[STEER]) / (p[P_LF] + lr)
    c = math.cos(yaw)
    s = math.sin(yaw)
    dx[S_X] = v * c - lr * r * s
    dx[S_Y] = v * s + lr * r * c
    dx[S_YAW] = r
    dx[S_VX] = (u[SPEED_TARGET] - v) / p[P_SPEED_TAU]


@njit(error_model="numpy")
def derivative(t, x, u, p):
    """Pure right-hand side f(t, x, u, p) -> dx."""
    dx = np.empty(N_STATES)
    derivative_into(t, x, u, p, dx)
    return dx


@njit(error_model="numpy")
def outputs(t, x, u, p):
    """OUTPUT_NAMES at the CG: vx, vy = lr*r, r, beta, a_y, a_x (body frame)."""
    lr = p[P_LR]
    v = x[S_VX]
    k = math.tan(u[STEER]) / (p[P_LF] + lr)  # path curvature of the rear axle
    r = v * k
    vx_dot = (u[SPEED_TARGET] - v) / p[P_SPEED_TAU]
    vy = lr * r
    out = np.empty(6)
    out[0] = v
    out[1] = vy
    out[2] = r
    out[3] = math.atan(lr * k)  # the CG's sideslip atan(vy/v), kept through standstill (the direction it will roll)
    out[4] = lr * vx_dot * k + v * r
    out[5] = vx_dot - vy * r
    return out


def initial_state(x: float, y: float, yaw: float, speed: float, p: np.ndarray) -> np.ndarray:
    """At pose (x, y, yaw) of the CG, rolling at ``speed``."""
    return np.array([x, y, yaw, speed])


MODEL = VehicleModel(
    name="kinematic-single-track",
    description="kinematic bicycle (CommonRoad KS, PythonRobotics): no tyre slip, yaw rate v*tan(delta)/L; pose at the CG",
    state_names=STATE_NAMES,
    derivative=derivative,
    outputs=outputs,
    pack=pack,
    initial_state=initial_state,
    uses_tire=False,
    derivative_into=derivative_into,
    tags=ModelTags(kinematic=True, known_failures={
        "reference_derivative_under_external_load": "a kinematic model has no forces: an external force or moment cannot move it"}),
)
