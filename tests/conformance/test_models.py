"""Shared conformance checks for every registered vehicle model.

``check_vehicle_model(name)`` runs the whole contract of
:class:`pathfollow.models.base.VehicleModel` on one model; every name of
``model_names()`` is checked, one test per property so a failure names it.
"""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from pathfollow.models.base import OUTPUT_NAMES, STATE_X, STATE_Y, STATE_YAW, VehicleModel
from pathfollow.models.registry import get_model, model_names
from pathfollow.params.tyres import TIRE_A, TIRE_B
from pathfollow.params.vehicle import C_CLASS

NAMES = model_names()


def _p(model: VehicleModel, vehicle=C_CLASS, tire=TIRE_A, friction=None):
    return model.pack(vehicle, tire if model.uses_tire else None, vehicle.friction if friction is None else friction)


def _state_grid(model, p):
    """States around the operating range, standstill included."""
    for vx, lat, r, steer, target in itertools.product([0.0, 1e-3, 0.3, 5.0, 33.0], [-0.2, 0.0, 0.15], [-0.5, 0.0, 0.4],
                                                       [-0.3, 0.0, 0.3], [0.0, 10.0]):
        x = model.initial_state(1.0, -2.0, 0.3, vx, p).astype(float)
        names = model.state_names
        if "beta" in names:
            x[names.index("beta")] = lat
        if "vy" in names:
            x[names.index("vy")] = lat * max(vx, 1.0)
        x[names.index("yaw_rate")] = r
        yield x, np.array([steer, target])


def _rk4(model, x, u, p, dt, n):
    x = x.copy()
    for _ in range(n):
        k1 = model.derivative(0.0, x, u, p)
        k2 = model.derivative(0.0, x + 0.5 * dt * k1, u, p)
        k3 = model.derivative(0.0, x + 0.5 * dt * k2, u, p)
        k4 = model.derivative(0.0, x + dt * k3, u, p)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


# ---------------------------------------------------------------- the checks
def check_names(model: VehicleModel, name: str) -> None:
    assert model.name == name
    names = model.state_names
    assert len(set(names)) == len(names), "state names must be unique"
    assert names[:3] == ("x", "y", "yaw")
    assert (STATE_X, STATE_Y, STATE_YAW) == (0, 1, 2)
    assert "yaw_rate" in names and "vx" in names
    assert model.input_names == ("steer", "speed_target")
    assert model.n_states == len(names)
    json.dumps(model.to_dict())


def check_pack(model: VehicleModel) -> np.ndarray:
    variants = [C_CLASS, C_CLASS.replace(mass=1670.0), C_CLASS.replace(mass=1270.0, friction=0.3)]
    sizes = set()
    for vehicle, tire, mu in itertools.product(variants, [TIRE_A, TIRE_B], [0.1, 0.5, 1.0, 1.2]):
        p = _p(model, vehicle, tire, mu)
        assert isinstance(p, np.ndarray) and p.dtype == np.float64 and p.ndim == 1
        assert np.all(np.isfinite(p))
        sizes.add(p.size)
    assert len(sizes) == 1, "one parameter vector layout"
    a, b = _p(model), _p(model)
    assert a is not b and np.array_equal(a, b)
    n = a.size
    for key, i in model.param_index.items():
        assert 0 <= i < n, key
        nominal = 1.0 if key.startswith("friction_scale") else 0.0
        assert a[i] == nominal, key  # fault slots start neutral
    assert len(set(model.param_index.values())) == len(model.param_index)
    return a


def check_derivative_pure(model: VehicleModel, p: np.ndarray) -> None:
    for x, u in list(_state_grid(model, p))[::7]:
        xc, uc, pc = x.copy(), u.copy(), p.copy()
        d1 = model.derivative(0.0, x, u, p)
        d2 = model.derivative(0.0, x, u, p)
        assert np.array_equal(x, xc) and np.array_equal(u, uc) and np.array_equal(p, pc), "inputs mutated"
        assert d1 is not d2
        assert d1.shape == x.shape and d1.dtype == np.float64
        assert np.array_equal(d1, d2, equal_nan=True), "same inputs, same output"
        if model.derivative_into is not None:
            dx = np.full_like(x, np.nan)
            assert model.derivative_into(0.0, x, u, p, dx) is None
            assert np.array_equal(x, xc) and np.array_equal(p, pc)
            np.testing.assert_allclose(dx, d1, rtol=1e-12, atol=1e-12)


def check_finite_on_grid(model: VehicleModel, p: np.ndarray) -> None:
    bad = []
    for x, u in _state_grid(model, p):
        d = model.derivative(0.0, x, u, p)
        y = model.outputs(0.0, x, u, p)
        assert y.shape == (len(OUTPUT_NAMES),)
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(y))):
            bad.append((x[:6].tolist(), u.tolist()))
    assert not bad, f"non-finite derivative/outputs at {bad[:3]} ({len(bad)} states)"
    # outputs agree with the state where they name one
    x = model.initial_state(0.0, 0.0, 0.0, 12.0, p)
    y = model.outputs(0.0, x, np.array([0.0, 12.0]), p)
    assert y[OUTPUT_NAMES.index("vx")] == pytest.approx(12.0)
    assert y[OUTPUT_NAMES.index("yaw_rate")] == 0.0


