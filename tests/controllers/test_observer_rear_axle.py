"""The ``rear-axle`` sideslip observer (observers/rear_axle.py; paper-notes 5.15): on the linear single-track plant,
which is eq. 1 itself, the rear axle's relation is exact, so the estimate converges on the true sideslip in a
transient (to the filter's discretisation); it starts on the steady state; a held sample moves nothing; the compiled
loop gives the Python update's bits; on the dual-track plant it follows the car's sideslip several times closer
than ``sto``, which overestimates the peak."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pathfollow.controllers.registry import make_controller
from pathfollow.models import design_model as dm
from pathfollow.observers.rear_axle import RearAxleSideslipObserver
from pathfollow.observers.registry import OBSERVERS, make_observer
from pathfollow.params.vehicle import C_CLASS
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import PlantSetup, simulate
from pathfollow.testing import context, measurement


def _weave(speed, length=400.0):
    s = np.linspace(0.0, length, 801)
    return ReferencePath.from_curvature(s, 0.01 * np.sin(2.0 * math.pi * s / 60.0) * np.clip((s - 20.0) / 40.0, 0.0, 1.0), speed)


def test_registered_with_typed_params():
    obs = make_observer("rear-axle", {"time_constant": 0.5})
    assert OBSERVERS["rear-axle"] is RearAxleSideslipObserver and obs.params.time_constant == 0.5


@pytest.mark.parametrize("loop", ["python", "compiled"])
def test_on_eq1_itself_it_follows_the_sideslip_through_a_weave(loop):
    """Linear single-track plant (eq. 1 with Table I's data), a 60 m weave at 80 km/h: after the start the estimate
    is the plant's sideslip within 1.5 % of its peak (0.7 %: the filter's first-order steps at 10 ms; sto 3.1 %)."""
    r = simulate(_weave(80.0 / 3.6), make_controller("lqr"), PlantSetup(model="linear-single-track"), SimConfig(duration=12.0, loop=loop),
                 observer=make_observer("rear-axle"))
    assert r.status == "completed", r.message
    beta, est, t = r["beta"], r["beta_est"], r["t"]
    assert np.max(np.abs(beta)) > 0.01
    assert np.max(np.abs(est - beta)[t > 2.0]) < 0.015 * np.max(np.abs(beta))


def test_it_starts_on_the_rear_axles_steady_state_and_holds_a_lost_sample():
    c = dm.coefficients(C_CLASS)
    obs = make_observer("rear-axle")
    obs.reset(context())
    v, rho = 20.0, 1.0 / 200.0
    m = measurement(t=0.0, vx=v, yaw_rate=v * rho, ay=v * v * rho)
    steady = dm.steady_state(c, v, rho)[0]  # (beta, r, delta) of eq. 1 on the circle
    assert obs.update(m) == pytest.approx(steady, rel=1e-9)
    for k in range(1, 300):  # on the circle it stays there
        b = obs.update(m._replace(t=0.01 * k))
    assert b == pytest.approx(steady, rel=1e-9)
    state = obs._state
    assert obs.update(m._replace(ay=5.0, yaw_rate=0.5)) == b and obs._state == state  # same time stamp: held
    assert all(math.isfinite(obs.update(measurement(t=3.0 + 0.01 * k, vx=0.0, yaw_rate=0.3, ay=1.0))) for k in range(100))


def test_on_the_dual_track_plant_it_follows_the_car_closer_than_sto():
    """ISO 3888-1's line at 80 km/h, dual-track with tyre A, sta-rate under eq. 14: the rear axle's estimate is within
    a third of ``sto``'s rms error, and its peak within 15 % of the car's where ``sto``'s overshoots by 20 % or more."""
    from pathfollow.experiments.case import Case, run_case

    def traced(observer):
        out = run_case(Case(scenario="iso3888-1", scenario_params={"speed_kmh": 80.0}, controller="sta-rate", observer=observer))
        return out.result["beta"], out.result["beta_est"]

    (beta, rear), (_, sto) = traced("rear-axle"), traced("sto")
    rms = lambda e: float(np.sqrt(np.mean(e**2)))  # noqa: E731
    assert rms(rear - beta) < rms(sto - beta) / 3.0
    peak = np.max(np.abs(beta))
    assert abs(np.max(np.abs(rear)) - peak) < 0.15 * peak and np.max(np.abs(sto)) > 1.2 * peak
