"""CommonRoad both ways (issue 25): 2018b speed limits, the export's time step and scenario ID, re-running an export."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("commonroad")
from commonroad.common.file_reader import CommonRoadFileReader  # noqa: E402

from pathfollow.cli import main  # noqa: E402
from pathfollow.errors import ValidationError  # noqa: E402
from pathfollow.paths.commonroad import lanelet_path, lanelet_speed_limit, read_lanelet_network  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "tests" / "data"
SCENARIO = DATA / "commonroad_lanelets.xml"  # 2020a, signs 70 and 50 km/h, timeStepSize 0.1
OLD = DATA / "commonroad_2018b.xml"  # 2018b, <speedLimit> 27.78 (1), 22.22 (2), none (3), 33.33 (4)
KMH = 3.6


def header(path: Path) -> dict:
    return ElementTree.parse(path).getroot().attrib


def states_of(xml: Path):
    scenario = CommonRoadFileReader(str(xml)).open()[0]
    (car,) = scenario.dynamic_obstacles
    return scenario, [car.initial_state, *car.prediction.trajectory.state_list]


def test_2018b_speed_limits_are_read_as_commonroad_io_converts_them():
    network = read_lanelet_network(OLD)
    ours = {la.lanelet_id: lanelet_speed_limit(network, la) for la in network.lanelets}
    assert ours == {1: 27.78, 2: 22.22, 3: None, 4: 33.33}  # the file's <speedLimit> values
    # commonroad-io's full open() converts 2018b limits to signs too: same limits lanelet for lanelet
    full = CommonRoadFileReader(str(OLD)).open()[0].lanelet_network
    assert {la.lanelet_id: lanelet_speed_limit(full, la) for la in full.lanelets} == ours
    path = lanelet_path(OLD, [1, 2, 3])
    assert path.length == pytest.approx(200.0, abs=0.01)
    assert path.speed_at(50.0) == pytest.approx(27.78) and path.speed_at(130.0) == pytest.approx(22.22)
    assert path.speed_at(190.0) == pytest.approx(22.22)  # lanelet 3 has none: 2's holds


def test_2018b_bad_speed_limit_is_named(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text(OLD.read_text().replace("<speedLimit>22.22</speedLimit>", "<speedLimit>-5</speedLimit>"))
    with pytest.raises(ValidationError, match=r"lanelet 2 speedLimit.*-5"):
        read_lanelet_network(bad)


def test_2018b_run_has_its_limits(tmp_path):
    assert main(["run", "--path", str(OLD), "--lanelet", "1,2,3", "--controller", "stanley", "--out", str(tmp_path / "run")]) == 0
    trace = pd.read_csv(tmp_path / "run" / "trace.csv")
    assert trace["speed_ref"].iloc[0] == pytest.approx(27.78) and trace["speed_ref"].iloc[-1] == pytest.approx(22.22)


@pytest.fixture(scope="module")
def relative_run(tmp_path_factory):
    """A run made with a relative --path inside one directory, exported from another."""
    root = tmp_path_factory.mktemp("both")
    (root / "maps").mkdir()
    shutil.copy(SCENARIO, root / "maps" / "road.xml")
    mp = pytest.MonkeyPatch()
    try:
        mp.chdir(root / "maps")
        assert main(["run", "--path", "road.xml", "--lanelet", "100,101,102", "--controller", "stanley", "--out", str(root / "run")]) == 0
        mp.chdir(root)
        assert main(["export", "run", "--commonroad", "exported.xml"]) == 0
    finally:
        mp.undo()
    return root


def test_export_keeps_network_id_and_time_step(relative_run):
    config = json.loads((relative_run / "run" / "metrics.json").read_text())["config"]
    assert config["path_file"] == str(relative_run / "maps" / "road.xml")  # absolute
    exported = relative_run / "exported.xml"
    assert header(exported)["benchmarkID"] == header(SCENARIO)["benchmarkID"] == "DEU_pathfollow-1"
    assert float(header(exported)["timeStepSize"]) == float(header(SCENARIO)["timeStepSize"]) == 0.1
    scenario, states = states_of(exported)
    assert sorted(la.lanelet_id for la in scenario.lanelet_network.lanelets) == [100, 101, 102, 103]
    # every 10th control sample (0.01 s), as it is
    trace = pd.read_csv(relative_run / "run" / "trace.csv")
    every = trace.iloc[::10]
    assert len(states) == len(every) and [s.time_step for s in states] == list(range(len(every)))
    np.testing.assert_allclose([s.position[0] for s in states], every["x"], atol=1e-7)
    np.testing.assert_allclose([s.orientation for s in states], every["yaw"], atol=1e-7)
    np.testing.assert_allclose([s.velocity for s in states], np.hypot(every["vx"], every["vy"]), atol=1e-7)


def test_export_re_runs_with_same_path_and_limits(relative_run, tmp_path):
    exported = relative_run / "exported.xml"
    network = read_lanelet_network(exported)
    limits = {la.lanelet_id: lanelet_speed_limit(network, la) for la in network.lanelets}
    assert limits[100] == pytest.approx(70.0 / KMH, rel=1e-4) and limits[101] == pytest.approx(50.0 / KMH, rel=1e-4)  # not UNKNOWN signs
    a, b = lanelet_path(SCENARIO, [100, 101, 102]), lanelet_path(exported, [100, 101, 102])
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.speed, b.speed)
    assert main(["run", "--path", str(exported), "--lanelet", "100,101,102", "--controller", "stanley", "--out", str(tmp_path / "again")]) == 0
    first, again = pd.read_csv(relative_run / "run" / "trace.csv"), pd.read_csv(tmp_path / "again" / "trace.csv")
    np.testing.assert_array_equal(first["speed_ref"], again["speed_ref"])
    np.testing.assert_array_equal(first["x"], again["x"])


def test_2018b_export_reads_back_its_limits(tmp_path):
    assert main(["run", "--path", str(OLD), "--lanelet", "1,2", "--controller", "stanley", "--out", str(tmp_path / "run")]) == 0
    assert main(["export", str(tmp_path / "run"), "--commonroad", str(tmp_path / "e.xml")]) == 0
    assert header(tmp_path / "e.xml")["benchmarkID"] == "DEU_PathfollowA1-1_1_T-1"
    network = read_lanelet_network(tmp_path / "e.xml")  # a 2020a file now: the limits are signs
    assert {la.lanelet_id: lanelet_speed_limit(network, la) for la in network.lanelets} == {1: 27.78, 2: 22.22, 3: None, 4: 33.33}


def test_other_time_steps_and_bad_ones(relative_run, tmp_path, capsys):
    trace = pd.read_csv(relative_run / "run" / "trace.csv")
    assert main(["export", str(relative_run / "run"), "--commonroad", str(tmp_path / "a.xml"), "--time-step", "0.015"]) == 0
    scenario, states = states_of(tmp_path / "a.xml")
    assert scenario.dt == pytest.approx(0.015)
    # t = 0.015 lies midway between the samples at 0.01 and 0.02; t = 0.03 is the sample itself
    assert states[1].position[0] == pytest.approx(0.5 * (trace["x"][1] + trace["x"][2]), abs=1e-7)
    assert states[2].position[0] == pytest.approx(trace["x"][3], abs=1e-7)
    assert len(states) == int((trace["t"].iloc[-1] - trace["t"].iloc[0]) / 0.015 + 1e-9) + 1
    for bad in ("abc", "0", "-0.1", "nan", "1000"):
        assert main(["export", str(relative_run / "run"), "--commonroad", str(tmp_path / "b.xml"), "--time-step", bad]) == 2
        assert "--time-step" in capsys.readouterr().err
    assert not (tmp_path / "b.xml").exists()


def test_a_lanelet_run_whose_road_is_gone_is_an_error(tmp_path, capsys):
    shutil.copy(SCENARIO, tmp_path / "road.xml")
    assert main(["run", "--path", str(tmp_path / "road.xml"), "--lanelet", "100", "--controller", "stanley", "--out", str(tmp_path / "run")]) == 0
    (tmp_path / "road.xml").unlink()
    assert main(["export", str(tmp_path / "run"), "--commonroad", str(tmp_path / "e.xml")]) == 2
    assert "config.path_file" in capsys.readouterr().err and not (tmp_path / "e.xml").exists()


def test_a_failing_import_inside_commonroad_is_named(monkeypatch, tmp_path, capsys):
    """commonroad-io installed but not the API we call (2024.3 vs 2026.1): the message names the import, not 'install'."""
    from importlib import metadata

    import pathfollow.reports.commonroad_trajectory as export

    def broken(*args, **kwargs):
        raise ModuleNotFoundError("No module named 'commonroad.geometry.nowhere'", name="commonroad.geometry.nowhere")

    monkeypatch.setattr(export, "export_commonroad", broken)
    assert main(["export", str(tmp_path), "--commonroad", str(tmp_path / "a.xml")]) == 2
    err = capsys.readouterr().err
    assert "import of 'commonroad.geometry.nowhere' failed" in err and f"commonroad-io {metadata.version('commonroad-io')}" in err
    assert "pip install" not in err
