"""Dual-track (four-wheel) plant: the stand-in for the paper's CarSim vehicle.

Planar rigid body (vx, vy, yaw rate in the body frame) on four wheels, each with
its own spin, transient slips, load and combined-slip Magic-Formula forces
(:mod:`pathfollow.models.tyres`). No roll, pitch or suspension; no aligning
moment; parallel steer (both front wheels at the applied angle delta).

Body (ISO 8855, wheel i at (x_i, y_i) = (lf | -lr, +-track/2), left positive):
    m*(dvx/dt - vy*r) = sum Fx_i - 0.5*rho*CdA*vx*|vx|
    m*(dvy/dt + vx*r) = sum Fy_i
    Iz*dr/dt          = sum (x_i*Fy_i - y_i*Fx_i)
with (Fx_i, Fy_i) the wheel-frame tyre forces rotated by the wheel steer angle.

Transient slip, first-order relaxation (Pacejka, *Tyre and Vehicle Dynamics*,
3rd ed., 2012, section 7.2; the contact-point deflection over the relaxation
length is the state, so slip stays finite at standstill):
    sigma_x*dkappa'/dt = (omega*R - V_x) - V_r*kappa'
    sigma_y*dq'/dt     = -V_y - V_r*q',     alpha' = atan(q')
V_x, V_y: the wheel-frame velocity of the wheel centre; V_r = sqrt(V_x^2 +
SLIP_SPEED_FLOOR^2) in place of |V_x|, so that the steady state is the usual
kappa = (omega*R - V_x)/|V_x|, alpha = -atan(V_y/|V_x|) at speed (error
< 0.2 % above 15 m/s) and the tyre is a damped spring at rest. No 1/vx anywhere.

Wheel spin: I_w*domega/dt = T_drive - (T_brake + f_r*Fz*R)*tanh(omega/SPIN_SMOOTHING) - Fx*R;
the tanh makes brake and rolling-resistance torques smooth at standstill
(SPIN_SMOOTHING keeps the brake's stiffness T_b/(I_w*eps) inside RK4's
stability range at dt = 1 ms with the full brake torque).

Loads: static share plus longitudinal (m*ax*h/L) and lateral (axle mass share
* ay*h/track, roll moment split like the static load for want of roll
stiffnesses) transfer, from first-order filtered ax, ay states
(LOAD_FILTER_TIME_CONSTANT) to avoid the algebraic loop; Fz >= 0.

Tyres: through the tyre seam (:mod:`pathfollow.models.tyre_model`); ``model_for(tyre)`` is
this plant compiled for another tyre model (``dual-track+mf61``), ``MODEL`` the default one's.

Speed controller: PI on u[1] with feed-forward of drag and rolling resistance,
a_cmd = KP*e + KI*integral(e), clipped to [-MAX_BRAKE_DECELERATION,
MAX_DRIVE_ACCELERATION]; wheel torque R*(m_eq*a_cmd + resistances), m_eq = m +
4*I_w/R^2, drive split by front_drive_share, brake by front_brake_share, each
saturated at max_drive_torque / max_brake_torque. The integral is a state; it
integrates e/(1 + (e/SPEED_INTEGRAL_BAND)^2), so that large transient errors
hardly wind it up, and stops while the demand is cut off in the error's
direction (anti-windup). Traction control and ABS fade each wheel's drive or
brake torque out between slip ratios SLIP_RATIO_LIMIT and +SLIP_RATIO_BAND
(without them the speed controller spins the front wheels at the lateral limit).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
from numba import njit

# fast-math without the no-NaN/no-inf assumptions (a blown-up state must stay visible) and
# without reassociation, which let a kernel compiled in this process and the same kernel
# loaded from numba's disk cache differ in the last bits (then amplified by the MPC)
FASTMATH = {"nsz", "arcp", "contract", "afn"}

from pathfollow.models.base import SPEED_TARGET, STEER, ModelTags, VehicleModel
from pathfollow.models.tyre_model import TyreModel, compile_for
from pathfollow.models.tyres import TYRE_MODEL as DEFAULT_TYRE
from pathfollow.params.tyres import TIRE_A
from pathfollow.units import AIR_DENSITY, GRAVITY

LOAD_FILTER_TIME_CONSTANT = 0.08  # s
SLIP_SPEED_FLOOR = 1.0  # m/s
SPIN_SMOOTHING = 1.5  # rad/s
SPEED_KP = 0.8  # 1/s
SPEED_KI = 0.16  # 1/s^2 (critically damped speed loop, natural frequency 0.4 rad/s)
SPEED_INTEGRAL_BAND = 0.5  # m/s, speed errors much larger than this are hardly integrated
MAX_DRIVE_ACCELERATION = 2.5  # m/s^2
MAX_BRAKE_DECELERATION = 6.0  # m/s^2
SLIP_RATIO_LIMIT = 0.12  # traction control / ABS start cutting torque here (pure-slip peak ~0.14)
SLIP_RATIO_BAND = 0.05  # and have cut it all this much further
MIN_BETA_SPEED = 0.1  # m/s, for the beta output only

# parameter vector layout
P_MASS = 0
P_YAW_INERTIA = 1
P_LF = 2
P_LR = 3
P_TRACK_FRONT = 4
P_TRACK_REAR = 5
P_CG_HEIGHT = 6
P_WHEEL_RADIUS = 7
P_WHEEL_INERTIA = 8
P_DRAG = 9  # 0.5*rho*CdA, kg/m
P_ROLLING = 10
P_FRONT_DRIVE_SHARE = 11
P_FRONT_BRAKE_SHARE = 12
P_MAX_DRIVE_TORQUE = 13
P_MAX_BRAKE_TORQUE = 14
P_MU = 15
P_FZ_FRONT = 16  # static load of one front wheel, N
P_FZ_REAR = 17
P_LOAD_TAU = 18
P_SPEED_KP = 19
P_SPEED_KI = 20
P_MAX_ACCEL = 21
P_MAX_DECEL = 22
P_EQUIVALENT_MASS = 23  # m + 4*I_w/R^2
P_EXT_FY = 24  # external lateral force at the CG (N): crosswind, faults
P_EXT_MZ = 25  # external yaw moment (N m)
P_MU_SCALE_LEFT = 26  # friction multiplier under the left wheels (split-mu)
P_MU_SCALE_RIGHT = 27
P_TIRE = 28  # the front tyres' packed vector, then the rear tyres' (last: its length is the tyre model's)
N_FIXED = P_TIRE

# the tyre seam (pathfollow.models.tyre_model): the functions below call the tyre through these
# globals, bound here to the default tyre model and by model_for to another one
tyre_combined_forces = DEFAULT_TYRE.combined_forces
T_SIGMA_X = DEFAULT_TYRE.relaxation_longitudinal
T_SIGMA_Y = DEFAULT_TYRE.relaxation_lateral
N_TIRE = DEFAULT_TYRE.n_packed
P_TIRE_REAR = P_TIRE + N_TIRE  # the rear tyres' (the front's unless a rear tyre is given)
N_PARAMS = P_TIRE_REAR + N_TIRE

WHEELS = ("fl", "fr", "rl", "rr")
STATE_NAMES = (
    ("x", "y", "yaw", "vx", "vy", "yaw_rate")
    + tuple(f"omega_{w}" for w in WHEELS)
    + tuple(f"slip_ratio_{w}" for w in WHEELS)
    + tuple(f"lateral_slip_{w}" for w in WHEELS)  # tan of the transient slip angle
    + ("ax_filtered", "ay_filtered", "speed_error_integral")
)
S_X, S_Y, S_YAW, S_VX, S_VY, S_R = range(6)
S_OMEGA = 6  # 6..9: fl, fr, rl, rr
S_SLIP_RATIO = 10  # 10..13
S_LATERAL_SLIP = 14  # 14..17
S_AX = 18
S_AY = 19
S_SPEED_INTEGRAL = 20
N_STATES = 21


def pack(vehicle, tire=None, friction: float | None = None, tire_rear=None, *, tyre: TyreModel = DEFAULT_TYRE) -> np.ndarray:
    """Parameter vector; ``tire`` (default Tire A) on all four wheels, or on the front ones when
    ``tire_rear`` is given; both records of ``tyre``, the tyre model the plant is compiled for."""
    tire = TIRE_A if tire is None else tire
    tire_rear = tire if tire_rear is None else tire_rear
    front_packed, rear_packed = tyre.pack(tire), tyre.pack(tire_rear, "tire_rear")
    axle_front, axle_rear = vehicle.static_axle_loads(GRAVITY)
    p = np.zeros(N_FIXED + 2 * tyre.n_packed)
    p[P_MASS] = vehicle.mass
    p[P_YAW_INERTIA] = vehicle.yaw_inertia
    p[P_LF] = vehicle.cg_to_front_axle
    p[P_LR] = vehicle.cg_to_rear_axle
    p[P_TRACK_FRONT] = vehicle.track_front
    p[P_TRACK_REAR] = vehicle.track_rear
    p[P_CG_HEIGHT] = vehicle.cg_height
    p[P_WHEEL_RADIUS] = vehicle.wheel_radius
    p[P_WHEEL_INERTIA] = vehicle.wheel_inertia
    p[P_DRAG] = 0.5 * AIR_DENSITY * vehicle.drag_area
    p[P_ROLLING] = vehicle.rolling_resistance
    p[P_FRONT_DRIVE_SHARE] = vehicle.front_drive_share
    p[P_FRONT_BRAKE_SHARE] = vehicle.front_brake_share
    p[P_MAX_DRIVE_TORQUE] = vehicle.max_drive_torque
    p[P_MAX_BRAKE_TORQUE] = vehicle.max_brake_torque
    p[P_MU] = vehicle.friction if friction is None else friction
    p[P_FZ_FRONT] = 0.5 * axle_front
    p[P_FZ_REAR] = 0.5 * axle_rear
    p[P_LOAD_TAU] = LOAD_FILTER_TIME_CONSTANT
    p[P_SPEED_KP] = SPEED_KP
    p[P_SPEED_KI] = SPEED_KI
    p[P_MAX_ACCEL] = MAX_DRIVE_ACCELERATION
    p[P_MAX_DECEL] = MAX_BRAKE_DECELERATION
    p[P_EQUIVALENT_MASS] = vehicle.mass + 4.0 * vehicle.wheel_inertia / vehicle.wheel_radius**2
    p[P_TIRE:P_TIRE + tyre.n_packed] = front_packed
    p[P_TIRE + tyre.n_packed:] = rear_packed
    p[P_MU_SCALE_LEFT] = 1.0
    p[P_MU_SCALE_RIGHT] = 1.0
    return p


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def smooth_sign(z):
    """tanh(z), short-cut to +-1 where tanh equals it to double precision (|z| > 19)."""
    if z > 19.0:
        return 1.0
    if z < -19.0:
        return -1.0
    return math.tanh(z)


@njit(fastmath=FASTMATH, error_model="numpy")
def derivative_into(t, x, u, p, dx):
    """The right-hand side written into ``dx`` (the integrator's preallocated buffer)."""
    m = p[P_MASS]
    lf = p[P_LF]
    lr = p[P_LR]
    wheelbase = lf + lr
    h = p[P_CG_HEIGHT]
    radius = p[P_WHEEL_RADIUS]
    inertia = p[P_WHEEL_INERTIA]
    mu = p[P_MU]
    yaw = x[S_YAW]
    vx = x[S_VX]
    vy = x[S_VY]
    r = x[S_R]
    delta = u[STEER]
    cos_d = math.cos(delta)
    sin_d = math.sin(delta)

    # --- speed controller ---
    err = u[SPEED_TARGET] - vx
    a_cmd = p[P_SPEED_KP] * err + p[P_SPEED_KI] * x[S_SPEED_INTEGRAL]
    a_lim = min(max(a_cmd, -p[P_MAX_DECEL]), p[P_MAX_ACCEL])
    drag = p[P_DRAG] * vx * abs(vx)
    rolling = p[P_ROLLING] * m * GRAVITY * smooth_sign(vx / (radius * SPIN_SMOOTHING))
    torque = radius * (p[P_EQUIVALENT_MASS] * a_lim + drag + rolling)
    drive = min(max(torque, 0.0), p[P_MAX_DRIVE_TORQUE])
    brake = min(max(-torque, 0.0), p[P_MAX_BRAKE_TORQUE])
    a_applied = ((drive - brake) / radius - drag - rolling) / p[P_EQUIVALENT_MASS]
    # (with a tolerance: rounding alone must not switch the integrator off)
    if (err > 0.0 and a_applied < a_cmd - 1e-9) or (err < 0.0 and a_applied > a_cmd + 1e-9):
        dx[S_SPEED_INTEGRAL] = 0.0  # demand cut off: integrating would only wind up
    else:
        # integrate small errors only: the feed-forward carries the known resistances, the
        # integral is for the rest, and integrating a large transient error would overshoot
        dx[S_SPEED_INTEGRAL] = err / (1.0 + (err / SPEED_INTEGRAL_BAND) ** 2)
    drive_front = 0.5 * drive * p[P_FRONT_DRIVE_SHARE]
    drive_rear = 0.5 * drive * (1.0 - p[P_FRONT_DRIVE_SHARE])
    brake_front = 0.5 * brake * p[P_FRONT_BRAKE_SHARE]
    brake_rear = 0.5 * brake * (1.0 - p[P_FRONT_BRAKE_SHARE])

    # --- wheel loads from the filtered accelerations ---
    ax_f = x[S_AX]
    ay_f = x[S_AY]
    long_transfer = 0.5 * m * ax_f * h / wheelbase  # per wheel, front to rear when accelerating
    lat_front = m * lr / wheelbase * ay_f * h / p[P_TRACK_FRONT]  # per wheel, left to right when ay > 0
    lat_rear = m * lf / wheelbase * ay_f * h / p[P_TRACK_REAR]

    sum_fx = 0.0
    sum_fy = 0.0
    sum_mz = 0.0
    for i in range(4):
        left = i % 2 == 0
        if i < 2:
            xi = lf
            half = 0.5 * p[P_TRACK_FRONT]
            fz = p[P_FZ_FRONT] - long_transfer
            lat = lat_front
            cs = cos_d
            sn = sin_d
            t_drive = drive_front
            t_brake = brake_front
            tp = P_TIRE
        else:
            xi = -lr
            half = 0.5 * p[P_TRACK_REAR]
            fz = p[P_FZ_REAR] + long_transfer
            lat = lat_rear
            cs = 1.0
            sn = 0.0
            t_drive = drive_rear
            t_brake = brake_rear
            tp = P_TIRE_REAR
        if left:
            yi = half
            fz -= lat
        else:
            yi = -half
            fz += lat
        fz = max(fz, 0.0)
        # wheel-centre velocity, body frame then wheel frame
        vcx = vx - r * yi
        vcy = vy + r * xi
        vwx = cs * vcx + sn * vcy
        vwy = -sn * vcx + cs * vcy
        v_relax = math.sqrt(vwx * vwx + SLIP_SPEED_FLOOR * SLIP_SPEED_FLOOR)
        omega = x[S_OMEGA + i]
        slip_ratio = x[S_SLIP_RATIO + i]
        lateral_slip = x[S_LATERAL_SLIP + i]
        dx[S_SLIP_RATIO + i] = (omega * radius - vwx - v_relax * slip_ratio) / p[tp + T_SIGMA_X]
        dx[S_LATERAL_SLIP + i] = (-vwy - v_relax * lateral_slip) / p[tp + T_SIGMA_Y]
        mu_wheel = mu * (p[P_MU_SCALE_LEFT] if left else p[P_MU_SCALE_RIGHT])
        # the Magic Formula takes tan(alpha) as its slip input (Pacejka's MF 5.2/6.1: alpha* = tan(alpha)),
        # which is exactly the transient lateral slip state: no atan needed
        fxw, fyw = tyre_combined_forces(slip_ratio, lateral_slip, fz, mu_wheel, p, tp)  # tp: where this axle's tyre is packed
        # traction control and ABS: fade the torque out as the slip ratio passes the limit
        t_drive *= min(max((SLIP_RATIO_LIMIT + SLIP_RATIO_BAND - slip_ratio) / SLIP_RATIO_BAND, 0.0), 1.0)
        t_brake *= min(max((SLIP_RATIO_LIMIT + SLIP_RATIO_BAND + slip_ratio) / SLIP_RATIO_BAND, 0.0), 1.0)
        resisting = (t_brake + p[P_ROLLING] * fz * radius) * smooth_sign(omega / SPIN_SMOOTHING)
        dx[S_OMEGA + i] = (t_drive - resisting - fxw * radius) / inertia
        fxb = cs * fxw - sn * fyw
        fyb = sn * fxw + cs * fyw
        sum_fx += fxb
        sum_fy += fyb
        sum_mz += xi * fyb - yi * fxb

    ax_body = (sum_fx - drag) / m
    ay_body = (sum_fy + p[P_EXT_FY]) / m
    sum_mz += p[P_EXT_MZ]
    dx[S_X] = vx * math.cos(yaw) - vy * math.sin(yaw)
    dx[S_Y] = vx * math.sin(yaw) + vy * math.cos(yaw)
    dx[S_YAW] = r
    dx[S_VX] = ax_body + vy * r
    dx[S_VY] = ay_body - vx * r
    dx[S_R] = sum_mz / p[P_YAW_INERTIA]
    dx[S_AX] = (ax_body - ax_f) / p[P_LOAD_TAU]
    dx[S_AY] = (ay_body - ay_f) / p[P_LOAD_TAU]


@njit(fastmath=FASTMATH, error_model="numpy")
def derivative(t, x, u, p):
    """Pure right-hand side f(t, x, u, p) -> dx."""
    dx = np.empty(N_STATES)
    derivative_into(t, x, u, p, dx)
    return dx


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def body_outputs(vx, vy, r, dvx, dvy):
    """(beta, ay, ax) of the body from its velocities and their rates (``outputs`` beyond the states; the
    lanes plant's observation computes its rates for a block of cars at once). Inlined: its caller's
    floating-point flags apply."""
    return math.atan2(vy, max(vx, MIN_BETA_SPEED)), dvy + vx * r, dvx - vy * r


@njit(fastmath=FASTMATH, error_model="numpy")
def outputs(t, x, u, p):
    dx = derivative(t, x, u, p)
    vx = x[S_VX]
    vy = x[S_VY]
    r = x[S_R]
    out = np.empty(6)
    out[0] = vx
    out[1] = vy
    out[2] = r
    out[3], out[4], out[5] = body_outputs(vx, vy, r, dx[S_VX], dx[S_VY])
    return out


def initial_state(x: float, y: float, yaw: float, speed: float, p: np.ndarray) -> np.ndarray:
    """Rolling straight at ``speed``: wheels at speed/R, zero slips, static loads."""
    x0 = np.zeros(N_STATES)
    x0[S_X] = x
    x0[S_Y] = y
    x0[S_YAW] = yaw
    x0[S_VX] = speed
    x0[S_OMEGA:S_OMEGA + 4] = speed / p[P_WHEEL_RADIUS]
    return x0


MODEL = VehicleModel(
    name="dual-track",
    description="four-wheel planar plant: combined-slip Magic Formula with load sensitivity, relaxation-length slips, "
    "load transfer, wheel spin, drag, rolling resistance and a PI speed controller (the CarSim stand-in)",
    state_names=STATE_NAMES,
    derivative=derivative,
    derivative_into=derivative_into,
    outputs=outputs,
    pack=pack,
    initial_state=initial_state,
    uses_tire=True,
    tags=ModelTags(speed_equilibrium_exact=False),  # wheels spin up against drag first
    param_index={
        "external_lateral_force": P_EXT_FY,
        "external_yaw_moment": P_EXT_MZ,
        "friction_scale_left": P_MU_SCALE_LEFT,
        "friction_scale_right": P_MU_SCALE_RIGHT,
    },
)

assert len(STATE_NAMES) == N_STATES


@functools.lru_cache(maxsize=None)
def model_for(tyre: TyreModel) -> VehicleModel:
    """This plant compiled for tyre model ``tyre`` (the registered MODEL for the default one)."""
    if tyre is DEFAULT_TYRE:
        return MODEL
    into = compile_for(derivative_into, tyre, tyre_combined_forces=tyre.combined_forces, T_SIGMA_X=tyre.relaxation_longitudinal,
                       T_SIGMA_Y=tyre.relaxation_lateral, P_TIRE_REAR=P_TIRE + tyre.n_packed)
    deriv = compile_for(derivative, tyre, derivative_into=into)
    return dataclasses.replace(MODEL, name=f"{MODEL.name}+{tyre.name}", description=f"{MODEL.description}; {tyre.name} tyres",
                               derivative=deriv, derivative_into=into, outputs=compile_for(outputs, tyre, derivative=deriv),
                               pack=functools.partial(pack, tyre=tyre))
