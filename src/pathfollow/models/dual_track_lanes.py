"""The dual-track right-hand side over a batch of cars: :mod:`pathfollow.models.dual_track`'s arithmetic,
shaped so that the compiler runs several cars in one vector instruction (issue 27).

:func:`derivative_lanes` evaluates ``dual_track.derivative_into`` for blocks of ``LANE_BLOCK`` cars at
once. Layout (structure of arrays, flat): block ``c`` holds each quantity's ``LANE_BLOCK`` values side by
side, row after row, so state ``k`` of car ``j`` of block ``c`` is ``XS[(c*N_STATES + k)*LANE_BLOCK + j]``
(:func:`lane_index`, :func:`to_lanes`). The loops over a block use unsigned indices (numba then adds no
negative-index wraparound, whose selects keep a loop from vectorising) and a trip count the compiler
cannot see (a constant one is unrolled instead); every car runs in a full block, so no car ever takes a
scalar remainder loop. Per block:

1. loop 1a, vectorised: the sines and cosines of the steer and the yaw and the slip stiffnesses'
   exponentials (:func:`pathfollow.models.elementary.sincos_select`, ``exp_select``), the saturated
   smooth signs and the wheel loads; loop 1b redoes with libm what those forms do not reach (a yaw
   beyond 1e5 rad, an exponent beyond 5, NaN, and tanh for wheels slower than 28 rad/s); written to
   the scratch table ``WS``;
2. loop 2, vectorised: everything else, with no branch left (the tyre's zero-load and small-slip
   cases, the speed integrator's cut-off and the Magic Formula's ``atan`` and ``sin`` are computed and
   then selected: ``elementary.atan_select``, ``sin_select``); only floats go into its inlined helpers
   (an array argument leaves reference counting calls, which stop vectorisation).

Values: every expression is ``derivative_into``'s and the Magic Formula's
(:mod:`pathfollow.params.magic_formula` through :mod:`pathfollow.models.tyres`), operand for operand, and
``atan_select``/``sin_select`` are ``elementary.atan``/``elementary.sin`` bit for bit; but this code is
compiled without fast-math (no fused multiply-adds, no reciprocals), where ``derivative_into`` contracts
multiply-adds where its compiler sees fit, and loop 1a's sine, cosine and exponential are within 2 ulp of
libm's. So the result equals ``derivative_into`` to rounding, not bit for bit (about 1e-15 of each row's
scale; ``tests/models/test_dual_track_lanes.py``), and it is the same bits wherever and whenever it is
compiled (in this process or loaded from the disk cache) and whatever the other cars of the block.

Scope: the default tyre model (:mod:`pathfollow.models.tyres`) on both axles, with Magic-Formula shape
factors C <= 3 (the unit curve's sine argument stays within 3 pi/2, where ``sin_select`` is
``elementary.sin``): :func:`lanes_apply` says whether a packed parameter vector qualifies; any other
plant runs car by car.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pathfollow.models import dual_track as D
from pathfollow.models import tyres as T
from pathfollow.models.elementary import EXP_MAX, SINCOS_MAX, atan_select, exp_select, sin_select, sincos_select
from pathfollow.params.magic_formula import TINY_SLIP
from pathfollow.units import GRAVITY

# no fast-math at all: without contraction (or reciprocals) the values cannot depend on how the compiler inlined and
# scheduled the code, which differs between a kernel compiled in this process and one loaded from the disk cache
FASTMATH: set[str] = set()
LANE_BLOCK = 8  # cars per block: one AVX-512 vector of doubles (two AVX2 ones); every car runs in a full block
SIGN_SATURATED = 19.0  # dual_track.smooth_sign is +-1 beyond this
MAX_SHAPE = 3.0  # the unit curve's C*atan(.) within 3 pi/2: sin_select's domain

# scratch rows (WS[flat_index(wo, k, j)]) that loop 1 fills for loop 2
W_COS_STEER = 0
W_SIN_STEER = 1
W_COS_YAW = 2
W_SIN_YAW = 3
W_SIGN_ROLL = 4  # smooth_sign of the body's rolling speed
W_SIGN_SPIN = 5  # 5..8: smooth_sign of each wheel's spin
W_LOAD = 9  # 9..12: each wheel's clipped load
W_EXP = 13  # 13..16: exp(pKx3*dfz) of each wheel's slip stiffness
N_SCRATCH = 17


def lanes_apply(p: np.ndarray) -> bool:
    """Whether the plant packed as ``p`` (dual_track.pack, default tyre) can run in :func:`derivative_lanes`."""
    if p.shape != (D.N_PARAMS,) or D.N_TIRE != T.N_TIRE:
        return False
    shapes = [p[base + k] for base in (D.P_TIRE, D.P_TIRE_REAR) for k in (T.T_LAT_SHAPE, T.T_LON_SHAPE)]
    return all(0.0 < c <= MAX_SHAPE for c in shapes)


@njit(inline="always")
def flat_index(base, row, j):
    """Flat index of row ``row``, lane ``j`` of the block starting at ``base``: unsigned throughout, so that
    numba adds no negative-index wraparound (its selects keep the loop from vectorising)."""
    return np.uint64(base) + np.uint64(row) * np.uint64(LANE_BLOCK) + np.uint64(j)


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _unit_curve(z, shape, curvature):
    # magic_formula.unit_curve with the selecting atan and sin
    return sin_select(shape * atan_select(z - curvature * (z - atan_select(z))))


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _tyre(kappa, alpha, fz, mu, exp_term, fz0, slip_stiffness, cornering_load, cornering_factor, lon_peak, lon_peak_load,
          lat_peak, lat_peak_load, lon_curvature, lon_curvature_load, lat_curvature, lat_curvature_load, shape_x, shape_y):
    """tyres.combined_forces_at without branches, on plain floats; ``exp_term`` = exp(pKx3*dfz) from loop 1."""
    dfz = (fz - fz0) * (1.0 / fz0)
    kx = slip_stiffness * fz * exp_term
    q = fz * (1.0 / fz0) / cornering_load
    ky = cornering_factor * fz0 * 2.0 * q / (1.0 + q * q)
    dx = mu * max(lon_peak + lon_peak_load * dfz, 0.0) * fz
    dy = mu * max(lat_peak + lat_peak_load * dfz, 0.0) * fz
    ex = min(lon_curvature + lon_curvature_load * dfz, 1.0)
    ey = min(lat_curvature + lat_curvature_load * dfz, 1.0)
    fx_lin = kx * kappa
    fy_lin = ky * alpha
    sx = fx_lin / dx
    sy = fy_lin / dy
    s = math.sqrt(sx * sx + sy * sy)
    inv_s = 1.0 / s
    fx = _unit_curve(s / shape_x, shape_x, ex)
    fy = _unit_curve(s / shape_y, shape_y, ey)
    fx_curve = dx * fx * sx * inv_s
    fy_curve = dy * fy * sy * inv_s
    linear = s < TINY_SLIP
    fx_out = fx_lin if linear else fx_curve
    fy_out = fy_lin if linear else fy_curve
    unloaded = (fz <= 0.0) | (dx <= 0.0) | (dy <= 0.0)
    return (0.0 if unloaded else fx_out), (0.0 if unloaded else fy_out)


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _sign_fast(z):
    # smooth_sign where it is +-1 (|z| > 19); 0 marks the lanes loop 1b computes with libm's tanh
    return 1.0 if z > SIGN_SATURATED else (-1.0 if z < -SIGN_SATURATED else 0.0)


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _load(i, fz_static, long_transfer, lat, fz0, load_exponent):
    # wheel i's clipped load and exp(pKx3*dfz), derivative_into's and the tyre's expressions
    fz = fz_static - long_transfer if i < 2 else fz_static + long_transfer
    fz = fz - lat if i % 2 == 0 else fz + lat
    fz = max(fz, 0.0)
    return fz, exp_select(load_exponent * ((fz - fz0) * (1.0 / fz0)))


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _leaves(c, lanes, XS, STEER, PS, WS):
    """Loop 1 over block ``c``: the sines, cosines, exponentials and smooth signs, and the wheel loads
    (derivative_into's expressions). 1a vectorises (elementary.sincos_select, exp_select, the saturated
    smooth signs); 1b redoes with libm the few values outside their domains (a yaw beyond 1e5 rad, an
    exponent beyond 5, a smooth sign below saturation: wheels turning slower than 28 rad/s)."""
    xo = flat_index(0, c * D.N_STATES, 0)
    po = flat_index(0, c * D.N_PARAMS, 0)
    wo = flat_index(0, c * N_SCRATCH, 0)
    # lanes == LANE_BLOCK, opaque to the compiler (a constant trip count is unrolled, not vectorised)
    for j in range(np.uint64(lanes)):
        WS[flat_index(wo, W_SIN_STEER, j)], WS[flat_index(wo, W_COS_STEER, j)] = sincos_select(STEER[flat_index(0, c, j)])
        WS[flat_index(wo, W_SIN_YAW, j)], WS[flat_index(wo, W_COS_YAW, j)] = sincos_select(XS[flat_index(xo, D.S_YAW, j)])
        m = PS[flat_index(po, D.P_MASS, j)]
        lf = PS[flat_index(po, D.P_LF, j)]
        lr = PS[flat_index(po, D.P_LR, j)]
        wheelbase = lf + lr
        h = PS[flat_index(po, D.P_CG_HEIGHT, j)]
        radius = PS[flat_index(po, D.P_WHEEL_RADIUS, j)]
        WS[flat_index(wo, W_SIGN_ROLL, j)] = _sign_fast(XS[flat_index(xo, D.S_VX, j)] / (radius * D.SPIN_SMOOTHING))
        ax_f = XS[flat_index(xo, D.S_AX, j)]
        ay_f = XS[flat_index(xo, D.S_AY, j)]
        long_transfer = 0.5 * m * ax_f * h / wheelbase
        lat_front = m * lr / wheelbase * ay_f * h / PS[flat_index(po, D.P_TRACK_FRONT, j)]
        lat_rear = m * lf / wheelbase * ay_f * h / PS[flat_index(po, D.P_TRACK_REAR, j)]
        fz_front = PS[flat_index(po, D.P_FZ_FRONT, j)]
        fz_rear = PS[flat_index(po, D.P_FZ_REAR, j)]
        fz, exp_term = _load(0, fz_front, long_transfer, lat_front, PS[flat_index(po, D.P_TIRE + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_SLIP_STIFFNESS_LOAD, j)])
        WS[flat_index(wo, W_LOAD + 0, j)] = fz
        WS[flat_index(wo, W_EXP + 0, j)] = exp_term
        WS[flat_index(wo, W_SIGN_SPIN + 0, j)] = _sign_fast(XS[flat_index(xo, D.S_OMEGA + 0, j)] / D.SPIN_SMOOTHING)
        fz, exp_term = _load(1, fz_front, long_transfer, lat_front, PS[flat_index(po, D.P_TIRE + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_SLIP_STIFFNESS_LOAD, j)])
        WS[flat_index(wo, W_LOAD + 1, j)] = fz
        WS[flat_index(wo, W_EXP + 1, j)] = exp_term
        WS[flat_index(wo, W_SIGN_SPIN + 1, j)] = _sign_fast(XS[flat_index(xo, D.S_OMEGA + 1, j)] / D.SPIN_SMOOTHING)
        fz, exp_term = _load(2, fz_rear, long_transfer, lat_rear, PS[flat_index(po, D.P_TIRE_REAR + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_SLIP_STIFFNESS_LOAD, j)])
        WS[flat_index(wo, W_LOAD + 2, j)] = fz
        WS[flat_index(wo, W_EXP + 2, j)] = exp_term
        WS[flat_index(wo, W_SIGN_SPIN + 2, j)] = _sign_fast(XS[flat_index(xo, D.S_OMEGA + 2, j)] / D.SPIN_SMOOTHING)
        fz, exp_term = _load(3, fz_rear, long_transfer, lat_rear, PS[flat_index(po, D.P_TIRE_REAR + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_SLIP_STIFFNESS_LOAD, j)])
        WS[flat_index(wo, W_LOAD + 3, j)] = fz
        WS[flat_index(wo, W_EXP + 3, j)] = exp_term
        WS[flat_index(wo, W_SIGN_SPIN + 3, j)] = _sign_fast(XS[flat_index(xo, D.S_OMEGA + 3, j)] / D.SPIN_SMOOTHING)
    for j in range(np.uint64(lanes)):  # 1b: libm where 1a's forms do not reach
        steer = STEER[flat_index(0, c, j)]
        if not abs(steer) <= SINCOS_MAX:
            WS[flat_index(wo, W_SIN_STEER, j)], WS[flat_index(wo, W_COS_STEER, j)] = math.sin(steer), math.cos(steer)
        yaw = XS[flat_index(xo, D.S_YAW, j)]
        if not abs(yaw) <= SINCOS_MAX:
            WS[flat_index(wo, W_SIN_YAW, j)], WS[flat_index(wo, W_COS_YAW, j)] = math.sin(yaw), math.cos(yaw)
        if WS[flat_index(wo, W_SIGN_ROLL, j)] == 0.0:
            WS[flat_index(wo, W_SIGN_ROLL, j)] = D.smooth_sign(XS[flat_index(xo, D.S_VX, j)] / (PS[flat_index(po, D.P_WHEEL_RADIUS, j)] * D.SPIN_SMOOTHING))
        for i in range(4):
            if WS[flat_index(wo, W_SIGN_SPIN + i, j)] == 0.0:
                WS[flat_index(wo, W_SIGN_SPIN + i, j)] = D.smooth_sign(XS[flat_index(xo, D.S_OMEGA + i, j)] / D.SPIN_SMOOTHING)
            tp = D.P_TIRE if i < 2 else D.P_TIRE_REAR
            fz0 = PS[flat_index(po, tp + T.T_NOMINAL_LOAD, j)]
            exponent = PS[flat_index(po, tp + T.T_SLIP_STIFFNESS_LOAD, j)] * ((WS[flat_index(wo, W_LOAD + i, j)] - fz0) * (1.0 / fz0))
            if not abs(exponent) <= EXP_MAX:
                WS[flat_index(wo, W_EXP + i, j)] = math.exp(exponent)


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _wheel(front, left, vx, vy, r, mu, radius, inertia, xi, half, cs, sn, t_drive, t_brake, rolling_coefficient, fz, omega, slip_ratio,
           lateral_slip, sigma_x, sigma_y, mu_scale, sign_spin, exp_term, tyre):
    """One wheel of derivative_into's wheel loop, on plain floats (an array argument would leave reference
    counting calls in the loop, which then does not vectorise): (d slip_ratio, d lateral_slip, d omega,
    and the body-frame Fx, Fy, Mz contributions). ``tyre``: the axle's 14 Magic-Formula numbers, in
    :func:`_tyre`'s order after ``exp_term``."""
    yi = half if left else -half
    vcx = vx - r * yi
    vcy = vy + r * xi
    vwx = cs * vcx + sn * vcy
    vwy = -sn * vcx + cs * vcy
    v_relax = math.sqrt(vwx * vwx + D.SLIP_SPEED_FLOOR * D.SLIP_SPEED_FLOOR)
    d_slip_ratio = (omega * radius - vwx - v_relax * slip_ratio) / sigma_x
    d_lateral_slip = (-vwy - v_relax * lateral_slip) / sigma_y
    mu_wheel = mu * mu_scale
    fxw, fyw = _tyre(slip_ratio, lateral_slip, fz, mu_wheel, exp_term, tyre[0], tyre[1], tyre[2], tyre[3], tyre[4], tyre[5], tyre[6],
                     tyre[7], tyre[8], tyre[9], tyre[10], tyre[11], tyre[12], tyre[13])
    t_drive *= min(max((D.SLIP_RATIO_LIMIT + D.SLIP_RATIO_BAND - slip_ratio) / D.SLIP_RATIO_BAND, 0.0), 1.0)
    t_brake *= min(max((D.SLIP_RATIO_LIMIT + D.SLIP_RATIO_BAND + slip_ratio) / D.SLIP_RATIO_BAND, 0.0), 1.0)
    resisting = (t_brake + rolling_coefficient * fz * radius) * sign_spin
    d_omega = (t_drive - resisting - fxw * radius) / inertia
    fxb = cs * fxw - sn * fyw
    fyb = sn * fxw + cs * fyw
    return d_slip_ratio, d_lateral_slip, d_omega, fxb, fyb, xi * fyb - yi * fxb


