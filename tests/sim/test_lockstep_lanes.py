"""``sim.plant_kernel = "lanes"``: a lockstep batch (sim/lockstep_lanes.py) gives each run the results of the same
run alone bit for bit, whatever the batch, its width or its order; against ``"scalar"`` the results agree to
rounding; 'lanes' where it does not apply is a ValidationError naming ``sim.plant_kernel``."""

from __future__ import annotations

import functools
import random
from pathlib import Path

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case
from pathfollow.models import dual_track as D
from pathfollow.models import tyres as T
from pathfollow.models.registry import get_model
from pathfollow.models.tyre_registry import tire_preset
from pathfollow.params.tyres import TIRE_A, TIRE_B
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim import kernel_lanes, lockstep
from pathfollow.sim.config import SimConfig
from pathfollow.sim.lockstep import BatchRun
from pathfollow.controllers.sta_rate.params import LAW_0_4_0
from pathfollow.sim.plant import PlantSetup
from pathfollow.sim.simulator import simulate
from tests.sim.test_lockstep import (
    _assert_same,
    _batch,
    _case_run,
    _straight,
    singles,
)

# the first run in a fresh numba cache compiles the lanes step kernel and a chunk runner and a lanes runner per law: ~85 s
pytestmark = pytest.mark.slow

LANES = SimConfig(loop="auto", plant_kernel="lanes")
EXAMPLE_TIR = str(Path(__file__).resolve().parents[2] / "examples" / "tire_a_mf61.tir")


def _diverging(config: SimConfig, tag: str) -> BatchRun:
    """A car with a yaw inertia of 1e-4 kg m^2 on a path that turns off at 50 m: RK4 blows up mid-period once it steers."""
    x = np.arange(0.0, 200.0, 1.0)
    y = np.where(x < 50.0, 0.0, 0.05 * (x - 50.0))
    return BatchRun(ReferencePath.from_waypoints(x, y, np.full_like(x, 20.0 / 3.6)), make_controller("stanley"),
                    PlantSetup(vehicle=C_CLASS.replace(yaw_inertia=1e-4)), config, tag=tag)


def _mix() -> list[BatchRun]:
    """test_lockstep's mix on the lanes plant (fresh runs: a controller holds its run's state), three laws only:
    sta-rate with the observer, stanley, lqr with the true sideslip (each combination compiles its own runner)."""
    dlc = functools.partial(Case, scenario="dlc-120", sim=LANES)
    return [
        _case_run(dlc(controller="sta-rate"), "completed"),
        _case_run(dlc(controller="sta-rate", gains={"lam": 3.0, "c": 6.0, "k1": 20.0, **LAW_0_4_0}), "off-path"),
        _case_run(dlc(controller="sta-rate", vehicle=Case().vehicle.replace(friction=0.6), tire="B"), "low-mu"),
        _case_run(dlc(controller="sta-rate", sim=LANES.replace(duration=2.5)), "duration"),
        _straight((20.0, 0.0), LANES.replace(stall_time=3.0), "stall"),
        _straight((20.0, 20.0), LANES.replace(max_time=4.0), "max-time"),
        _straight((20.0, 20.0), LANES.replace(initial_offset=2.5), "initial-off-path"),
        _diverging(LANES, "diverged"),
        _case_run(dlc(controller="lqr", sim=LANES.replace(use_true_beta=True)), "lqr"),
        _case_run(dlc(controller="stanley", faults=("sensor-bias",)), "faults"),  # runs alone (faults: the Python loop)
    ]


STATUS = {"completed": "completed", "off-path": "off-path", "duration": "completed", "stall": "timeout", "max-time": "timeout",
          "initial-off-path": "off-path", "diverged": "diverged"}


@functools.cache
def _single() -> dict:
    """Each run of the mix alone through simulate() with the same (lanes) config: the truth."""
    return singles(_mix())


def test_the_mix_ends_every_way_at_different_times():
    truth = _single()
    for tag, status in STATUS.items():
        assert truth[tag][0].status == status, (tag, truth[tag][0].message)
    assert truth["diverged"][0].sim_time_s > 3.0  # (mid-run: once it steers into the turn)
    assert len({r.n_samples for r, _ in truth.values()}) >= 8


