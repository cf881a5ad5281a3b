"""The plant's inlined atan and sin against libm (numpy's, an independent implementation)."""

import math

import numpy as np
from numba import njit

from pathfollow.models import elementary, tyres
from pathfollow.params import magic_formula as mf
from pathfollow.params.tyres import TIRE_A, TIRE_B


def elementwise(fn):
    """``fn`` applied to each element in compiled code (the inlined form the plant uses, with its error
    model; the select forms vectorise there)."""
    @njit(error_model="numpy")
    def apply(xs):
        out = np.empty_like(xs)
        for i in range(xs.size):
            out[i] = fn(xs[i])
        return out
    return apply


_atan_all = elementwise(elementary.atan)
_sin_all = elementwise(elementary.sin)


def _ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.abs(ref))


def test_atan_within_one_ulp_everywhere():
    xs = np.concatenate([np.linspace(-20.0, 20.0, 400_001), np.geomspace(1e-300, 1e300, 60_001),
                         -np.geomspace(1e-300, 1e300, 60_001),
                         # both sides of the reduction's breakpoints tan(pi/8)~0.66 and tan(3 pi/8)
                         np.nextafter(0.66, [0.0, 1.0]), np.nextafter(elementary._T3P8, [0.0, 10.0])])
    ref = np.arctan(xs)
    assert np.max(_ulps(_atan_all(xs), ref)) <= 1.0


def test_atan_special_values():
    got = _atan_all(np.array([0.0, -0.0, np.inf, -np.inf, np.nan]))
    assert got[0] == 0.0 and got[1] == 0.0
    assert got[2] == math.pi / 2 and got[3] == -math.pi / 2
    assert math.isnan(got[4])


def test_sin_within_one_ulp_of_one_on_its_range_and_libm_beyond():
    xs = np.linspace(-1.5 * math.pi, 1.5 * math.pi, 600_001)
    err = np.abs(_sin_all(xs) - np.sin(xs))
    assert np.max(err) <= np.spacing(1.0)
    small = np.geomspace(1e-300, 0.1, 10_001)  # relative accuracy near zero (no reduction there)
    assert np.max(_ulps(_sin_all(small), np.sin(small))) <= 1.0
    far = np.array([5.0, -7.5, 1e6, np.inf, -np.inf, np.nan])
    with np.errstate(invalid="ignore"):  # sin(+-inf) is NaN, as it should be
        np.testing.assert_array_equal(_sin_all(far), np.sin(far))


def test_compiled_unit_curve_matches_the_python_formula():
    # the plant's Magic Formula (compiled, inlined atan/sin) against params/magic_formula.py on libm
    z = np.linspace(-40.0, 40.0, 8001)
    for tire in (TIRE_A, TIRE_B):
        for shape, curvature in ((tire.lateral_shape_factor, tire.lateral_curvature),
                                 (tire.longitudinal_shape_factor, tire.longitudinal_curvature), (1.9, 1.0), (1.1, -2.0)):
            got = np.array([tyres._unit_curve(v, shape, curvature) for v in z])
            ref = np.array([mf.unit_curve(v, shape, curvature) for v in z])
            # at E = 1 the formula cancels (z - (z - atan z)): one ulp of atan(z) becomes one ulp of z
            # (40 here) inside the outer atan, so a few ulps of 1 are the formula's own rounding
            assert np.max(np.abs(got - ref)) <= 8 * np.spacing(1.0)
