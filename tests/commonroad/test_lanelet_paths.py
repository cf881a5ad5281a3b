"""Reference paths from CommonRoad lanelets: centre-line geometry, connectivity, speed limits."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("commonroad")
from pathfollow.cli import main  # noqa: E402
from pathfollow.errors import ValidationError  # noqa: E402
from pathfollow.experiments.case import Case, build_path_and_cones  # noqa: E402
from pathfollow.paths.commonroad import lanelet_path, read_lanelet_network  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "tests" / "data" / "commonroad_lanelets.xml"
RADIUS, ARC = 80.0, math.radians(45.0)
KMH = 3.6


@pytest.fixture(scope="module")
def network():
    return read_lanelet_network(SCENARIO)


@pytest.fixture(scope="module")
def path():
    return lanelet_path(SCENARIO, [100, 101, 102])


def test_committed_scenario_is_what_the_script_writes(tmp_path, network):
    spec = importlib.util.spec_from_file_location("make_lanelet_scenario", ROOT / "examples" / "commonroad" / "make_lanelet_scenario.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(tmp_path / "s.xml")
    fresh = read_lanelet_network(tmp_path / "s.xml")
    for lanelet in network.lanelets:
        other = fresh.find_lanelet_by_id(lanelet.lanelet_id)
        np.testing.assert_array_equal(lanelet.center_vertices, other.center_vertices)
        assert lanelet.successor == other.successor and lanelet.traffic_signs == other.traffic_signs


def test_centre_line_passes_through_every_vertex(path, network):
    vertices = np.vstack([network.find_lanelet_by_id(i).center_vertices for i in (100, 101, 102)])
    for x, y in vertices:
        assert abs(path.project(x, y).lateral_error) < 1e-3
    # published geometry of the lanelets: 60 m straight, 45 deg of radius 80 m, 50 m straight
    assert path.length == pytest.approx(60.0 + RADIUS * ARC + 50.0, abs=0.02)
    assert path.heading_at(30.0) == pytest.approx(0.0, abs=1e-3)
    assert path.heading_at(path.length - 10.0) == pytest.approx(ARC, abs=1e-3)
    s_mid = 60.0 + 0.5 * RADIUS * ARC
    assert path.curvature_at(s_mid) == pytest.approx(1.0 / RADIUS, rel=2e-3)
    x, y = path.position(s_mid)
    centre = (60.0, RADIUS)
    assert math.hypot(x - centre[0], y - centre[1]) == pytest.approx(RADIUS, abs=1e-3)


def test_speed_profile_is_the_lanelet_limits(path):
    s = path.s
    on_100, on_101, on_102 = s < 60.0, (s > 60.0) & (s < 60.0 + RADIUS * ARC), s > 60.0 + RADIUS * ARC
    assert path.speed_at(30.0) == pytest.approx(70.0 / KMH, rel=1e-4)
    assert np.max(path.speed[on_100]) <= 70.0 / KMH + 1e-9
    np.testing.assert_allclose(path.speed[on_101], 50.0 / KMH, rtol=1e-4)  # sign on 101
    np.testing.assert_allclose(path.speed[on_102], 50.0 / KMH, rtol=1e-4)  # no sign on 102: 101's holds
    # the joint takes the lower limit: the slow-down lies on the faster lanelet, within one vertex spacing (2 m)
    s_joint = path.project(60.0, 0.0).s
    assert path.speed_at(s_joint + path.ds) == pytest.approx(50.0 / KMH, rel=1e-4)
    assert path.speed_at(s_joint - 2.2) == pytest.approx(70.0 / KMH, rel=1e-4) and path.speed_at(s_joint - 1.0) == pytest.approx(60.0 / KMH, rel=1e-4)  # linear: midway
    # a sequence starting after the first sign: 102 alone keeps no limit, 101-102 are 50 km/h
    np.testing.assert_allclose(lanelet_path(SCENARIO, [101, 102]).speed, 50.0 / KMH, rtol=1e-4)


def test_constant_speed_and_missing_limits():
    np.testing.assert_allclose(lanelet_path(SCENARIO, [100, 101], speed=10.0).speed, 10.0)
    with pytest.raises(ValidationError, match="no speed limit"):
        lanelet_path(SCENARIO, [103])
    assert lanelet_path(SCENARIO, [103], speed=12.0).length == pytest.approx(60.0, abs=0.01)


def test_connectivity_and_ids_are_checked():
    with pytest.raises(ValidationError, match=r"lanelet 102 is not a successor of lanelet 100"):
        lanelet_path(SCENARIO, [100, 102])
    with pytest.raises(ValidationError, match=r"103,101"):
        lanelet_path(SCENARIO, [103, 101])
    with pytest.raises(ValidationError, match=r"no such lanelet.*known: 100, 101, 102, 103"):
        lanelet_path(SCENARIO, [100, 999])
    with pytest.raises(ValidationError, match="needs --path"):
        build_path_and_cones(Case(scenario=None, lanelets=(100,)))


def test_cli_runs_on_lanelets_and_rejects_bad_ids(tmp_path, capsys):
    rc = main(["run", "--path", str(SCENARIO), "--lanelet", "100,101,102", "--controller", "stanley", "--out", str(tmp_path / "run")])
    assert rc == 0 and "completed" in capsys.readouterr().out
    import pandas as pd

    trace = pd.read_csv(tmp_path / "run" / "trace.csv")
    assert trace["speed_ref"].iloc[0] == pytest.approx(70.0 / KMH, rel=1e-4) and trace["speed_ref"].iloc[-1] == pytest.approx(50.0 / KMH, rel=1e-4)
    assert main(["run", "--path", str(SCENARIO), "--lanelet", "100,x", "--controller", "stanley", "--out", str(tmp_path / "bad")]) == 2
    assert main(["run", "--path", str(SCENARIO), "--lanelet", "100,102", "--controller", "stanley", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert "100,x" in err and "not a successor of lanelet 100" in err
    assert not (tmp_path / "bad").exists()