def check_equilibrium(model: VehicleModel, p: np.ndarray, speed: float) -> None:
    x = model.initial_state(3.0, 4.0, 0.7, speed, p)
    assert x.shape == (model.n_states,) and np.all(np.isfinite(x))
    assert x[0] == 3.0 and x[1] == 4.0 and x[2] == 0.7
    assert x[model.state_index("vx")] == speed
    d = model.derivative(0.0, x, np.array([0.0, speed]), p)
    names = model.state_names
    # pose moves along the heading at the speed
    assert d[0] == pytest.approx(speed * math.cos(0.7), abs=1e-9)
    assert d[1] == pytest.approx(speed * math.sin(0.7), abs=1e-9)
    lateral = [i for i, n in enumerate(names) if n in ("beta", "vy", "yaw", "yaw_rate", "ay_filtered") or n.startswith("lateral_slip")]
    for i in lateral:
        assert abs(d[i]) < 1e-9, f"{names[i]}' = {d[i]} at rest on the straight"
    # longitudinally only bounded: the dual-track starts with zero slip ratios, so the
    # drive torque first spins the wheels up while drag decelerates the body (a short
    # transient, not an equilibrium); the single-track models' speed lag is at rest
    ivx = names.index("vx")
    assert abs(d[ivx]) < 0.5, f"vx' = {d[ivx]} rolling straight at {speed} m/s"
    if not model.uses_tire:
        assert d[ivx] == 0.0
    assert np.all(np.isfinite(d))


def check_steer_left_turns_left(model: VehicleModel, p: np.ndarray) -> None:
    for speed in (5.0, 20.0):
        x0 = model.initial_state(0.0, 0.0, 0.0, speed, p)
        x = _rk4(model, x0, np.array([0.03, speed]), p, 1e-3, 500)
        r = x[model.state_index("yaw_rate")]
        assert r > 0.0 and x[STATE_YAW] > 0.0 and x[STATE_Y] > 0.0, (speed, r)
        xr = _rk4(model, x0, np.array([-0.03, speed]), p, 1e-3, 500)
        assert xr[model.state_index("yaw_rate")] == pytest.approx(-r, rel=1e-6)  # symmetric


def check_vehicle_model(name: str) -> None:
    model = get_model(name)
    check_names(model, name)
    p = check_pack(model)
    check_derivative_pure(model, p)
    check_finite_on_grid(model, p)
    for speed in (0.0, 2.0, 15.0, 33.0):
        check_equilibrium(model, p, speed)
    check_steer_left_turns_left(model, p)


# ---------------------------------------------------------------- the tests
@pytest.fixture(params=NAMES)
def named(request):
    return request.param, get_model(request.param)


def test_names(named):
    check_names(named[1], named[0])


def test_pack(named):
    check_pack(named[1])


def test_derivative_is_pure_and_into_matches(named):
    check_derivative_pure(named[1], _p(named[1]))


def test_finite_on_a_grid_with_standstill(named):
    check_finite_on_grid(named[1], _p(named[1]))


@pytest.mark.parametrize("speed", [0.0, 2.0, 15.0, 33.0])
def test_initial_state_is_an_equilibrium(named, speed):
    check_equilibrium(named[1], _p(named[1]), speed)


def test_steer_left_gives_positive_yaw_rate(named):
    check_steer_left_turns_left(named[1], _p(named[1]))


def test_all_models_registered_and_complete():
    assert set(NAMES) == {"linear-single-track", "nonlinear-single-track", "dual-track"}
    for name in NAMES:
        check_vehicle_model(name)


def test_every_model_takes_external_force():
    # the crosswind fault needs these slots; a model without them ignores the gust
    for name in NAMES:
        assert {"external_lateral_force", "external_yaw_moment"} <= set(get_model(name).param_index), name


IMPORT_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
import importlib
mod = importlib.import_module(sys.argv[1])
dt = time.perf_counter() - t0
from numba.core.registry import CPUDispatcher
compiled = {k: [str(s) for s in v.signatures] for k, v in vars(mod).items() if isinstance(v, CPUDispatcher) and v.signatures}
print(json.dumps({"seconds": dt, "compiled": compiled}))
"""


@pytest.mark.parametrize("name", NAMES)
def test_no_work_at_import(name):
    """Importing a model compiles nothing (numba compiles, or loads its cache, on first call only)."""
    module = get_model(name).derivative.__module__
    out = subprocess.run([sys.executable, "-c", IMPORT_PROBE, module], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["compiled"] == {}, f"{module} compiles at import: {info['compiled']}"
    assert info["seconds"] < 10.0  # numba's own import dominates; a compile at import would show up above anyway
