"""Compiled ``atan`` and ``sin`` for the tyre formulas: inlined, within one ulp of libm.

The Magic Formula costs two arctangents and a sine per force, eight forces per
dual-track right-hand side, forty right-hand sides per control sample: libm's calls
were 40 % of the plant's time. These are plain arithmetic that numba inlines, so the
compiler schedules them with the surrounding code (the dual-track right-hand side
runs about 20 % faster); ``tests/models/test_elementary.py`` holds them to libm.

- ``atan``: Cephes' double-precision arctangent (S. L. Moshier, *Methods and Programs
  for Mathematical Functions*, Prentice Hall 1989; Cephes Math Library ``atan.c``):
  reduction to |z| <= 0.66 through tan(3 pi/8) and tan(pi/8), a rational P4/Q5
  approximation in z^2, and the low bits of pi/2 and pi/4 added back. Error <= 1 ulp.
- ``sin``: for |x| <= 3 pi/2 (the unit curve's argument C*atan(.) with C <= 3), reduced
  to [-pi/2, pi/2] by sin(x) = sin(+-pi - x), then the Taylor series to x^23
  (truncation < 1e-20 there). Absolute error <= 1 ulp of 1 (2.2e-16); anything else,
  NaN and infinities included, goes to ``math.sin``.

The module is shaped like ``math`` for the two names, so a formula written with
``math.atan`` and ``math.sin`` (``pathfollow.params.magic_formula``) compiles against it
unchanged.

``atan_select`` and ``sin_select`` are the same arithmetic with every branch computed and the
result selected, so that a loop over a batch of cars vectorises
(:mod:`pathfollow.models.dual_track_lanes`); they equal ``atan`` and ``sin`` bit for bit
(``sin_select`` only where ``sin`` takes its series, |x| <= 3 pi/2, and for NaN).
"""

from __future__ import annotations

import math as _m

from numba import njit

_T3P8 = 2.41421356237309504880  # tan(3 pi/8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)
_P0, _P1, _P2, _P3, _P4 = _P
_Q0, _Q1, _Q2, _Q3, _Q4 = _Q
_PI = _m.pi
_HALF_PI = 0.5 * _m.pi
_QUARTER_PI = 0.25 * _m.pi
_SIN_DIRECT = 1.5 * _m.pi  # |x| up to here: reduction and series; beyond: math.sin
# 1/(2k+1)! for k = 11 .. 1, Horner order (x^23 first)
_S = tuple((-1.0) ** k / _m.factorial(2 * k + 1) for k in range(11, 0, -1))
_S11, _S10, _S9, _S8, _S7, _S6, _S5, _S4, _S3, _S2, _S1 = _S


@njit(error_model="numpy", inline="always")
def atan(x):
    """Arctangent in rad, Cephes' algorithm (NaN in, NaN out; +-inf give +-pi/2)."""
    a = abs(x)
    if a > _T3P8:
        base, extra, z = _HALF_PI, _MOREBITS, -1.0 / a
    elif a <= 0.66:
        base, extra, z = 0.0, 0.0, a
    else:
        base, extra, z = _QUARTER_PI, 0.5 * _MOREBITS, (a - 1.0) / (a + 1.0)
    zz = z * z
    p = (((_P0 * zz + _P1) * zz + _P2) * zz + _P3) * zz + _P4
    q = ((((zz + _Q0) * zz + _Q1) * zz + _Q2) * zz + _Q3) * zz + _Q4
    y = base + (z * zz * p / q + z + extra)
    if x != x:
        return x
    return -y if x < 0.0 else y


@njit(error_model="numpy", inline="always")
def sin(x):
    """Sine of x in rad: series on |x| <= 3 pi/2, ``math.sin`` elsewhere."""
    if not (-_SIN_DIRECT <= x <= _SIN_DIRECT):  # NaN and infinities too
        return _m.sin(x)
    if x > _HALF_PI:
        x = _PI - x
    elif x < -_HALF_PI:
        x = -_PI - x
    z = x * x
    p = ((((((((((_S11 * z + _S10) * z + _S9) * z + _S8) * z + _S7) * z + _S6) * z + _S5) * z + _S4) * z + _S3) * z + _S2) * z + _S1)
    return x + x * z * p


@njit(error_model="numpy", inline="always")
def atan_select(x):
    """:func:`atan` without branches: the three reductions computed, one selected (vectorises)."""
    a = abs(x)
    big = a > _T3P8
    small = a <= 0.66
    z_big = -1.0 / a
    z_mid = (a - 1.0) / (a + 1.0)
    z = z_big if big else (a if small else z_mid)
    base = _HALF_PI if big else (0.0 if small else _QUARTER_PI)
    extra = _MOREBITS if big else (0.0 if small else 0.5 * _MOREBITS)
    zz = z * z
    p = (((_P0 * zz + _P1) * zz + _P2) * zz + _P3) * zz + _P4
    q = ((((zz + _Q0) * zz + _Q1) * zz + _Q2) * zz + _Q3) * zz + _Q4
    y = base + (z * zz * p / q + z + extra)
    y = -y if x < 0.0 else y
    return x if x != x else y


