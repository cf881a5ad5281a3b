"""The vectorised dual-track right-hand side (models/dual_track_lanes.py) and its branch-free atan and sin.

``derivative_lanes`` is compiled without fast-math and ``dual_track.derivative_into`` with contraction, so
the two agree to rounding (held here to a tolerance relative to each derivative row's scale), NaN where the
scalar gives NaN; a car's result does not depend on its lane or its neighbours, bit for bit; the
selecting ``atan_select``/``sin_select`` equal ``elementary.atan``/``elementary.sin`` bit for bit.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from pathfollow.models import dual_track as D
from pathfollow.models import dual_track_lanes as DL
from pathfollow.models import elementary
from pathfollow.models import tyres as T
from pathfollow.params.magic_formula import TINY_SLIP
from pathfollow.params.tyres import TIRE_A, TIRE_B
from pathfollow.params.vehicle import C_CLASS
from tests.models.test_elementary import elementwise

B = DL.LANE_BLOCK
# |lanes - scalar| <= REL * (max |row| over the cars) + ABS, per derivative row (observed: <= 1e-15 relative)
REL = 1e-12
ABS = 1e-300


# --- atan_select, sin_select -------------------------------------------------------------------------


_atan = elementwise(elementary.atan)
_atan_select = elementwise(elementary.atan_select)
_sin = elementwise(elementary.sin)
_sin_select = elementwise(elementary.sin_select)


def _assert_bits_equal(xs, got, ref):
    nan = np.isnan(ref)
    assert np.array_equal(np.isnan(got), nan), xs[np.isnan(got) != nan][:5]
    bad = np.flatnonzero(got.view(np.int64) != ref.view(np.int64)) if not nan.any() else np.flatnonzero(
        (got.view(np.int64) != ref.view(np.int64)) & ~nan)
    assert bad.size == 0, [(float(xs[i]), float(got[i]), float(ref[i])) for i in bad[:5]]


def _around(points, n=64):
    """Each point and its ``n`` floating-point neighbours on either side."""
    out = []
    for x in points:
        lo = hi = float(x)
        out.append(lo)
        for _ in range(n):
            lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
            out += [lo, hi]
    return np.array(out)


def test_atan_select_equals_atan_bit_for_bit():
    breaks = [0.66, elementary._T3P8, math.tan(3 * math.pi / 8), math.tan(math.pi / 8), 1.0, 0.0]
    xs = np.concatenate([
        np.linspace(-30.0, 30.0, 600_001),
        np.geomspace(1e-320, 1e308, 100_001), -np.geomspace(1e-320, 1e308, 100_001),  # tiny (subnormal) to huge
        _around(breaks), -_around(breaks),
        np.array([0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, np.finfo(float).max, -np.finfo(float).max, 5e-324, -5e-324]),
    ])
    got, ref = _atan_select(xs), _atan(xs)
    _assert_bits_equal(xs, got, ref)
    assert got[-8] == math.pi / 2 and got[-7] == -math.pi / 2 and np.isnan(got[-6])


def test_sin_select_equals_sin_bit_for_bit_on_its_domain():
    edge = 1.5 * math.pi
    breaks = [0.0, 0.5 * math.pi, math.pi, edge]
    xs = np.concatenate([
        np.linspace(-edge, edge, 600_001),
        np.geomspace(1e-320, edge, 50_001), -np.geomspace(1e-320, edge, 50_001),
        _around(breaks[:-1]), -_around(breaks[:-1]),
        np.array([edge, -edge, math.nextafter(edge, 0.0), math.nextafter(-edge, 0.0), 0.0, -0.0, np.nan, 5e-324]),
    ])
    xs = xs[~(np.abs(xs) > edge)]  # (the neighbours above 3 pi/2 are math.sin's in sin: outside sin_select's domain)
    assert np.isnan(xs).any() and np.max(np.abs(xs[~np.isnan(xs)])) == edge
    _assert_bits_equal(xs, _sin_select(xs), _sin(xs))


# --- derivative_lanes against derivative_into ------------------------------------------------------


def _lanes_derivative(XS, STEER, SPEED, PS):
    """derivative_lanes of (cars, rows) arrays, padded to whole blocks, as (cars, N_STATES)."""
    cars = XS.shape[0]
    n_blocks = -(-cars // B)
    pad = lambda v: np.concatenate([v, np.full(n_blocks * B - cars, v[0])])
    DX = np.full(n_blocks * B * D.N_STATES, 12345.0)
    WS = np.zeros(n_blocks * B * DL.N_SCRATCH)
    DL.derivative_lanes(n_blocks, B, DL.to_lanes(XS), pad(STEER), pad(SPEED), DL.to_lanes(PS), DX, WS)
    return DL.from_lanes(DX, cars, D.N_STATES)


def _scalar_derivative(XS, STEER, SPEED, PS):
    out = np.empty_like(XS)
    u = np.empty(2)
    for i in range(XS.shape[0]):
        u[0], u[1] = STEER[i], SPEED[i]
        D.derivative_into(0.0, XS[i], u, PS[i], out[i])
    return out


def _random_cars(rng, n):
    """``n`` cars spread over the plant's range: Tire A/B, friction, split-mu, external loads, slips, loads, speeds."""
    packs = [D.pack(C_CLASS, TIRE_A), D.pack(C_CLASS, TIRE_B), D.pack(C_CLASS, TIRE_A, tire_rear=TIRE_B)]
    PS = np.array([packs[k] for k in rng.integers(0, len(packs), n)])
    PS[:, D.P_MU] = rng.uniform(0.2, 1.2, n)
    PS[:, D.P_MU_SCALE_LEFT] = np.where(rng.random(n) < 0.3, rng.uniform(0.3, 1.0, n), 1.0)
    PS[:, D.P_MU_SCALE_RIGHT] = np.where(rng.random(n) < 0.3, rng.uniform(0.3, 1.0, n), 1.0)
    PS[:, D.P_EXT_FY] = np.where(rng.random(n) < 0.3, rng.normal(0.0, 2000.0, n), 0.0)
    PS[:, D.P_EXT_MZ] = np.where(rng.random(n) < 0.3, rng.normal(0.0, 2000.0, n), 0.0)
    XS = np.zeros((n, D.N_STATES))
    XS[:, D.S_X] = rng.normal(0.0, 100.0, n)
    XS[:, D.S_Y] = rng.normal(0.0, 100.0, n)
    XS[:, D.S_YAW] = rng.uniform(-7.0, 7.0, n)
    XS[:, D.S_VX] = rng.uniform(-2.0, 45.0, n)
    XS[:, D.S_VY] = rng.normal(0.0, 1.5, n)
    XS[:, D.S_R] = rng.normal(0.0, 0.5, n)
    XS[:, D.S_OMEGA:D.S_OMEGA + 4] = XS[:, D.S_VX, None] / C_CLASS.wheel_radius * (1.0 + rng.normal(0.0, 0.1, (n, 4)))
    XS[:, D.S_SLIP_RATIO:D.S_SLIP_RATIO + 4] = rng.normal(0.0, 0.12, (n, 4))  # past the traction-control/ABS limit too
    XS[:, D.S_LATERAL_SLIP:D.S_LATERAL_SLIP + 4] = rng.normal(0.0, 0.15, (n, 4))
    XS[:, D.S_AX] = rng.normal(0.0, 3.0, n)
    XS[:, D.S_AY] = rng.normal(0.0, 4.0, n)
    XS[:, D.S_SPEED_INTEGRAL] = rng.normal(0.0, 2.0, n)
    STEER = rng.uniform(-0.6, 0.6, n)
    SPEED = np.clip(XS[:, D.S_VX] + rng.normal(0.0, 5.0, n), 0.0, None)
    return XS, STEER, SPEED, PS


