"""Magic Formula tyres: the Table II fit, friction and load scaling, combined slip, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from pathfollow.errors import ValidationError
from pathfollow.models.tyres import combined_forces, lateral_force, longitudinal_force, pack_tire
from pathfollow.params.tyres import TIRE_A, TIRE_B, TIRES, TireParams, axle_cornering_stiffness, fit_tire, matched_tire, tire_preset

FZ0 = 5500.0
TABLE_II = [(TIRE_A, 27525.0, 5100.0), (TIRE_B, 33750.0, 5400.0)]


def _slope(f, h=1e-6):
    return (f(h) - f(-h)) / (2.0 * h)


def _max_lateral(tp, fz, mu):
    grid = np.linspace(0.0, 1.5, 1501)
    values = [lateral_force(a, fz, mu, tp) for a in grid]
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = minimize_scalar(lambda a: -lateral_force(a, fz, mu, tp), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    return -res.fun, res.x


@pytest.mark.parametrize("tire,stiffness,peak", TABLE_II, ids=["A", "B"])
def test_fit_reproduces_table_ii(tire, stiffness, peak):
    tp = pack_tire(tire)
    k = _slope(lambda a: lateral_force(a, FZ0, 1.0, tp))
    fmax, alpha_peak = _max_lateral(tp, FZ0, 1.0)
    assert abs(k / stiffness - 1.0) < 0.005
    assert abs(fmax / peak - 1.0) < 0.005
    assert 0.0 < alpha_peak < math.radians(40.0)
    # combined slip at zero slip ratio is pure lateral slip
    assert combined_forces(0.0, 0.1, FZ0, 1.0, tp)[1] == pytest.approx(lateral_force(0.1, FZ0, 1.0, tp), rel=1e-12)


def test_presets_and_unknown_preset():
    assert TIRES == {"A": TIRE_A, "B": TIRE_B}
    assert tire_preset("B") is TIRE_B
    assert TIRE_A.size == "215/55 R17" and TIRE_B.size == "185/65 R15"
    assert TIRE_A.nominal_load == FZ0
    with pytest.raises(ValidationError) as info:
        tire_preset("C")
    assert info.value.field == "tire"


@pytest.mark.parametrize("tire", [TIRE_A, TIRE_B], ids=["A", "B"])
def test_friction_scales_peak_not_stiffness(tire):
    tp = pack_tire(tire)
    for mu in (0.3, 0.5, 0.85):
        fmax, _ = _max_lateral(tp, FZ0, mu)
        assert fmax == pytest.approx(mu * tire.max_lateral_force_nominal, rel=1e-4)
        assert _slope(lambda a: lateral_force(a, FZ0, mu, tp)) == pytest.approx(tire.cornering_stiffness_nominal, rel=1e-5)
        kx = _slope(lambda k: longitudinal_force(k, FZ0, mu, tp))
        assert kx == pytest.approx(tire.slip_stiffness_factor * FZ0, rel=1e-5)


@pytest.mark.parametrize("tire", [TIRE_A, TIRE_B], ids=["A", "B"])
def test_load_sensitivity(tire):
    tp = pack_tire(tire)
    loads = [1500.0, 3000.0, FZ0, 8000.0]
    stiffness = [_slope(lambda a: lateral_force(a, fz, 1.0, tp)) for fz in loads]
    peaks = [_max_lateral(tp, fz, 1.0)[0] for fz in loads]
    for i in range(len(loads) - 1):
        assert stiffness[i + 1] > stiffness[i]  # stiffer with load ...
        assert stiffness[i + 1] / loads[i + 1] < stiffness[i] / loads[i]  # ... but less than proportionally
        assert peaks[i + 1] > peaks[i]
        assert peaks[i + 1] / loads[i + 1] < peaks[i] / loads[i]  # friction falls with load
    assert stiffness[0] == pytest.approx(tire.cornering_stiffness_at(loads[0]), rel=1e-5)


def test_combined_slip_reduces_forces_inside_ellipse():
    tp = pack_tire(TIRE_A)
    mu = 0.85
    dy = mu * TIRE_A.max_lateral_force_nominal
    dx = mu * TIRE_A.longitudinal_peak_friction * FZ0
    for alpha in (0.02, 0.1, 0.3):
        fy_pure = lateral_force(alpha, FZ0, mu, tp)
        previous = fy_pure
        for kappa in (0.02, 0.05, 0.1, 0.3, -0.1):
            fx, fy = combined_forces(kappa, alpha, FZ0, mu, tp)
            assert 0.0 < fy < fy_pure
            assert math.copysign(1.0, fx) == math.copysign(1.0, kappa)
            assert (fx / dx) ** 2 + (fy / dy) ** 2 <= 1.0 + 1e-9
            if kappa > 0.0:
                assert fy < previous
                previous = fy
    # small slips: the linear stiffnesses, uncoupled
    fx, fy = combined_forces(1e-5, 1e-5, FZ0, mu, tp)
    assert fx == pytest.approx(1e-5 * TIRE_A.slip_stiffness_factor * FZ0, rel=1e-4)
    assert fy == pytest.approx(1e-5 * TIRE_A.cornering_stiffness_nominal, rel=1e-4)
    assert combined_forces(0.1, 0.1, 0.0, mu, tp) == (0.0, 0.0)


def test_longitudinal_curve_is_realistic():
    tp = pack_tire(TIRE_A)
    grid = np.linspace(0.0, 1.0, 2001)
    fx = np.array([longitudinal_force(k, FZ0, 1.0, tp) for k in grid])
    assert fx.max() == pytest.approx(TIRE_A.longitudinal_peak_friction * FZ0, rel=1e-4)
    assert 0.08 < grid[fx.argmax()] < 0.2
    assert 0.6 < fx[-1] / fx.max() < 1.0  # locked-wheel force below the peak
    assert longitudinal_force(-0.1, FZ0, 1.0, tp) == pytest.approx(-longitudinal_force(0.1, FZ0, 1.0, tp))


def test_axle_stiffness_and_matching():
    load = 8110.0
    assert axle_cornering_stiffness(TIRE_A, load) == pytest.approx(2.0 * TIRE_A.cornering_stiffness_at(load / 2.0))
    assert TIRE_A.axle_cornering_stiffness(load) == axle_cornering_stiffness(TIRE_A, load)
    assert axle_cornering_stiffness(TIRE_A, load) < 2.0 * TIRE_A.cornering_stiffness_nominal
    matched = matched_tire(TIRE_A, 21887.5, load)
    assert axle_cornering_stiffness(matched, load) == pytest.approx(21887.5, rel=1e-12)
    assert matched.max_lateral_force_nominal == TIRE_A.max_lateral_force_nominal


def test_fit_tire_defaults_and_custom():
    tire = fit_tire("X", "205/55 R16", 30000.0, 5000.0, nominal_load=4000.0)
    tp = pack_tire(tire)
    assert _slope(lambda a: lateral_force(a, 4000.0, 1.0, tp)) == pytest.approx(30000.0, rel=1e-6)
    assert _max_lateral(tp, 4000.0, 1.0)[0] == pytest.approx(5000.0, rel=1e-6)
    assert -0.15 <= tire.lateral_peak_friction_load_sensitivity <= -0.08
    assert tire.longitudinal_peak_friction == pytest.approx(1.05 * tire.lateral_peak_friction)
    assert TireParams() == TIRE_A


@pytest.mark.parametrize(
    "field,value",
    [
        ("nominal_load", -1.0),
        ("lateral_shape_factor", 0.8),
        ("lateral_curvature", 1.2),
        ("longitudinal_shape_factor", 2.5),
        ("relaxation_length_lateral", 0.0),
        ("lateral_peak_friction_load_sensitivity", 0.2),
        ("slip_stiffness_factor", float("nan")),
        ("name", 3),
    ],
)
def test_bad_params_name_the_field(field, value):
    with pytest.raises(ValidationError) as info:
        TIRE_A.replace(**{field: value})
    assert info.value.field == f"tire.{field}"


def test_inconsistent_coefficients_are_rejected():
    with pytest.raises(ValidationError) as info:
        TIRE_A.replace(cornering_stiffness_factor=2.0 * TIRE_A.cornering_stiffness_factor)
    assert info.value.field == "tire.cornering_stiffness_factor"
    with pytest.raises(ValidationError) as info:
        TIRE_A.replace(max_lateral_force_nominal=6000.0)
    assert info.value.field == "tire.lateral_peak_friction"
    with pytest.raises(ValidationError) as info:
        fit_tire("X", "", -5.0, 5000.0)
    assert info.value.field == "tire.cornering_stiffness_nominal"
    with pytest.raises(ValidationError):
        TIRE_A.replace(lateral_curvature_load_sensitivity=-0.5, lateral_curvature=0.9)
