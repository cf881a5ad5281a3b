"""A run exported as a CommonRoad trajectory, read back by commonroad-io."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("commonroad")
from commonroad.common.file_reader import CommonRoadFileReader  # noqa: E402

from pathfollow.cli import main  # noqa: E402
from pathfollow.params.vehicle import C_CLASS  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[2] / "tests" / "data" / "commonroad_lanelets.xml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("cr")
    assert main(["run", "--path", str(SCENARIO), "--lanelet", "100,101,102", "--controller", "stanley", "--initial-offset-m", "0.4",
                 "--out", str(root / "run")]) == 0
    return root / "run"


@pytest.fixture(scope="module")
def exported(run_dir):
    assert main(["export", str(run_dir), "--commonroad", str(run_dir.parent / "run.xml"), "--time-step", "control"]) == 0
    return pd.read_csv(run_dir / "trace.csv"), CommonRoadFileReader(str(run_dir.parent / "run.xml")).open()[0]


def occupancy_centre(shape, state) -> tuple[float, float]:
    """The body's centre at a state: commonroad-io 2026's RectObstacleShape or 2024's Rectangle."""
    if hasattr(shape, "compute_occupancy_for_state"):
        occ = shape.compute_occupancy_for_state(state)
        return occ.rect_center.x, occ.rect_center.y
    centre = shape.rotate_translate_local(state.position, state.orientation).center
    return float(centre[0]), float(centre[1])


def test_round_trip_positions_orientation_velocity_time(exported):
    trace, scenario = exported
    assert scenario.dt == pytest.approx(0.01)  # --time-step control: every trace sample
    (car,) = scenario.dynamic_obstacles
    states = [car.initial_state, *car.prediction.trajectory.state_list]
    assert len(states) == len(trace)
    steps = np.array([st.time_step for st in states])
    np.testing.assert_array_equal(steps, np.arange(len(trace)))
    np.testing.assert_allclose(steps * scenario.dt, trace["t"], atol=1e-9)
    pos = np.array([st.position for st in states])
    np.testing.assert_allclose(pos[:, 0], trace["x"], atol=1e-7)
    np.testing.assert_allclose(pos[:, 1], trace["y"], atol=1e-7)
    np.testing.assert_allclose([st.orientation for st in states], trace["yaw"], atol=1e-7)
    np.testing.assert_allclose([st.velocity for st in states], np.hypot(trace["vx"], trace["vy"]), atol=1e-7)
    np.testing.assert_allclose([st.slip_angle for st in states], trace["beta"], atol=1e-7)
    np.testing.assert_allclose([st.yaw_rate for st in states[1:]], trace["yaw_rate"][1:], atol=1e-7)
    assert abs(pos[0, 1] - 0.4) < 1e-6  # the initial offset, to the left of the first lanelet


def test_shape_is_the_car_body_and_map_is_kept(exported):
    _, scenario = exported
    (car,) = scenario.dynamic_obstacles
    shape = car.obstacle_shape
    assert (shape.length, shape.width) == (C_CLASS.length, C_CLASS.width)
    # body from 1.915 m ahead of the CG to 2.345 m behind it: centre 0.215 m behind the CG
    cx, cy = occupancy_centre(shape, car.initial_state)
    front = C_CLASS.cg_to_front_axle + C_CLASS.front_overhang
    # commonroad-io 2024 writes no centre offset for a dynamic obstacle: its body is centred on the CG
    shift = front - 0.5 * C_CLASS.length if hasattr(shape, "compute_occupancy_for_state") else 0.0
    assert math.hypot(cx - (car.initial_state.position[0] + shift), cy - car.initial_state.position[1]) < 1e-9
    assert sorted(la.lanelet_id for la in scenario.lanelet_network.lanelets) == [100, 101, 102, 103]


def test_export_bad_input(tmp_path, capsys):
    assert main(["export", str(tmp_path / "nope"), "--commonroad", str(tmp_path / "a.xml")]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["export", str(tmp_path / "empty"), "--commonroad", str(tmp_path / "a.xml")]) == 2
    assert "metrics.json" in capsys.readouterr().err
    assert not (tmp_path / "a.xml").exists()


def test_a_run_with_trace_parquet_exports_the_same_positions(tmp_path):
    """reproduce keeps traces as trace.parquet: export reads it (0.4.0's delta-coded integers made it exit 2)."""
    from pathfollow.experiments.case import Case, run_case
    from pathfollow.experiments.run_files import write_run
    from pathfollow.sim.config import SimConfig

    output = run_case(Case(scenario="iso3888-1", controller="stanley", sim=SimConfig(duration=3.0)))
    write_run(tmp_path / "run", output, trace_format="parquet")
    assert main(["export", str(tmp_path / "run"), "--commonroad", str(tmp_path / "run.xml"), "--time-step", "control"]) == 0
    scenario = CommonRoadFileReader(str(tmp_path / "run.xml")).open()[0]
    (car,) = scenario.dynamic_obstacles
    pos = np.array([st.position for st in [car.initial_state, *car.prediction.trajectory.state_list]])
    x = output.result.columns["x"]
    assert len(pos) == len(x) and np.max(np.abs(pos[:, 0] - x)) <= 2.0**-15 * np.max(np.abs(x)) + 1e-9  # within trace.parquet's rounding