@njit(fastmath=FASTMATH, error_model="numpy", inline="always")
def _body(c, lanes, XS, SPEED, PS, WS, DX):
    """Loop 2 over block ``c``: the rest of derivative_into, branch-free (vectorises)."""
    xo = flat_index(0, c * D.N_STATES, 0)
    po = flat_index(0, c * D.N_PARAMS, 0)
    wo = flat_index(0, c * N_SCRATCH, 0)
    # lanes == LANE_BLOCK, opaque to the compiler (a constant trip count is unrolled, not vectorised)
    for j in range(np.uint64(lanes)):
        m = PS[flat_index(po, D.P_MASS, j)]
        lf = PS[flat_index(po, D.P_LF, j)]
        lr = PS[flat_index(po, D.P_LR, j)]
        radius = PS[flat_index(po, D.P_WHEEL_RADIUS, j)]
        inertia = PS[flat_index(po, D.P_WHEEL_INERTIA, j)]
        mu = PS[flat_index(po, D.P_MU, j)]
        vx = XS[flat_index(xo, D.S_VX, j)]
        vy = XS[flat_index(xo, D.S_VY, j)]
        r = XS[flat_index(xo, D.S_R, j)]
        cos_d = WS[flat_index(wo, W_COS_STEER, j)]
        sin_d = WS[flat_index(wo, W_SIN_STEER, j)]
        # --- speed controller ---
        err = SPEED[flat_index(0, c, j)] - vx
        a_cmd = PS[flat_index(po, D.P_SPEED_KP, j)] * err + PS[flat_index(po, D.P_SPEED_KI, j)] * XS[flat_index(xo, D.S_SPEED_INTEGRAL, j)]
        a_lim = min(max(a_cmd, -PS[flat_index(po, D.P_MAX_DECEL, j)]), PS[flat_index(po, D.P_MAX_ACCEL, j)])
        drag = PS[flat_index(po, D.P_DRAG, j)] * vx * abs(vx)
        rolling = PS[flat_index(po, D.P_ROLLING, j)] * m * GRAVITY * WS[flat_index(wo, W_SIGN_ROLL, j)]
        torque = radius * (PS[flat_index(po, D.P_EQUIVALENT_MASS, j)] * a_lim + drag + rolling)
        drive = min(max(torque, 0.0), PS[flat_index(po, D.P_MAX_DRIVE_TORQUE, j)])
        brake = min(max(-torque, 0.0), PS[flat_index(po, D.P_MAX_BRAKE_TORQUE, j)])
        a_applied = ((drive - brake) / radius - drag - rolling) / PS[flat_index(po, D.P_EQUIVALENT_MASS, j)]
        # (& and | where derivative_into has 'and' and 'or': the same truth value, no branch)
        cut = ((err > 0.0) & (a_applied < a_cmd - 1e-9)) | ((err < 0.0) & (a_applied > a_cmd + 1e-9))
        integrand = err / (1.0 + (err / D.SPEED_INTEGRAL_BAND) ** 2)
        DX[flat_index(xo, D.S_SPEED_INTEGRAL, j)] = 0.0 if cut else integrand
        drive_front = 0.5 * drive * PS[flat_index(po, D.P_FRONT_DRIVE_SHARE, j)]
        drive_rear = 0.5 * drive * (1.0 - PS[flat_index(po, D.P_FRONT_DRIVE_SHARE, j)])
        brake_front = 0.5 * brake * PS[flat_index(po, D.P_FRONT_BRAKE_SHARE, j)]
        brake_rear = 0.5 * brake * (1.0 - PS[flat_index(po, D.P_FRONT_BRAKE_SHARE, j)])
        tyre_front = (PS[flat_index(po, D.P_TIRE + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_SLIP_STIFFNESS, j)], PS[flat_index(po, D.P_TIRE + T.T_CORNERING_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_CORNERING_FACTOR, j)], PS[flat_index(po, D.P_TIRE + T.T_LON_PEAK, j)], PS[flat_index(po, D.P_TIRE + T.T_LON_PEAK_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_LAT_PEAK, j)], PS[flat_index(po, D.P_TIRE + T.T_LAT_PEAK_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_LON_CURVATURE, j)], PS[flat_index(po, D.P_TIRE + T.T_LON_CURVATURE_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_LAT_CURVATURE, j)], PS[flat_index(po, D.P_TIRE + T.T_LAT_CURVATURE_LOAD, j)], PS[flat_index(po, D.P_TIRE + T.T_LON_SHAPE, j)], PS[flat_index(po, D.P_TIRE + T.T_LAT_SHAPE, j)])
        tyre_rear = (PS[flat_index(po, D.P_TIRE_REAR + T.T_NOMINAL_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_SLIP_STIFFNESS, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_CORNERING_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_CORNERING_FACTOR, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LON_PEAK, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LON_PEAK_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LAT_PEAK, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LAT_PEAK_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LON_CURVATURE, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LON_CURVATURE_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LAT_CURVATURE, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LAT_CURVATURE_LOAD, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LON_SHAPE, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_LAT_SHAPE, j)])
        half_front = 0.5 * PS[flat_index(po, D.P_TRACK_FRONT, j)]
        half_rear = 0.5 * PS[flat_index(po, D.P_TRACK_REAR, j)]
        rolling_coefficient = PS[flat_index(po, D.P_ROLLING, j)]
        dk0, dq0, dw0, fx0, fy0, mz0 = _wheel(True, True, vx, vy, r, mu, radius, inertia,
                                                   lf, half_front, cos_d, sin_d, drive_front, brake_front, rolling_coefficient, WS[flat_index(wo, W_LOAD + 0, j)],
                                                   XS[flat_index(xo, D.S_OMEGA + 0, j)], XS[flat_index(xo, D.S_SLIP_RATIO + 0, j)], XS[flat_index(xo, D.S_LATERAL_SLIP + 0, j)], PS[flat_index(po, D.P_TIRE + T.T_RELAXATION_LONGITUDINAL, j)], PS[flat_index(po, D.P_TIRE + T.T_RELAXATION_LATERAL, j)], PS[flat_index(po, D.P_MU_SCALE_LEFT, j)], WS[flat_index(wo, W_SIGN_SPIN + 0, j)], WS[flat_index(wo, W_EXP + 0, j)], tyre_front)
        DX[flat_index(xo, D.S_SLIP_RATIO + 0, j)] = dk0
        DX[flat_index(xo, D.S_LATERAL_SLIP + 0, j)] = dq0
        DX[flat_index(xo, D.S_OMEGA + 0, j)] = dw0
        dk1, dq1, dw1, fx1, fy1, mz1 = _wheel(True, False, vx, vy, r, mu, radius, inertia,
                                                   lf, half_front, cos_d, sin_d, drive_front, brake_front, rolling_coefficient, WS[flat_index(wo, W_LOAD + 1, j)],
                                                   XS[flat_index(xo, D.S_OMEGA + 1, j)], XS[flat_index(xo, D.S_SLIP_RATIO + 1, j)], XS[flat_index(xo, D.S_LATERAL_SLIP + 1, j)], PS[flat_index(po, D.P_TIRE + T.T_RELAXATION_LONGITUDINAL, j)], PS[flat_index(po, D.P_TIRE + T.T_RELAXATION_LATERAL, j)], PS[flat_index(po, D.P_MU_SCALE_RIGHT, j)], WS[flat_index(wo, W_SIGN_SPIN + 1, j)], WS[flat_index(wo, W_EXP + 1, j)], tyre_front)
        DX[flat_index(xo, D.S_SLIP_RATIO + 1, j)] = dk1
        DX[flat_index(xo, D.S_LATERAL_SLIP + 1, j)] = dq1
        DX[flat_index(xo, D.S_OMEGA + 1, j)] = dw1
        dk2, dq2, dw2, fx2, fy2, mz2 = _wheel(False, True, vx, vy, r, mu, radius, inertia,
                                                   -lr, half_rear, 1.0, 0.0, drive_rear, brake_rear, rolling_coefficient, WS[flat_index(wo, W_LOAD + 2, j)],
                                                   XS[flat_index(xo, D.S_OMEGA + 2, j)], XS[flat_index(xo, D.S_SLIP_RATIO + 2, j)], XS[flat_index(xo, D.S_LATERAL_SLIP + 2, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_RELAXATION_LONGITUDINAL, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_RELAXATION_LATERAL, j)], PS[flat_index(po, D.P_MU_SCALE_LEFT, j)], WS[flat_index(wo, W_SIGN_SPIN + 2, j)], WS[flat_index(wo, W_EXP + 2, j)], tyre_rear)
        DX[flat_index(xo, D.S_SLIP_RATIO + 2, j)] = dk2
        DX[flat_index(xo, D.S_LATERAL_SLIP + 2, j)] = dq2
        DX[flat_index(xo, D.S_OMEGA + 2, j)] = dw2
        dk3, dq3, dw3, fx3, fy3, mz3 = _wheel(False, False, vx, vy, r, mu, radius, inertia,
                                                   -lr, half_rear, 1.0, 0.0, drive_rear, brake_rear, rolling_coefficient, WS[flat_index(wo, W_LOAD + 3, j)],
                                                   XS[flat_index(xo, D.S_OMEGA + 3, j)], XS[flat_index(xo, D.S_SLIP_RATIO + 3, j)], XS[flat_index(xo, D.S_LATERAL_SLIP + 3, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_RELAXATION_LONGITUDINAL, j)], PS[flat_index(po, D.P_TIRE_REAR + T.T_RELAXATION_LATERAL, j)], PS[flat_index(po, D.P_MU_SCALE_RIGHT, j)], WS[flat_index(wo, W_SIGN_SPIN + 3, j)], WS[flat_index(wo, W_EXP + 3, j)], tyre_rear)
        DX[flat_index(xo, D.S_SLIP_RATIO + 3, j)] = dk3
        DX[flat_index(xo, D.S_LATERAL_SLIP + 3, j)] = dq3
        DX[flat_index(xo, D.S_OMEGA + 3, j)] = dw3
        sum_fx = 0.0
        sum_fy = 0.0
        sum_mz = 0.0
        sum_fx += fx0
        sum_fy += fy0
        sum_mz += mz0
        sum_fx += fx1
        sum_fy += fy1
        sum_mz += mz1
        sum_fx += fx2
        sum_fy += fy2
        sum_mz += mz2
        sum_fx += fx3
        sum_fy += fy3
        sum_mz += mz3
        ax_body = (sum_fx - drag) / m
        ay_body = (sum_fy + PS[flat_index(po, D.P_EXT_FY, j)]) / m
        sum_mz += PS[flat_index(po, D.P_EXT_MZ, j)]
        cos_yaw = WS[flat_index(wo, W_COS_YAW, j)]
        sin_yaw = WS[flat_index(wo, W_SIN_YAW, j)]
        DX[flat_index(xo, D.S_X, j)] = vx * cos_yaw - vy * sin_yaw
        DX[flat_index(xo, D.S_Y, j)] = vx * sin_yaw + vy * cos_yaw
        DX[flat_index(xo, D.S_YAW, j)] = r
        DX[flat_index(xo, D.S_VX, j)] = ax_body + vy * r
        DX[flat_index(xo, D.S_VY, j)] = ay_body - vx * r
        DX[flat_index(xo, D.S_R, j)] = sum_mz / PS[flat_index(po, D.P_YAW_INERTIA, j)]
        DX[flat_index(xo, D.S_AX, j)] = (ax_body - XS[flat_index(xo, D.S_AX, j)]) / PS[flat_index(po, D.P_LOAD_TAU, j)]
        DX[flat_index(xo, D.S_AY, j)] = (ay_body - XS[flat_index(xo, D.S_AY, j)]) / PS[flat_index(po, D.P_LOAD_TAU, j)]


