"""An exported run passes commonroad-drivability-checker's feasibility and road-boundary checks (issue 25, item 3).

Needs the drivability checker, which imports only beside commonroad-io 2024 (``pip install
'pathfollow[commonroad,drivability]'``; CI: ``.ci/drivability``, its own virtualenv); skipped elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("commonroad_dc.feasibility.feasibility_checker")  # fails to import beside commonroad-io 2026
from commonroad.common.file_reader import CommonRoadFileReader
from commonroad.common.solution import VehicleType
from commonroad_dc.boundary.boundary import create_road_boundary_obstacle
from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import create_collision_object
from commonroad_dc.feasibility.feasibility_checker import trajectory_feasibility
from commonroad_dc.feasibility.vehicle_dynamics import VehicleDynamics

from pathfollow.cli import main

ROAD = Path(__file__).resolve().parents[2] / "tests" / "data" / "commonroad_2018b.xml"  # straight, 3.5 m lanes


def export(tmp_path: Path, *options: str):
    assert main(["run", "--path", str(ROAD), "--lanelet", "1,2,3", "--controller", "stanley", *options, "--out", str(tmp_path / "run")]) == 0
    assert main(["export", str(tmp_path / "run"), "--commonroad", str(tmp_path / "run.xml")]) == 0
    scenario = CommonRoadFileReader(str(tmp_path / "run.xml")).open()[0]
    (car,) = scenario.dynamic_obstacles
    return scenario, car


def boundary_hits(scenario, car) -> list[int]:
    # obb_rectangles: the default 'triangulation' needs the non-free 'triangle' package
    _, boundary = create_road_boundary_obstacle(scenario, method="obb_rectangles")
    steps = [car.initial_state.time_step, *(s.time_step for s in car.prediction.trajectory.state_list)]
    return [k for k in steps if boundary.collide(create_collision_object(car.occupancy_at_time(k).shape))]


def test_a_run_on_the_road_is_feasible_and_within_it(tmp_path):
    scenario, car = export(tmp_path)
    assert scenario.dt == pytest.approx(0.1)
    for model in (VehicleDynamics.KS, VehicleDynamics.ST):  # CommonRoad's BMW 320i, its default car
        feasible, _ = trajectory_feasibility(car.prediction.trajectory, model(VehicleType.BMW_320i), scenario.dt)
        assert feasible, model
    assert boundary_hits(scenario, car) == []


def test_the_checks_can_fail(tmp_path):
    """Negative controls: a car started 1.9 m right of its lane's centre has its body 1.05 m past the road's right edge;
    a 1 m jump in one state is no car's motion."""
    scenario, car = export(tmp_path / "off", "--initial-offset-m", "-1.9")
    assert boundary_hits(scenario, car)
    scenario, car = export(tmp_path / "on")
    states = car.prediction.trajectory.state_list
    states[20].position = states[20].position + np.array([0.0, 1.0])
    feasible, _ = trajectory_feasibility(car.prediction.trajectory, VehicleDynamics.KS(VehicleType.BMW_320i), scenario.dt)
    assert not feasible
