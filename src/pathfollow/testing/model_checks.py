"""The conformance checks every vehicle model must pass (the contract of :mod:`pathfollow.models.base`).

``model_checks(model)`` lists them by name; :func:`pathfollow.testing.check_model` runs
them all. Which known failures are expected, and whether rolling straight is an exact
longitudinal equilibrium, come from ``model.tags`` (:class:`pathfollow.models.base.ModelTags`).
"""

from __future__ import annotations

import functools
import itertools
import json
import math

import numpy as np

from pathfollow.models.base import INPUT_NAMES, OUT_YAW_RATE, OUTPUT_NAMES, STATE_X, STATE_Y, STATE_YAW, VehicleModel
from pathfollow.params.tyres import TIRE_A, TIRE_B
from pathfollow.params.vehicle import C_CLASS
from pathfollow.testing.runner import Check, probe_import

EXTERNAL_SLOTS = ("external_lateral_force", "external_yaw_moment")


def pack(model: VehicleModel, vehicle=C_CLASS, tire=TIRE_A, friction=None) -> np.ndarray:
    return model.pack(vehicle, tire if model.uses_tire else None, vehicle.friction if friction is None else friction)


def state_grid(model: VehicleModel, p: np.ndarray):
    """(x, u) around the operating range, standstill and creeping included."""
    for vx, lat, r, steer, target in itertools.product([0.0, 1e-3, 0.3, 5.0, 33.0], [-0.2, 0.0, 0.15], [-0.5, 0.0, 0.4],
                                                       [-0.3, 0.0, 0.3], [0.0, 10.0]):
        x = model.initial_state(1.0, -2.0, 0.3, vx, p).astype(float)
        names = model.state_names
        if "beta" in names:
            x[names.index("beta")] = lat
        if "vy" in names:
            x[names.index("vy")] = lat * max(vx, 1.0)
        if "yaw_rate" in names:  # (a kinematic model's yaw rate is no state: the steer angle sets it)
            x[names.index("yaw_rate")] = r
        yield x, np.array([steer, target])


def rk4(model: VehicleModel, x, u, p, dt: float, n: int) -> np.ndarray:
    x = x.copy()
    for _ in range(n):
        k1 = model.derivative(0.0, x, u, p)
        k2 = model.derivative(0.0, x + 0.5 * dt * k1, u, p)
        k3 = model.derivative(0.0, x + 0.5 * dt * k2, u, p)
        k4 = model.derivative(0.0, x + dt * k3, u, p)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def check_state_layout_declared(model: VehicleModel) -> None:
    names = model.state_names
    assert len(set(names)) == len(names), f"state names must be unique: {names}"
    assert names[:3] == ("x", "y", "yaw") and (STATE_X, STATE_Y, STATE_YAW) == (0, 1, 2), f"the pose comes first: {names[:3]}"
    assert "vx" in names, f"vx must be a state: {names}"
    if model.tags.kinematic:  # yaw rate and sideslip follow the steer angle: outputs, not states
        assert not {"yaw_rate", "beta", "vy"} & set(names), f"a kinematic model declares no lateral dynamics: {names}"
    else:
        assert "yaw_rate" in names, f"yaw_rate must be a state: {names}"
        assert "beta" in names or "vy" in names, f"a lateral state (beta or vy) must be declared: {names}"
    assert model.input_names == INPUT_NAMES, f"inputs {model.input_names} != {INPUT_NAMES}"
    assert model.n_states == len(names)
    p = pack(model)
    x = model.initial_state(0.0, 0.0, 0.0, 10.0, p)
    assert x.shape == (model.n_states,), f"initial_state has shape {x.shape} for {model.n_states} declared states"
    assert model.derivative(0.0, x, np.array([0.0, 10.0]), p).shape == x.shape
    assert model.outputs(0.0, x, np.array([0.0, 10.0]), p).shape == (len(OUTPUT_NAMES),), "outputs must follow OUTPUT_NAMES"
    json.dumps(model.to_dict())


