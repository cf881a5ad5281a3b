"""Convergence order of the plant integration on the dual-track plant, against an independent solver.

The truth is scipy's DOP853 at rtol = atol = 1e-13 on the same right-hand side with the input as an
exact function of time; the observed order of a fixed-step method is log2(e(h) / e(h/2)) over h, h/2, h/4.

- RK4 on a smooth manoeuvre (a sinusoidal steer evaluated at each stage's time): order 4.
- A rate-limited steering ramp through the simulator's actuator loop: ``rk4`` steps the actuator once
  per plant step and holds it (a staircase: order 1, the error docs/plant-step.md measures);
  ``rk4-exact-actuator`` feeds RK4 the continuous ramp at each stage time: order 4.
- :func:`actuator_exact` against the limit of the per-step actuator (eq. 14) at a microsecond step.
"""

import math

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp

from pathfollow.models import dual_track
from pathfollow.models.registry import get_model
from pathfollow.sim.integrators import actuator_exact, make_advance_model, make_rk4, steering_actuator
from pathfollow.sim.plant import PlantSetup

SPEED = 20.0  # m/s
STEER_AMPLITUDE = 0.03  # rad
STEER_OMEGA = 2.0 * math.pi * 0.8  # rad/s
T_END = 1.0  # s
_DERIVATIVE = dual_track.derivative


def _make_sine_steer():
    # made in a function: numba keeps it out of the disk cache (a cached copy would name this
    # module as one import mode spelt it, and another mode could not load it)
    @njit
    def sine_steer(t, x, u, p):
        # u = [amplitude, speed target, omega]: the steer a smooth function of time inside the step
        v = np.empty(2)
        v[0] = u[0] * math.sin(u[2] * t)
        v[1] = u[1]
        return _DERIVATIVE(t, x, v, p)

    return sine_steer


_sine_steer = _make_sine_steer()


def _truth(rhs, x0, t_end):
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-13, atol=1e-13)
    assert sol.success
    return sol.y[:, -1]


def _orders(errors):
    return [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]


@pytest.fixture(scope="module")
def plant():
    model = get_model("dual-track")
    p = PlantSetup(model="dual-track").pack()
    return model, p, model.initial_state(0.0, 0.0, 0.0, SPEED, p)


def test_rk4_global_error_is_fourth_order_on_a_smooth_manoeuvre(plant):
    model, p, x0 = plant
    u = np.array([STEER_AMPLITUDE, SPEED, STEER_OMEGA])
    truth = _truth(lambda t, x: _sine_steer(t, x, u, p), x0, T_END)
    step = make_rk4(_sine_steer)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        x = x0.copy()
        for k in range(int(round(T_END / dt))):
            x = step(k * dt, x, u, p, dt)
        errors.append(np.max(np.abs(x - truth)))
    # the manoeuvre is not trivial: the car has turned and the tyres slip
    assert abs(truth[dual_track.S_YAW]) > 0.01 and abs(truth[dual_track.S_VY]) > 1e-3
    orders = _orders(errors)
    assert all(3.5 <= o <= 4.5 for o in orders), (errors, orders)


RAMP_RATE = 0.1  # rad/s: the rate limit, reached from the first step on
RAMP_TARGET = 0.2  # rad: far enough that the ramp does not end within RAMP_T (no corner)
RAMP_T = 0.5  # s


def _ramp_errors(integrator, plant, dts=(4e-3, 2e-3, 1e-3)):
    model, p, x0 = plant
    truth = _truth(lambda t, x: model.derivative(t, x, np.array([RAMP_RATE * t, SPEED]), p), x0, RAMP_T)
    advance = make_advance_model(model, integrator)
    errors = []
    for dt in dts:
        x = x0.copy()
        # one control period holding the command: n plant steps through the actuator
        t, steer, ok = advance(0.0, x, 0.0, RAMP_TARGET, SPEED, int(round(RAMP_T / dt)), dt, p, 0.35, RAMP_RATE, 0.0)
        assert ok and math.isclose(t, RAMP_T, rel_tol=1e-12)
        assert math.isclose(steer, RAMP_RATE * RAMP_T, rel_tol=1e-9)  # the applied angle at the end: the ramp's, in both
        errors.append(np.max(np.abs(x - truth)))
    return errors


