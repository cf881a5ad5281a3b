import math

import pytest

from pathfollow.errors import ValidationError
from pathfollow.params.vehicle import C_CLASS, VehicleParams, vehicle_preset
from pathfollow.sim.config import SimConfig


def test_c_class_is_table_one():
    v = vehicle_preset("c-class")
    assert (v.mass, v.friction, v.cornering_stiffness_front, v.cornering_stiffness_rear) == (1270.0, 0.85, 25750.0, 34950.0)
    assert (v.cg_to_front_axle, v.cg_to_rear_axle, v.yaw_inertia) == (1.015, 1.895, 1536.7)
    assert math.isclose(v.max_steer_angle, math.radians(20))
    assert math.isclose(v.max_steer_rate, math.radians(25))


@pytest.mark.parametrize(
    "field,value",
    [("mass", 0.0), ("mass", -5.0), ("yaw_inertia", float("nan")), ("cornering_stiffness_front", -1.0),
     ("cg_to_front_axle", 0.0), ("friction", 0.0), ("friction", 1.6), ("max_steer_angle", 0.0), ("max_steer_rate", -1.0),
     ("wheel_radius", float("inf"))],
)
def test_invalid_vehicle_value_names_field(field, value):
    with pytest.raises(ValidationError) as err:
        C_CLASS.replace(**{field: value})
    assert f"vehicle.{field}" in str(err.value)


def test_unknown_parameter_is_an_error():
    with pytest.raises(ValidationError, match="vehicle.mas"):
        C_CLASS.replace(mas=1000.0)


def test_params_are_frozen_and_documented():
    with pytest.raises(Exception):
        C_CLASS.mass = 5.0  # type: ignore[misc]
    for entry in VehicleParams.describe():
        assert entry["unit"], entry["name"]
        assert entry["doc"], entry["name"]


@pytest.mark.parametrize(
    "changes,field",
    [({"control_dt": 0.0005}, "sim.control_dt"), ({"control_dt": 0.0105}, "sim.control_dt"), ({"plant_dt": 0.0}, "sim.plant_dt"),
     ({"seed": -1}, "sim.seed"), ({"initial_heading": 2.0}, "sim.initial_heading")],
)
def test_sim_config_validation(changes, field):
    with pytest.raises(ValidationError, match=field):
        SimConfig(**changes)


def test_replace_checks_what_it_changes_and_equals_a_fresh_construction():
    """replace() checks only the changed fields and then the cross-field checks (the rest were checked when
    the object was made): the copy equals the object built from scratch, coerced the same way."""
    import dataclasses

    import numpy as np

    sim = SimConfig()
    new = sim.replace(initial_offset=np.float32(0.25), seed=3, control_dt=0.02)
    fresh = SimConfig(**{**dataclasses.asdict(sim), "initial_offset": 0.25, "seed": 3, "control_dt": 0.02})
    assert new == fresh and type(new.initial_offset) is float and new is not sim and sim.initial_offset == SimConfig().initial_offset
    assert C_CLASS.replace(mass=1500) == VehicleParams(**{**dataclasses.asdict(C_CLASS), "mass": 1500.0})
    assert type(C_CLASS.replace(mass=1500).mass) is float
    with pytest.raises(ValidationError, match="sim.control_dt"):  # a cross-field check (a whole multiple of plant_dt)
        sim.replace(control_dt=0.0105)
    with pytest.raises(ValidationError, match="sim.initial_heading"):
        sim.replace(initial_heading=2.0)
    assert sim == SimConfig()  # a refused replace leaves the original as it was