def check_pack(model: VehicleModel) -> None:
    variants = [C_CLASS, C_CLASS.replace(mass=1670.0), C_CLASS.replace(mass=1270.0, friction=0.3)]
    sizes = set()
    for vehicle, tire, mu in itertools.product(variants, [TIRE_A, TIRE_B], [0.1, 0.5, 1.0, 1.2]):
        p = pack(model, vehicle, tire, mu)
        assert isinstance(p, np.ndarray) and p.dtype == np.float64 and p.ndim == 1, "pack gives a float64 vector"
        assert np.all(np.isfinite(p)), f"non-finite parameters for {vehicle.mass} kg, mu {mu}"
        sizes.add(p.size)
    assert len(sizes) == 1, f"one parameter vector layout, got sizes {sizes}"
    a, b = pack(model), pack(model)
    assert a is not b and np.array_equal(a, b)
    for key, i in model.param_index.items():
        assert 0 <= i < a.size, f"param_index[{key!r}] = {i} outside the vector"
        nominal = 1.0 if key.startswith("friction_scale") else 0.0
        assert a[i] == nominal, f"fault slot {key} starts at {a[i]}, not neutral {nominal}"
    assert len(set(model.param_index.values())) == len(model.param_index), "two named slots share an index"
    if not model.tags.kinematic:  # (a kinematic model has no forces: the crosswind fault logs that it is ignored)
        assert set(EXTERNAL_SLOTS) <= set(model.param_index), f"{EXTERNAL_SLOTS} slots are needed by the crosswind fault"


def check_rhs_pure(model: VehicleModel) -> None:
    """Same inputs, same outputs; inputs never mutated; derivative_into agrees."""
    p = pack(model)
    for x, u in list(state_grid(model, p))[::7]:
        xc, uc, pc = x.copy(), u.copy(), p.copy()
        d1 = model.derivative(0.0, x, u, p)
        d2 = model.derivative(0.0, x, u, p)
        assert np.array_equal(x, xc) and np.array_equal(u, uc) and np.array_equal(p, pc), "derivative mutated its inputs"
        assert d1 is not d2, "derivative returns a shared buffer"
        assert d1.shape == x.shape and d1.dtype == np.float64
        assert np.array_equal(d1, d2, equal_nan=True), "same inputs, different derivative"
        y1, y2 = model.outputs(0.0, x, u, p), model.outputs(0.0, x, u, p)
        assert np.array_equal(x, xc) and np.array_equal(p, pc), "outputs mutated its inputs"
        assert np.array_equal(y1, y2, equal_nan=True), "same inputs, different outputs"
        if model.derivative_into is not None:
            dx = np.full_like(x, np.nan)
            assert model.derivative_into(0.0, x, u, p, dx) is None
            assert np.array_equal(x, xc) and np.array_equal(p, pc), "derivative_into mutated its inputs"
            assert np.allclose(dx, d1, rtol=1e-12, atol=1e-12), "derivative_into disagrees with derivative"


def check_finite_at_zero_speed_and_on_a_grid(model: VehicleModel) -> None:
    p = pack(model)
    bad = []
    for x, u in state_grid(model, p):
        d = model.derivative(0.0, x, u, p)
        y = model.outputs(0.0, x, u, p)
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(y))):
            bad.append((x[:6].tolist(), u.tolist()))
    assert not bad, f"non-finite derivative/outputs at {bad[:3]} ({len(bad)} states)"
    x = model.initial_state(0.0, 0.0, 0.0, 12.0, p)
    y = model.outputs(0.0, x, np.array([0.0, 12.0]), p)
    assert math.isclose(y[OUTPUT_NAMES.index("vx")], 12.0, rel_tol=1e-9), "output vx is not the state's speed"
    assert y[OUTPUT_NAMES.index("yaw_rate")] == 0.0
    # standing still, wheels straight, no target: nothing moves
    x0 = model.initial_state(0.0, 0.0, 0.0, 0.0, p)
    d0 = model.derivative(0.0, x0, np.array([0.0, 0.0]), p)
    assert np.all(np.abs(d0) < 1e-9), f"at rest with no target the state moves: {dict(zip(model.state_names, d0))}"


def check_standstill_steer_does_not_move(model: VehicleModel) -> None:
    """Steering a car that stands still (no speed target) turns the wheels, not the car."""
    p = pack(model)
    x0 = model.initial_state(0.0, 0.0, 0.0, 0.0, p)
    xs = rk4(model, x0, np.array([0.3, 0.0]), p, 1e-3, 200)
    moved = {n: float(v) for n, v in zip(model.state_names, xs - x0) if abs(v) > 1e-6}
    assert np.all(np.isfinite(xs)) and not moved, f"0.2 s of 0.3 rad steer at standstill moved the car: {moved}"