def test_staircase_actuator_is_first_order_on_a_rate_limited_ramp(plant):
    orders = _orders(_ramp_errors("rk4", plant))
    assert all(0.8 <= o <= 1.2 for o in orders), orders


def test_exact_actuator_restores_fourth_order_on_a_rate_limited_ramp(plant):
    errors = _ramp_errors("rk4-exact-actuator", plant)
    orders = _orders(errors)
    assert all(3.5 <= o <= 4.5 for o in orders), (errors, orders)
    # and far below the staircase at the simulator's default 1 ms step
    assert errors[-1] < 1e-3 * _ramp_errors("rk4", plant, dts=(1e-3,))[0]


@pytest.mark.parametrize("tau", [0.0, 0.03, 0.1])
@pytest.mark.parametrize("steer0, command", [(0.0, 0.3), (0.1, -0.5), (0.05, 0.052)])
def test_actuator_exact_is_the_limit_of_the_per_step_actuator(tau, steer0, command):
    max_angle, max_rate, h = 0.349, 0.4363, 1e-6
    steer = steer0
    for k in range(1, 400_001):  # 0.4 s at 1 us: the per-step actuator converges to the continuous one at O(h)
        steer = steering_actuator(steer, command, h, max_angle, max_rate, tau)
        if k % 50_000 == 0:
            exact = actuator_exact(steer0, min(max(command, -max_angle), max_angle), k * h, max_angle, max_rate, tau)
            assert abs(exact - steer) <= 5 * max_rate * h + 1e-12, (k * h, exact, steer)


def test_actuator_exact_holds_without_rate_and_stays_in_limits():
    assert actuator_exact(0.1, 0.3, 0.5, 0.349, 0.0, 0.0) == 0.1  # the 'stuck' fault: no rate, the angle stays
    assert actuator_exact(0.3, 0.349, 10.0, 0.349, 1.0, 0.05) <= 0.349
    assert actuator_exact(0.0, 0.2, 10.0, 0.349, 0.4363, 0.0) == 0.2  # reached: exactly the target


def test_exact_actuator_matches_rk4_on_every_native_model_when_the_actuator_rests():
    # the angle already at the command: both integrators take the same RK4 steps, model by model
    # (each model's own right-hand side: compiled code of one model must never serve another)
    from pathfollow.models.registry import model_names

    for name in model_names():
        model = get_model(name)
        p = PlantSetup(model=name).pack()
        x0 = model.initial_state(0.0, 0.0, 0.0, SPEED, p)
        if model.tags.kinematic:  # no lateral state: a speed transient instead
            x0[model.state_index("vx")] = 0.5 * SPEED
        else:
            x0[4] = 0.3  # vy: a transient, so the state moves
        results = []
        for integrator in ("rk4", "rk4-exact-actuator"):
            x = x0.copy()
            make_advance_model(model, integrator)(0.0, x, 0.05, 0.05, SPEED, 50, 1e-3, p, 0.35, 0.4363, 0.0)
            results.append(x)
        assert np.allclose(results[0], results[1], rtol=1e-12, atol=1e-12), name
        assert np.max(np.abs(results[0] - x0)) > 1e-3, name


def test_every_door_names_the_same_integrators_and_default():
    """The integrator names are declared beside SimConfig (no numba there) and spelt again as the CLI's choices
    (case_fields: the CLI builds its parser without importing sim); this holds them to each other."""
    from pathfollow.experiments.case_fields import BY_KEY
    from pathfollow.sim import integrators
    from pathfollow.sim.config import DEFAULT_INTEGRATOR, INTEGRATORS, SimConfig

    field = BY_KEY["sim.integrator"]
    assert set(field.cli["choices"]) == set(INTEGRATORS) == set(integrators.INTEGRATORS)
    assert field.default == DEFAULT_INTEGRATOR == SimConfig().integrator == integrators.EXACT_ACTUATOR