@njit(error_model="numpy", inline="always")
def sin_select(x):
    """:func:`sin`'s series branch without branches, for |x| <= 3 pi/2 (NaN gives NaN); no libm fallback."""
    x = (_PI - x) if x > _HALF_PI else ((-_PI - x) if x < -_HALF_PI else x)
    z = x * x
    p = ((((((((((_S11 * z + _S10) * z + _S9) * z + _S8) * z + _S7) * z + _S6) * z + _S5) * z + _S4) * z + _S3) * z + _S2) * z + _S1)
    return x + x * z * p


# --- sine and cosine together, and the exponential, for the vectorised plant's libm calls ---
# (Cephes sin.c and exp.c, S. L. Moshier, as above: the reduction constants and minimax coefficients)
SINCOS_MAX = 1.0e5  # |x| up to here: Cody-Waite reduction by pi/4 in three parts, exact enough; beyond: the caller's libm
_FOUR_OVER_PI = 1.27323954473516268615
_DP1 = 7.85398125648498535156e-1
_DP2 = 3.77489470793079817668e-8
_DP3 = 2.69515142907905952645e-15
_SC0, _SC1, _SC2, _SC3, _SC4, _SC5 = (1.58962301576546568060e-10, -2.50507477628578072866e-8, 2.75573136213857245213e-6,
                                      -1.98412698295895385996e-4, 8.33333333332211858878e-3, -1.66666666666666307295e-1)
_CC0, _CC1, _CC2, _CC3, _CC4, _CC5 = (-1.13585365213876817300e-11, 2.08757008419747316778e-9, -2.75573141792967388112e-7,
                                      2.48015872888517045348e-5, -1.38888888888730564116e-3, 4.16666666666665929218e-2)
EXP_MAX = 5.0  # |x| up to here (2^n with |n| <= 8 built exactly from four selected factors); beyond: the caller's libm
_LOG2E = 1.4426950408889634073599
_C1 = 6.93145751953125e-1
_C2 = 1.42860682030941723212e-6
_EP0, _EP1, _EP2 = 1.26177193074810590878e-4, 3.02994407707441961300e-2, 9.99999999999999999910e-1
_EQ0, _EQ1, _EQ2, _EQ3 = 3.00198505138664455042e-6, 2.52448340349684104192e-3, 2.27265548208155028766e-1, 2.00000000000000000009e0


@njit(error_model="numpy", inline="always")
def sincos_select(x):
    """(sin x, cos x) without branches (vectorises): Cephes' reduction to [-pi/4, pi/4] and polynomials,
    the octant selected; within 2 ulp of libm for |x| <= SINCOS_MAX (the caller takes libm's beyond, and for
    NaN and infinities)."""
    a = abs(x)
    y = _m.floor(a * _FOUR_OVER_PI)
    odd = y - 2.0 * _m.floor(0.5 * y)  # 1.0 in an odd octant: map it to the next one
    y = y + odd
    j = y - 8.0 * _m.floor(0.125 * y)  # 0, 2, 4 or 6
    z = ((a - y * _DP1) - y * _DP2) - y * _DP3
    zz = z * z
    ps = z + z * zz * (((((_SC0 * zz + _SC1) * zz + _SC2) * zz + _SC3) * zz + _SC4) * zz + _SC5)
    pc = 1.0 - 0.5 * zz + zz * zz * (((((_CC0 * zz + _CC1) * zz + _CC2) * zz + _CC3) * zz + _CC4) * zz + _CC5)
    sin_a = ps if j == 0.0 else (pc if j == 2.0 else (-ps if j == 4.0 else -pc))
    cos_a = pc if j == 0.0 else (-ps if j == 2.0 else (-pc if j == 4.0 else ps))
    return (-sin_a if x < 0.0 else sin_a), cos_a


@njit(error_model="numpy", inline="always")
def exp_select(x):
    """e^x without branches (vectorises): Cephes' reduction by ln 2 and Pade form, then 2^n from four
    selected powers of two (exact); within 2 ulp of libm for |x| <= EXP_MAX (the caller takes libm's beyond,
    and for NaN)."""
    n = _m.floor(_LOG2E * x + 0.5)
    r = x - n * _C1
    r = r - n * _C2
    rr = r * r
    p = r * ((_EP0 * rr + _EP1) * rr + _EP2)
    q = ((_EQ0 * rr + _EQ1) * rr + _EQ2) * rr + _EQ3
    e = 1.0 + 2.0 * (p / (q - p))
    k = abs(n)
    k1 = _m.floor(0.5 * k)
    k2 = _m.floor(0.5 * k1)
    k3 = _m.floor(0.5 * k2)
    scale = ((2.0 if k - 2.0 * k1 > 0.5 else 1.0) * (4.0 if k1 - 2.0 * k2 > 0.5 else 1.0) * (16.0 if k2 - 2.0 * k3 > 0.5 else 1.0)
             * (256.0 if k3 - 2.0 * _m.floor(0.5 * k3) > 0.5 else 1.0))
    return e / scale if n < 0.0 else e * scale