def check_rolling_straight_is_an_equilibrium(model: VehicleModel) -> None:
    p = pack(model)
    names = model.state_names
    for speed in (0.0, 2.0, 15.0, 33.0):
        x = model.initial_state(3.0, 4.0, 0.7, speed, p)
        assert x.shape == (model.n_states,) and np.all(np.isfinite(x))
        assert (x[0], x[1], x[2]) == (3.0, 4.0, 0.7) and x[model.state_index("vx")] == speed, "initial_state ignores the pose or speed"
        d = model.derivative(0.0, x, np.array([0.0, speed]), p)
        assert np.all(np.isfinite(d))
        assert math.isclose(d[0], speed * math.cos(0.7), abs_tol=1e-9) and math.isclose(d[1], speed * math.sin(0.7), abs_tol=1e-9), \
            f"the pose does not move along the heading at {speed} m/s"
        lateral = [i for i, n in enumerate(names) if n in ("beta", "vy", "yaw", "yaw_rate", "ay_filtered") or n.startswith("lateral_slip")]
        for i in lateral:
            assert abs(d[i]) < 1e-9, f"{names[i]}' = {d[i]} rolling straight at {speed} m/s"
        ivx = names.index("vx")
        if model.tags.speed_equilibrium_exact:
            assert d[ivx] == 0.0, f"vx' = {d[ivx]} rolling straight at the target {speed} m/s"
        else:
            assert abs(d[ivx]) < 0.5, f"vx' = {d[ivx]} rolling straight at {speed} m/s"


def _yaw_rate(model: VehicleModel, x, u, p) -> float:
    """The yaw rate: the state, or (a kinematic model) the output at the steer angle ``u``."""
    if "yaw_rate" in model.state_names:
        return float(x[model.state_index("yaw_rate")])
    return float(model.outputs(0.0, x, u, p)[OUT_YAW_RATE])


def check_steer_left_turns_left(model: VehicleModel) -> None:
    p = pack(model)
    for speed in (5.0, 20.0):
        x0 = model.initial_state(0.0, 0.0, 0.0, speed, p)
        left, right = np.array([0.03, speed]), np.array([-0.03, speed])
        x = rk4(model, x0, left, p, 1e-3, 500)
        r = _yaw_rate(model, x, left, p)
        assert r > 0.0 and x[STATE_YAW] > 0.0 and x[STATE_Y] > 0.0, f"steering left at {speed} m/s gives yaw rate {r}"
        xr = rk4(model, x0, right, p, 1e-3, 500)
        assert math.isclose(_yaw_rate(model, xr, right, p), -r, rel_tol=1e-6), "left and right turns are not symmetric"


def check_reference_derivative_under_external_load(model: VehicleModel) -> None:
    """Rolling straight, a force F at the CG and a moment M: v_y' = F/m (beta' = F/(m vx)), r' = M/Iz."""
    force, moment, speed = 900.0, -1500.0, 20.0
    assert set(EXTERNAL_SLOTS) <= set(model.param_index), f"the model takes no external load (no {EXTERNAL_SLOTS} slots)"
    p = pack(model)
    p[model.param_index["external_lateral_force"]] = force
    p[model.param_index["external_yaw_moment"]] = moment
    x = model.initial_state(0.0, 0.0, 0.0, speed, p)
    d = model.derivative(0.0, x, np.array([0.0, speed]), p)
    names = model.state_names
    r_dot = d[names.index("yaw_rate")]
    assert math.isclose(r_dot, moment / C_CLASS.yaw_inertia, rel_tol=1e-9), f"r' = {r_dot}, expected M/Iz = {moment / C_CLASS.yaw_inertia}"
    if "vy" in names:
        got, want = d[names.index("vy")], force / C_CLASS.mass
    else:
        got, want = d[names.index("beta")], force / (C_CLASS.mass * speed)
    assert math.isclose(got, want, rel_tol=1e-9), f"lateral derivative {got}, expected {want} from F/m"
    ay = model.outputs(0.0, x, np.array([0.0, speed]), p)[OUTPUT_NAMES.index("ay")]
    assert math.isclose(ay, force / C_CLASS.mass, rel_tol=1e-9), f"output ay = {ay}, expected F/m = {force / C_CLASS.mass}"


def check_no_work_at_import(model: VehicleModel) -> None:
    """Importing a model compiles nothing (numba compiles, or loads its cache, on first call only)."""
    module = model.derivative.__module__
    if module == "__main__":
        return
    info = probe_import(module)
    assert info["compiled"] == {}, f"{module} compiles at import: {info['compiled']}"
    assert info["seconds"] < 10.0, f"importing {module} took {info['seconds']:.1f} s"


MODEL_CHECKS = (
    check_state_layout_declared,
    check_pack,
    check_rhs_pure,
    check_finite_at_zero_speed_and_on_a_grid,
    check_standstill_steer_does_not_move,
    check_rolling_straight_is_an_equilibrium,
    check_steer_left_turns_left,
    check_reference_derivative_under_external_load,
    check_no_work_at_import,
)


def model_checks(model: VehicleModel) -> list[Check]:
    """The checks for ``model``, each named (``rhs_pure``, ``state_layout_declared``...)."""
    return [Check(fn.__name__.removeprefix("check_"), functools.partial(fn, model)) for fn in MODEL_CHECKS]