@njit(fastmath=FASTMATH, error_model="numpy")
def derivative_lanes(n_blocks, lanes, XS, STEER, SPEED, PS, DX, WS):
    """``dual_track.derivative_into`` of ``n_blocks * LANE_BLOCK`` cars, block by block (:func:`lane_index`
    gives where a quantity of a car sits); ``WS`` (N_SCRATCH rows per block) is scratch."""
    for c in range(n_blocks):
        _leaves(c, lanes, XS, STEER, PS, WS)
        _body(c, lanes, XS, SPEED, PS, WS, DX)


def lane_index(car: int, row: int, n_rows: int) -> int:
    """Where row ``row`` (a state, parameter or scratch index) of car ``car`` sits in a flat lane array
    of ``n_rows`` rows per block."""
    block, j = divmod(car, LANE_BLOCK)
    return (block * n_rows + row) * LANE_BLOCK + j


def to_lanes(rows: np.ndarray) -> np.ndarray:
    """A (cars, n_rows) array as the flat lane layout, the cars padded to whole blocks with copies of car 0."""
    cars, n_rows = rows.shape
    n_blocks = -(-cars // LANE_BLOCK)
    padded = np.empty((n_blocks * LANE_BLOCK, n_rows))
    padded[:cars] = rows
    padded[cars:] = rows[0]
    return np.ascontiguousarray(padded.reshape(n_blocks, LANE_BLOCK, n_rows).transpose(0, 2, 1)).ravel()


def from_lanes(flat: np.ndarray, cars: int, n_rows: int) -> np.ndarray:
    """:func:`to_lanes` undone: the (cars, n_rows) array."""
    n_blocks = flat.size // (n_rows * LANE_BLOCK)
    return flat.reshape(n_blocks, n_rows, LANE_BLOCK).transpose(0, 2, 1).reshape(n_blocks * LANE_BLOCK, n_rows)[:cars].copy()
