"""The compiled loop (sim.loop = "compiled") gives the Python loop's trace bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.base import ControlContext, Measurement
from pathfollow.controllers.registry import make_controller
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.observers.sideslip import compiled_update, make_observer
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim import kernel as K
from pathfollow.jit import compiled
from pathfollow.sim.compiled_loop import ticks_per_us
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import simulate


def _run(case: Case, loop: str):
    r = resolve(Case(**{**case.__dict__, "sim": case.sim.replace(loop=loop)}))
    return simulate(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle, faults=list(r.faults))


def _assert_same(a, b):
    assert a.status == b.status and a.message == b.message
    assert set(a.columns) == set(b.columns)
    for name in a.columns:
        if name == "step_time_us":  # the one column that differs: what is timed
            continue
        assert np.array_equal(a.columns[name], b.columns[name], equal_nan=True), name


COMPILED = ("sta-rate", "sta", "sta-literal", "smc", "stanley", "lqr")  # the registered controllers with a compiled law


@pytest.mark.parametrize("controller, scenario, extra", [
    ("sta-rate", "dlc-120", {}),
    ("sta-rate", "dlc-120", {"sim": SimConfig(use_true_beta=True)}),
    ("sta-rate", "dlc-120", {"tire": "B", "sim": SimConfig(initial_offset=1.0)}),
    ("sta-rate", "iso3888-1", {"plant": "linear-single-track"}),
    ("sta-rate", "dlc-120", {"gains": {"lam": 3.0, "c": 6.0, "k1": 20.0}}),  # leaves the path: an end condition other than the end
    ("sta-rate", "dlc-120", {"gains": {"understeer_estimation": True}}),  # the estimator's state goes through the loop too
    ("sta-rate", "slalom", {"gains": {"understeer_estimation": True, "estimator_min_ay": 0.5}, "tire": "B"}),
    ("sta-rate", "curvy", {"gains": {"filter_time_ay": 0.02, "filter_time_error": 0.05}}),  # the measurement filter's state too
    ("sta-rate", "iso3888-1", {"gains": {"horizon_curvature": True}}),  # the curvature read at the horizon point
    ("sta-rate", "dlc-120", {"vehicle": C_CLASS.replace(steering_time_constant=0.1)}),  # the lag estimate and its compensation
    ("sta", "dlc-120", {}),  # spins
    ("sta-literal", "iso3888-1", {}),
    ("smc", "dlc-120", {"sim": SimConfig(initial_offset=0.5)}),
    ("smc", "slalom", {"gains": {"boundary_layer": 0.2}}),
    ("stanley", "dlc-120", {}),
    ("stanley", "iso3888-1", {"gains": {"yaw_rate_gain": 0.1}, "observer": None}),
    ("lqr", "dlc-120", {}),
    ("lqr", "slalom", {"gains": {"feedforward": False}, "sim": SimConfig(initial_offset=0.5)}),
])
def test_compiled_loop_repeats_the_python_loop_bit_for_bit(controller, scenario, extra):
    case = Case(scenario=scenario, controller=controller, **extra)
    py, cc = _run(case, "python"), _run(case, "compiled")
    _assert_same(py, cc)
    assert np.all(cc["step_time_us"] >= 0.0) and float(np.median(cc["step_time_us"])) < 50.0


@pytest.mark.slow
def test_compiled_loop_across_trace_chunks_and_a_closed_path():
    """handling: 13,900 samples, over three 4,096-sample chunks, on a closed path (progress wraps)."""
    case = Case(scenario="handling", controller="sta-rate")
    py, cc = _run(case, "python"), _run(case, "compiled")
    assert py["t"].size > 3 * 4096
    _assert_same(py, cc)


def test_compiled_loop_hands_the_final_state_back():
    case = Case(scenario="dlc-120", controller="sta-rate")
    r1, r2 = resolve(case), resolve(Case(scenario="dlc-120", controller="sta-rate", sim=SimConfig(loop="compiled")))
    simulate(r1.path, r1.controller, r1.plant, r1.case.sim, observer=r1.observer)
    simulate(r2.path, r2.controller, r2.plant, r2.case.sim, observer=r2.observer)
    assert np.array_equal(r1.controller._state, r2.controller._state) and r1.controller.diagnostics() == r2.controller.diagnostics()
    assert r1.observer.state == r2.observer.state


def test_compiled_is_an_error_before_the_run_where_it_cannot_run():
    with pytest.raises(ValidationError, match="sim.loop.*faults run in Python"):
        resolve(Case(scenario="dlc-120", controller="sta-rate", faults=("sensor-noise",), sim=SimConfig(loop="compiled")))
    with pytest.raises(ValidationError, match="sim.loop.*'mpc'"):
        resolve(Case(scenario="dlc-120", controller="mpc", sim=SimConfig(loop="compiled")))
    with pytest.raises(ValidationError, match="sim.loop"):
        SimConfig(loop="fast")


def test_auto_falls_back_to_python_and_gives_the_same_results():
    for case in (Case(scenario="dlc-120", controller="pure-pursuit", sim=SimConfig(loop="auto")),
                 Case(scenario="dlc-120", controller="sta-rate", faults=("sensor-noise",), sim=SimConfig(loop="auto"))):
        a = run_case(case)
        b = run_case(Case(**{**case.__dict__, "sim": case.sim.replace(loop="python")}))
        _assert_same(a.result, b.result)


def _measurements(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for k in range(n):
        fields = rng.normal(0.0, 1.0, len(Measurement._fields))
        m = Measurement(*map(float, fields))
        yield m._replace(t=0.01 * k, vx=float(abs(rng.normal(20.0, 12.0))), steer=float(rng.normal(0.0, 0.2)), s=float(abs(rng.normal(50.0, 40.0))))


@pytest.mark.parametrize("controller, gains", [(name, {}) for name in COMPILED] + [("sta-rate", {"understeer_estimation": True, "estimator_min_ay": 0.1}),
                                                                                  ("sta-rate", {"filter_time_ay": 0.02, "filter_time_error": 0.05})])
def test_compiled_law_and_observer_equal_their_python_objects_sample_by_sample(controller, gains):
    """Random measurements (speeds 0-60 m/s, steer beyond the angle limit, NaN and a held sample included)."""
    path = resolve(Case(scenario="dlc-120", controller="sta-rate")).path
    context = ControlContext(path=path, vehicle=C_CLASS, control_dt=0.01)
    ctl, obs = make_controller(controller, gains), make_observer("sto")
    ctl.reset(context)
    obs.reset(context)
    law = ctl.compiled()
    update, oparams, ostate, _ = obs.compiled()
    law_c, update_c = compiled(law.compute), compiled(update)
    diag = np.zeros(len(ctl.diagnostic_names))
    samples = list(_measurements(300))
    samples[100] = samples[100]._replace(ay=math.nan)
    samples[150] = samples[150]._replace(vx=math.nan, lateral_error=math.nan)
    samples[200] = samples[200]._replace(t=samples[199].t)  # held: the observer keeps its estimate
    for m in samples:
        vector = np.zeros(K.N_OBS)
        vector[: len(m)] = m
        beta_py = obs.update(m)
        beta_c = update_c(vector, ostate, oparams)
        assert beta_py == beta_c or (math.isnan(beta_py) and math.isnan(beta_c))
        m = m._replace(beta=beta_py)
        cmd_py = ctl.compute(m)
        cmd_c = law_c(vector, beta_c, law.state, law.params, law.tables[0], law.tables[1], diag)
        assert cmd_py == cmd_c
        assert np.array_equal(np.array(ctl.diagnostics()), diag, equal_nan=True)
        own = getattr(ctl, "_state", None)  # sta-rate: the integral and the estimator's state
        if own is not None:
            assert np.array_equal(law.state, own, equal_nan=True)
        else:
            assert float(law.state[0]) == getattr(ctl, "_w", 0.0)


def test_compiled_update_is_the_python_function_compiled():
    assert compiled(compiled_update).py_func.__code__ is compiled_update.__code__


def test_cycle_counter_calibrates():
    ticks = ticks_per_us()
    assert math.isnan(ticks) or 10.0 < ticks < 10_000.0  # 10 MHz .. 10 GHz


def test_the_loop_is_recorded_but_not_part_of_the_case_key():
    a = Case(scenario="dlc-120", controller="sta-rate")
    b = Case(scenario="dlc-120", controller="sta-rate", sim=SimConfig(loop="compiled"))
    assert a.key() == b.key() and a.to_dict()["sim"]["loop"] == "python" and b.to_dict()["sim"]["loop"] == "compiled"
    assert Case(scenario="dlc-120", controller="sta-rate", sim=SimConfig(seed=1)).key() != a.key()


def test_every_registered_controller_says_whether_it_compiles():
    from pathfollow.controllers.registry import CONTROLLERS

    compiled_ones = sorted(name for name in CONTROLLERS if make_controller(name).compiled_unavailable() is None)
    assert compiled_ones == sorted(COMPILED)