@pytest.mark.parametrize("lanes, seed", [(1, None), (3, 1), (8, 2), (16, 3), (3, 4), (8, 5)])
def test_a_lanes_batch_gives_each_run_its_single_run_results_bit_for_bit(monkeypatch, lanes, seed):
    truth = _single()
    used = []
    runner = lockstep.lanes_runner
    monkeypatch.setattr(lockstep, "lanes_runner", lambda *a: used.append(a) or runner(*a))
    items = _mix()
    if seed is not None:
        random.Random(seed).shuffle(items)
    got = _batch(items, lanes=lanes)
    assert set(got) == set(truth)
    assert len(used) >= 3 and all(lockstep.is_lanes_step(a[0]) for a in used)  # the batches ran on the lanes runner
    for tag, (single, state) in truth.items():
        _assert_same(got[tag][0], single, tag)
        assert got[tag][1] == state, tag  # the controller's and observer's final state handed back


def test_lanes_agree_with_scalar_on_dlc():
    lanes = _single()["completed"][0]
    item = _case_run(Case(scenario="dlc-120", controller="sta-rate", sim=LANES.replace(plant_kernel="scalar")), "scalar")
    assert item.observer is not None
    scalar = simulate(item.path, item.controller, item.plant, item.config, observer=item.observer, nominal_vehicle=item.nominal_vehicle)
    assert (lanes.status, lanes.n_samples) == (scalar.status, scalar.n_samples) == ("completed", lanes.n_samples)
    assert list(lanes.columns) == list(scalar.columns)
    e_lanes, e_scalar = lanes.columns["lateral_error"], scalar.columns["lateral_error"]
    assert abs(np.max(np.abs(e_lanes)) - np.max(np.abs(e_scalar))) <= 1e-9 and np.max(np.abs(e_lanes - e_scalar)) <= 1e-9
    for name in lanes.columns:
        if name != "step_time_us":
            a, b = lanes.columns[name], scalar.columns[name]
            assert np.max(np.abs(a - b)) <= 1e-9 * (1.0 + np.max(np.abs(b))), name
    assert not all(np.array_equal(lanes.columns[n], scalar.columns[n]) for n in ("x", "vy", "yaw_rate"))  # (two kernels indeed)


def test_resolve():
    p = D.pack(C_CLASS, TIRE_A)
    dual = get_model("dual-track")
    assert kernel_lanes.resolve(dual, "rk4-exact-actuator", p, "auto") == "lanes"
    assert kernel_lanes.resolve(dual, "rk4-exact-actuator", p, "lanes") == "lanes"
    assert kernel_lanes.resolve(dual, "rk4-exact-actuator", D.pack(C_CLASS, TIRE_B), "lanes") == "lanes"
    assert kernel_lanes.resolve(dual, "rk4-exact-actuator", p, "scalar") == "scalar"
    wide = p.copy()
    wide[D.P_TIRE_REAR + T.T_LAT_SHAPE] = 3.2
    single = get_model("nonlinear-single-track")
    mf61 = get_model("dual-track+mf61")
    cases = [(single, "rk4-exact-actuator", PlantSetup(model="nonlinear-single-track").pack(), "nonlinear-single-track"),
             (mf61, "rk4-exact-actuator", mf61.pack(C_CLASS, tire_preset(EXAMPLE_TIR), 1.0), "dual-track+mf61"),
             (dual, "rk4", p, "rk4"), (dual, "euler", p, "euler"), (dual, "rk4-exact-actuator", wide, "shape factors")]
    for model, integrator, params, why in cases:
        with pytest.raises(ValidationError, match="sim.plant_kernel") as err:
            kernel_lanes.resolve(model, integrator, params, "lanes")
        assert err.value.field == "sim.plant_kernel" and err.value.value == "lanes" and why in str(err.value), why
        assert kernel_lanes.resolve(model, integrator, params, "auto") == "scalar", why
        assert kernel_lanes.resolve(model, integrator, params, "scalar") == "scalar", why


def test_a_run_asking_lanes_where_they_do_not_apply_is_refused_before_it_starts():
    item = _straight((20.0, 20.0), LANES, "x")
    for plant, config in ((PlantSetup(model="nonlinear-single-track"), LANES), (PlantSetup(), LANES.replace(integrator="rk4"))):
        with pytest.raises(ValidationError, match="sim.plant_kernel"):
            simulate(item.path, make_controller("stanley"), plant, config)


def test_plant_kernel_is_validated():
    with pytest.raises(ValidationError, match="plant_kernel") as err:
        SimConfig(plant_kernel="bogus")
    assert err.value.field == "sim.plant_kernel" and err.value.value == "bogus"
    for ok in ("scalar", "lanes", "auto"):
        assert SimConfig(plant_kernel=ok).plant_kernel == ok
