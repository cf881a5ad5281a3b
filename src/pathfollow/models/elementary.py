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