def _special_cars(rng):
    """Standstill, unloaded wheels, torque saturation, tiny slips, each a few times; (XS, STEER, SPEED, PS, kinds)."""
    XS, STEER, SPEED, PS = _random_cars(rng, 8 * 6)
    kinds = []
    for i in range(XS.shape[0]):
        kind = ("standstill", "unloaded", "drive-saturated", "brake-saturated", "tiny-slip", "just-above-tiny")[i // 8]
        kinds.append(kind)
        if kind == "standstill":  # everything zero but the parameters
            XS[i] = 0.0
            STEER[i] = SPEED[i] = 0.0
            PS[i, [D.P_EXT_FY, D.P_EXT_MZ]] = 0.0
        elif kind == "unloaded":  # ay or ax so large that wheels lift (load clipped to 0)
            XS[i, D.S_AY] = rng.choice([-1.0, 1.0]) * rng.uniform(15.0, 60.0)
            XS[i, D.S_AX] = rng.choice([0.0, 40.0, -40.0])
        elif kind == "drive-saturated":  # a speed error of 5 m/s or more: the torque beyond a small drive limit
            PS[i, D.P_MAX_DRIVE_TORQUE] = rng.uniform(50.0, 400.0)
            XS[i, D.S_VX] = rng.uniform(0.0, 30.0)
            SPEED[i] = XS[i, D.S_VX] + rng.uniform(5.0, 20.0)
            XS[i, D.S_SLIP_RATIO:D.S_SLIP_RATIO + 4] = rng.normal(0.0, 0.02, 4)
            XS[i, D.S_SPEED_INTEGRAL] = 0.0
        elif kind == "brake-saturated":
            PS[i, D.P_MAX_BRAKE_TORQUE] = rng.uniform(50.0, 400.0)
            XS[i, D.S_VX] = rng.uniform(5.0, 15.0)
            SPEED[i] = max(XS[i, D.S_VX] - rng.uniform(5.0, 20.0), 0.0)
            XS[i, D.S_SLIP_RATIO:D.S_SLIP_RATIO + 4] = rng.normal(0.0, 0.02, 4)
            XS[i, D.S_SPEED_INTEGRAL] = 0.0
        else:  # combined slip s = |(Kx kappa/Dx, Ky alpha/Dy)| <= ~200 |slip| here: below TINY_SLIP, or just above it
            scale = 1e-16 if kind == "tiny-slip" else 1e-11
            for base in (D.S_SLIP_RATIO, D.S_LATERAL_SLIP):
                XS[i, base:base + 4] = rng.choice([-1.0, 1.0], 4) * rng.uniform(1.0, 3.0, 4) * scale
            XS[i, D.S_AX] = XS[i, D.S_AY] = 0.0
    return XS, STEER, SPEED, PS, kinds


def _loads(x, p):
    """The four clipped wheel loads of derivative_into (Python arithmetic)."""
    m, lf, lr, h = p[D.P_MASS], p[D.P_LF], p[D.P_LR], p[D.P_CG_HEIGHT]
    wheelbase = lf + lr
    lon = 0.5 * m * x[D.S_AX] * h / wheelbase
    lat_f = m * lr / wheelbase * x[D.S_AY] * h / p[D.P_TRACK_FRONT]
    lat_r = m * lf / wheelbase * x[D.S_AY] * h / p[D.P_TRACK_REAR]
    return [max(p[D.P_FZ_FRONT] - lon - lat_f, 0.0), max(p[D.P_FZ_FRONT] - lon + lat_f, 0.0),
            max(p[D.P_FZ_REAR] + lon - lat_r, 0.0), max(p[D.P_FZ_REAR] + lon + lat_r, 0.0)]


def _assert_close_rows(got, ref, what=""):
    """Each derivative row (state) within REL of its scale over the cars; NaN exactly where the scalar's is."""
    nan = np.isnan(ref)
    assert np.array_equal(np.isnan(got), nan), f"{what}: NaN at {np.argwhere(np.isnan(got) != nan)[:5].tolist()}"
    assert np.array_equal(np.isinf(got), np.isinf(ref)), what
    finite = np.isfinite(ref)
    scale = np.max(np.where(finite, np.abs(ref), 0.0), axis=0)
    err = np.where(finite, np.abs(got - ref), 0.0)
    worst = np.max(err - (REL * scale + ABS), axis=0)
    assert np.all(worst <= 0.0), f"{what}: rows {np.flatnonzero(worst > 0.0).tolist()} off by {np.max(err / np.maximum(scale, 1e-300), axis=0)}"


@functools.cache
def _random_case():
    rng = np.random.default_rng(27)
    return _random_cars(rng, 4000)


def test_derivative_lanes_matches_derivative_into_on_random_states():
    XS, STEER, SPEED, PS = _random_case()
    ref = _scalar_derivative(XS, STEER, SPEED, PS)
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    assert np.all(np.isfinite(ref))
    _assert_close_rows(got, ref, "random")
    assert np.mean(got == ref) > 0.3  # (most entries are in fact equal: the tolerance covers contraction only)
    # the cases the random states cover: anti-windup cut and free integral, traction control / ABS fading
    assert np.any(ref[:, D.S_SPEED_INTEGRAL] == 0.0) and np.any(ref[:, D.S_SPEED_INTEGRAL] != 0.0)
    assert np.any(np.abs(XS[:, D.S_SLIP_RATIO:D.S_SLIP_RATIO + 4]) > D.SLIP_RATIO_LIMIT + D.SLIP_RATIO_BAND)


def test_derivative_lanes_matches_derivative_into_at_the_edges():
    XS, STEER, SPEED, PS, kinds = _special_cars(np.random.default_rng(5))
    kinds = np.array(kinds)
    ref = _scalar_derivative(XS, STEER, SPEED, PS)
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    for kind in dict.fromkeys(kinds):
        rows = kinds == kind
        _assert_close_rows(got[rows], ref[rows], kind)
    # the edges are the ones meant: zero loads, saturated torques (the integral cut off), s below TINY_SLIP
    assert np.all(got[kinds == "standstill"][:, [D.S_X, D.S_Y, D.S_YAW, D.S_VX, D.S_VY, D.S_R, D.S_SPEED_INTEGRAL]] == 0.0)
    assert all(min(_loads(x, p)) == 0.0 for x, p in zip(XS[kinds == "unloaded"], PS[kinds == "unloaded"]))
    for kind in ("drive-saturated", "brake-saturated"):
        assert np.all(got[kinds == kind][:, D.S_SPEED_INTEGRAL] == 0.0), kind
    for kind in ("tiny-slip", "just-above-tiny"):
        for x, p in zip(XS[kinds == kind], PS[kinds == kind]):
            for i, fz in enumerate(_loads(x, p)):
                tp = p[D.P_TIRE:D.P_TIRE + T.N_TIRE] if i < 2 else p[D.P_TIRE_REAR:D.P_TIRE_REAR + T.N_TIRE]
                mu = p[D.P_MU] * p[D.P_MU_SCALE_LEFT if i % 2 == 0 else D.P_MU_SCALE_RIGHT]
                sx = T.slip_stiffness(fz, tp) * x[D.S_SLIP_RATIO + i] / T.longitudinal_peak(fz, mu, tp)
                sy = T.cornering_stiffness(fz, tp) * x[D.S_LATERAL_SLIP + i] / T.lateral_peak(fz, mu, tp)
                s = math.hypot(sx, sy)
                assert (s < TINY_SLIP) == (kind == "tiny-slip"), (kind, s)


def test_derivative_lanes_gives_nan_where_derivative_into_does():
    rng = np.random.default_rng(11)
    XS, STEER, SPEED, PS = _random_cars(rng, 8 * 4)
    where = []
    for i in range(XS.shape[0]):
        k = i % 8
        if k < 6:  # a state NaN: body speed, yaw rate, a wheel's spin, slip ratio, lateral slip, filtered ay
            XS[i, (D.S_VY, D.S_R, D.S_OMEGA + i % 4, D.S_SLIP_RATIO + i % 4, D.S_LATERAL_SLIP + i % 4, D.S_AY)[k]] = np.nan
        elif k == 6:
            STEER[i] = np.nan
        else:
            SPEED[i] = np.nan
        where.append(k)
    ref = _scalar_derivative(XS, STEER, SPEED, PS)
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    assert np.all(np.isnan(ref).any(axis=1)) and not np.all(np.isnan(ref))  # each car has NaN rows, not only NaN
    _assert_close_rows(got, ref, "nan")


# --- independent truths ----------------------------------------------------------------------------


def test_rolling_straight_at_constant_speed():
    """Zero slips, straight, at the target speed: no lateral motion and no yaw, the body slowed by drag only."""
    cars, speeds = [], (0.0, 1.0, 12.5, 20.0, 36.0)
    for speed in speeds:
        for tire in (TIRE_A, TIRE_B):
            p = D.pack(C_CLASS, tire)
            cars.append((D.initial_state(3.0, -2.0, 0.0, speed, p), speed, p))
    XS = np.array([c[0] for c in cars])
    SPEED = np.array([c[1] for c in cars])
    PS = np.array([c[2] for c in cars])
    got = _lanes_derivative(XS, np.zeros(len(cars)), SPEED, PS)
    for (x, v, p), dx in zip(cars, got):
        assert dx[D.S_X] == v and dx[D.S_Y] == 0.0 and dx[D.S_YAW] == 0.0
        assert dx[D.S_VY] == 0.0 and dx[D.S_R] == 0.0 and dx[D.S_AY] == 0.0
        assert np.all(dx[D.S_LATERAL_SLIP:D.S_LATERAL_SLIP + 4] == 0.0)
        assert dx[D.S_SPEED_INTEGRAL] == 0.0  # no error, nothing integrated
        assert dx[D.S_VX] == (0.0 - p[D.P_DRAG] * v * abs(v)) / p[D.P_MASS]  # zero tyre forces: drag only
        assert dx[D.S_AX] == (dx[D.S_VX] - 0.0) / p[D.P_LOAD_TAU]


@njit
def _sincos_all(xs):
    s = np.empty_like(xs)
    c = np.empty_like(xs)
    for i in range(xs.size):
        s[i], c[i] = elementary.sincos_select(xs[i])
    return s, c


@njit
def _exp_all(xs):
    out = np.empty_like(xs)
    for i in range(xs.size):
        out[i] = elementary.exp_select(xs[i])
    return out


def test_sincos_select_and_exp_select_within_two_ulp_of_libm():
    """The vectorised plant's sine, cosine and exponential against numpy's libm (an independent implementation)."""
    xs = np.concatenate([np.linspace(-20.0, 20.0, 200_001), np.linspace(-elementary.SINCOS_MAX, elementary.SINCOS_MAX, 100_001),
                         np.pi / 4 * np.arange(-64, 65), np.geomspace(1e-300, 1.0, 1001), -np.geomspace(1e-300, 1.0, 1001)])
    s, c = _sincos_all(xs)
    for got, ref in ((s, np.sin(xs)), (c, np.cos(xs))):
        # 2 ulp of the value, or of 1 near a zero (the reduction's absolute error)
        assert np.all(np.abs(got - ref) <= 2.0 * np.spacing(np.maximum(np.abs(ref), 0.5)))
    tiny = np.geomspace(1e-300, 1e-9, 200)
    assert np.array_equal(_sincos_all(tiny)[0], tiny) and np.array_equal(_sincos_all(-tiny)[0], -tiny)  # sin x = x there, exactly
    xe = np.concatenate([np.linspace(-elementary.EXP_MAX, elementary.EXP_MAX, 1_000_001), [0.0, -0.0, 1e-300, -1e-300, np.log(2.0)]])
    ref = np.exp(xe)
    assert np.all(np.abs(_exp_all(xe) - ref) <= 2.0 * np.spacing(ref))
    assert _exp_all(np.array([0.0]))[0] == 1.0 and np.isnan(_exp_all(np.array([np.nan]))[0])


def test_values_beyond_the_vectorised_forms_are_libm_s():
    """Loop 1b: a yaw beyond SINCOS_MAX, an infinite yaw and a slow wheel (tanh below saturation) take libm's values."""
    XS, STEER, SPEED, PS = _random_case()
    XS, STEER, SPEED, PS = XS[:16].copy(), STEER[:16], SPEED[:16], PS[:16]
    XS[0, D.S_YAW], XS[1, D.S_YAW] = 3.0e6, -np.inf
    XS[2, D.S_OMEGA:D.S_OMEGA + 4] = [0.5, -3.0, 10.0, 28.0]  # |omega/1.5| < 19: tanh
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    vx, vy = XS[0, D.S_VX], XS[0, D.S_VY]
    assert got[0, D.S_X] == vx * math.cos(3.0e6) - vy * math.sin(3.0e6) and np.isnan(got[1, D.S_X])
    ref = _scalar_derivative(XS[2:3], STEER[2:3], SPEED[2:3], PS[2:3])[0]
    rows = slice(D.S_OMEGA, D.S_OMEGA + 4)
    assert np.allclose(got[2, rows], ref[rows], rtol=1e-12, atol=1e-12)


def test_kinematics_rows_are_the_formulas_exactly():
    """dx/dt, dy/dt and dyaw/dt are the kinematic formulas, with the vectorised plant's sine and cosine (within 2 ulp
    of libm's, test above), bit for bit."""
    XS, STEER, SPEED, PS = _random_case()
    XS, STEER, SPEED, PS = XS[:400], STEER[:400], SPEED[:400], PS[:400]
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    sin_yaw, cos_yaw = _sincos_all(np.ascontiguousarray(XS[:, D.S_YAW]))
    for x, dx, s, c in zip(XS, got, sin_yaw, cos_yaw):
        vx, vy = float(x[D.S_VX]), float(x[D.S_VY])
        assert dx[D.S_X] == vx * c - vy * s
        assert dx[D.S_Y] == vx * s + vy * c
        assert abs(dx[D.S_X] - (vx * math.cos(x[D.S_YAW]) - vy * math.sin(x[D.S_YAW]))) <= 1e-14 * (abs(vx) + abs(vy))
        assert dx[D.S_YAW] == x[D.S_R]


def test_mirrored_car_has_mirrored_derivative():
    """Left-right mirror (y, yaw, vy, r, steer, lateral slips, ay, external loads negated; left and right wheels
    and friction swapped): the derivative mirrored, to rounding (the wheels are summed in another order)."""
    XS, STEER, SPEED, PS = _random_case()
    XS, STEER, SPEED, PS = XS[:400], STEER[:400], SPEED[:400], PS[:400]
    swap = np.arange(D.N_STATES)
    for base in (D.S_OMEGA, D.S_SLIP_RATIO, D.S_LATERAL_SLIP):
        swap[base:base + 4] = [base + 1, base, base + 3, base + 2]
    sign = np.ones(D.N_STATES)
    sign[[D.S_Y, D.S_YAW, D.S_VY, D.S_R, D.S_AY]] = -1.0
    sign[D.S_LATERAL_SLIP:D.S_LATERAL_SLIP + 4] = -1.0
    MX = XS[:, swap] * sign
    MP = PS.copy()
    MP[:, D.P_MU_SCALE_LEFT], MP[:, D.P_MU_SCALE_RIGHT] = PS[:, D.P_MU_SCALE_RIGHT], PS[:, D.P_MU_SCALE_LEFT]
    MP[:, [D.P_EXT_FY, D.P_EXT_MZ]] *= -1.0
    got = _lanes_derivative(XS, STEER, SPEED, PS)
    mirrored = _lanes_derivative(MX, -STEER, SPEED, MP)[:, swap] * sign
    scale = np.max(np.abs(got), axis=0)
    assert np.all(np.abs(mirrored - got) <= 1e-12 * scale + 1e-300)


# --- lane and neighbour independence ---------------------------------------------------------------


def test_a_cars_result_does_not_depend_on_its_lane_or_its_neighbours():
    rng = np.random.default_rng(3)
    XS, STEER, SPEED, PS = _random_cars(rng, 40)
    SXS, SSTEER, SSPEED, SPS, _ = _special_cars(rng)
    XS, STEER, SPEED, PS = (np.concatenate([a, b]) for a, b in ((XS, SXS), (STEER, SSTEER), (SPEED, SSPEED), (PS, SPS)))
    XS[5, D.S_VY] = np.nan  # a neighbour that is NaN, too
    for car in (0, 44, 51, 60, 70):  # random, standstill, unloaded, saturated, tiny slip
        alone = None
        for lane in range(B):
            for block in (0, 2):
                order = rng.choice(np.delete(np.arange(XS.shape[0]), [car, 5]), 3 * B, replace=False)
                order[block * B + (lane + 1) % B] = 5  # the NaN car beside it
                order[block * B + lane] = car
                dx = _lanes_derivative(XS[order], STEER[order], SPEED[order], PS[order])[block * B + lane]
                if alone is None:
                    alone = dx
                assert np.array_equal(dx.view(np.int64), alone.view(np.int64)), (car, lane, block)


# --- lanes_apply, layout ---------------------------------------------------------------------------


def test_lanes_apply():
    for tire, rear in ((TIRE_A, None), (TIRE_B, None), (TIRE_A, TIRE_B)):
        assert DL.lanes_apply(D.pack(C_CLASS, tire, tire_rear=rear))
    p = D.pack(C_CLASS, TIRE_A)
    for base in (D.P_TIRE, D.P_TIRE_REAR):
        for k in (T.T_LAT_SHAPE, T.T_LON_SHAPE):
            for c, ok in ((3.0, True), (3.0001, False), (4.0, False), (0.0, False), (-1.0, False)):
                q = p.copy()
                q[base + k] = c
                assert DL.lanes_apply(q) is ok, (base, k, c)
    assert not DL.lanes_apply(p[:-1])
    assert not DL.lanes_apply(np.concatenate([p, [0.0]]))


def test_to_lanes_from_lanes_round_trip_and_lane_index():
    rng = np.random.default_rng(0)
    for cars, n_rows in ((1, 3), (8, D.N_STATES), (13, D.N_PARAMS), (24, 5)):
        rows = rng.normal(size=(cars, n_rows))
        flat = DL.to_lanes(rows)
        n_blocks = -(-cars // B)
        assert flat.shape == (n_blocks * B * n_rows,) and flat.flags.c_contiguous
        assert np.array_equal(DL.from_lanes(flat, cars, n_rows), rows)
        for car in range(n_blocks * B):
            for row in range(n_rows):
                assert flat[DL.lane_index(car, row, n_rows)] == rows[car if car < cars else 0, row]  # padding: car 0
    # the block layout: a quantity's LANE_BLOCK values side by side
    assert DL.lane_index(0, 1, 4) == B and DL.lane_index(B + 1, 0, 4) == 4 * B + 1
