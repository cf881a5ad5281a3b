"""The external-plant hook: a Python derivative stepped by the simulator with our actuator and speed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import ConstantSteer, ConstantSteerParams
from pathfollow.models.external import ExternalModel, ExternalPlant, PlantLimit
from pathfollow.models.registry import EXTERNAL_MODELS, get_model
from pathfollow.params.vehicle import VehicleParams
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import STATUSES, TRACE_COLUMNS, PlantSetup, simulate

WHEELBASE = 2.5


class Kinematic(ExternalPlant):
    """Kinematic bicycle at the rear axle; dv/dt = the acceleration input (our speed loop closes around it)."""

    drive_input = "acceleration"

    def __init__(self, fail=None):
        self.fail = fail

    def derivative(self, t, x, steer, accel):
        if self.fail == "divide" and t > 0.5:
            return 1.0 / 0.0
        if self.fail == "nan" and t > 0.5:
            return [math.nan] * 4
        v, yaw = x[3], x[2]
        return [v * math.cos(yaw), v * math.sin(yaw), v * math.tan(steer) / WHEELBASE, accel]

    def forward_speed(self, x):
        return x[3]

    def start(self, x, y, yaw, speed):
        return np.array([x, y, yaw, speed])

    def outputs(self, t, x, steer, accel):
        v = x[3]
        r = v * math.tan(steer) / WHEELBASE
        return (x[0], x[1], x[2], v, 0.0, r, 0.0, v * r, accel)

    def check(self, t, x):
        if self.fail == "limit" and t > 0.3:
            raise PlantLimit("test-limit", "a guard of the plant")


@pytest.fixture
def kinematic():
    made = {}

    def register(fail=None):
        name = f"test-kinematic-{fail}"
        EXTERNAL_MODELS.register(name, ExternalModel(name, "test", ("x", "y", "yaw", "v"), lambda setup: Kinematic(fail)))
        made[name] = True
        return name

    yield register
    for name in made:
        EXTERNAL_MODELS.unregister(name)


def _straight(speed, length=400.0):
    return ReferencePath.from_curvature(np.array([0.0, length]), np.zeros(2), speed)


def test_kinematic_plant_closed_form_yaw_rate_and_actuator_limits(kinematic):
    name = kinematic()
    # a 30 deg command: the actuator caps it at 20 deg and ramps it at 25 deg/s (eq. 14)
    r = simulate(_straight(10.0), ConstantSteer(ConstantSteerParams(steer=math.radians(30.0))), PlantSetup(model=name), SimConfig(duration=2.0, max_lateral_error=1e6, max_sideslip=1.0))
    assert r.status == "completed"
    assert tuple(r.columns)[: len(TRACE_COLUMNS)] == TRACE_COLUMNS
    steer = r["steer"]
    assert np.max(steer) == pytest.approx(math.radians(20.0), abs=1e-12)
    rate = np.diff(steer) / np.diff(r["t"])
    assert np.max(rate) == pytest.approx(math.radians(25.0), rel=1e-9)
    # steady state: r = v*tan(delta)/L, v held by our speed loop
    tail = r["t"] > 1.5
    assert np.allclose(r["yaw_rate"][tail], 10.0 * math.tan(math.radians(20.0)) / WHEELBASE, rtol=1e-6)


def test_speed_loop_brings_an_acceleration_plant_to_the_target(kinematic):
    name = kinematic()
    r = simulate(_straight(20.0, 2000.0), ConstantSteer(), PlantSetup(model=name), SimConfig(duration=40.0, initial_speed=15.0))
    assert r.status == "completed"
    # the PI loop's drive limit (2.5 m/s^2) bounds the acceleration, then the speed settles at the target
    assert np.max(np.diff(r["vx"]) / 0.01) <= 2.5 + 1e-9
    assert r["vx"][-1] == pytest.approx(20.0, abs=0.02)


def test_rk4_order_on_the_python_path(kinematic):
    """Halving plant_dt cuts the end-position error of the turning car ~16x (RK4), against the exact circle."""
    name = kinematic()
    steer = math.radians(20.0)
    errors = []
    for dt in (0.01, 0.005):
        cfg = SimConfig(plant_dt=dt, control_dt=0.01, duration=2.0, max_lateral_error=1e6, max_sideslip=1.0)
        # a rate limit this large applies the angle within the first plant step: the exact path is a circle.
        # 1000 rad/s is outside the physical range (issue 29: 1000 deg/s at most), set past the check on purpose
        vehicle = VehicleParams()
        object.__setattr__(vehicle, "max_steer_rate", 1e3)
        plant = PlantSetup(model=name, vehicle=vehicle)
        r = simulate(_straight(20.0), ConstantSteer(ConstantSteerParams(steer=steer)), plant, cfg)
        radius = WHEELBASE / math.tan(steer)
        yaw = 20.0 * r["t"][-1] / radius
        errors.append(abs(r["x"][-1] - radius * math.sin(yaw)) + abs(r["y"][-1] - radius * (1.0 - math.cos(yaw))))
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.25)


@pytest.mark.parametrize("fail, status, words", [
    ("limit", "plant-limit", "test-limit: a guard of the plant at t=0.3"),
    ("divide", "plant-limit", "ZeroDivisionError in the plant"),
    ("nan", "diverged", "non-finite plant state"),
])
def test_plant_failures_are_statuses(kinematic, fail, status, words):
    name = kinematic(fail)
    r = simulate(_straight(10.0), ConstantSteer(), PlantSetup(model=name), SimConfig(duration=2.0))
    assert r.status == status and status in STATUSES
    assert words in r.message
    assert r["t"][-1] < 0.6


def test_unknown_plant_lists_the_external_ones():
    from pathfollow.errors import ValidationError

    with pytest.raises(ValidationError) as err:
        get_model("no-such-plant")
    assert "commonroad-mb" in str(err.value) and "fmu:FILE.fmu" in str(err.value)


def test_parameter_faults_are_refused_for_external_plants():
    from pathfollow.errors import ValidationError
    from pathfollow.experiments.case import Case, resolve

    with pytest.raises(ValidationError) as err:
        resolve(Case(scenario="straight", controller="stanley", plant="commonroad-mb", faults=("mu-step",)))
    assert err.value.field == "--fault" and err.value.value == "mu-step"
    resolve(Case(scenario="straight", controller="stanley", plant="commonroad-mb", faults=("stuck",)))  # an actuator fault is fine


def test_batch_of_external_plant_cases_runs_in_workers():
    """run_cases precompiles each case's plant first: an external one has nothing to compile."""
    from pathfollow.experiments.case import Case
    from pathfollow.experiments.executor import run_cases
    from pathfollow.sim.config import SimConfig as Sim

    cases = [Case(scenario="straight", controller="stanley", plant=p, sim=Sim(duration=0.5)) for p in ("commonroad-mb", "dual-track")]
    out = run_cases(cases, workers=2)
    assert [o.result.status for o in out] == ["completed", "completed"]
