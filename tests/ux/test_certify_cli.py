"""`pathfollow certify` end to end on a tiny battery (linear single-track plant): files, keys, resume, the plugin controller, bad input."""

import json
from pathlib import Path

import pytest

from pathfollow.cli import main

ROOT = Path(__file__).resolve().parents[2]
TINY = """
[battery]
name = "tiny"
version = 1
plant = "linear-single-track"

[maps.rounded]
source = "curvy"
params = { length_m = 500.0, max_speed_kmh = 60.0, min_speed_kmh = 50.0 }
spacing_m = 5.0
round_m = 0.001

[axes.latency]
title = "latency"
[[axes.latency.cells]]
scenarios = ["straight"]
params = { length_m = [150], speed_kmh = [40] }
latency_ms = [0, 20]

[axes.low-speed]
[[axes.low-speed.cells]]
scenarios = ["corner"]
params = { radius_m = [15], speed_kmh = [20, 40] }
lat_accel_share = 0.7

[axes.map-path]
[[axes.map-path.cells]]
paths = ["rounded"]
quick = false

[axes.recovery]
[[axes.recovery.cells]]
scenarios = ["straight"]
params = { speed_kmh = [30] }
initial_offset_m = [0.5]
recovery = true
duration_s = 4.0
settle_within_s = 3.0
off_path_m = 5.0

[margins.latency]
title = "largest latency"
axes = ["latency"]
by = "latency_ms"
unit = "ms"
"""


@pytest.fixture
def battery(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_certify_writes_the_scorecard_and_resumes(battery, tmp_path, capsys):
    out = tmp_path / "cert"
    assert main(["certify", "--controllers", "stanley,lqr", "--battery", str(battery), "--out", str(out), "--workers", "1"]) == 0
    for name in ("scorecard.md", "scorecard.html", "scorecard.json", "results.parquet", "paths/rounded.csv"):
        assert (out / name).is_file(), name
    card = json.loads((out / "scorecard.json").read_text())
    assert set(card) >= {"battery", "reading", "plant", "controllers", "cells", "dropped"}
    assert card["reading"] == "eq14" and card["plant"] == "linear-single-track" and card["battery"]["name"] == "tiny"
    assert list(card["controllers"]) == ["stanley", "lqr"]
    s = card["controllers"]["stanley"]
    assert set(s) >= {"n_cells", "n_pass", "pass_share", "axes", "margins", "step_time_median_us", "step_time_p99_us", "gain_conditions"}
    assert list(s["axes"]) == ["latency", "low-speed", "map-path", "recovery"] and s["n_cells"] == 5  # corner at 40 km/h on R 15 m is dropped
    assert card["dropped"] and "speed_kmh=40" in card["dropped"][0]
    cells = [c for c in card["cells"] if c["controller"] == "stanley"]
    assert s["n_pass"] == sum(c["verdict"] == "pass" for c in cells)
    assert s["pass_share"] == s["n_pass"] / 5
    assert {"label", "max_abs_lateral_error_m", "cone_hits", "steer_tv_per_s", "share_at_rate_limit", "settle_time_s"} <= set(cells[0])
    for recovery in (c for c in card["cells"] if c["axis"] == "recovery"):
        settle = recovery["settle_time_s"]
        assert recovery["initial_offset_m"] == 0.5 and recovery["status"] == "completed"
        assert (recovery["verdict"] == "pass") == (settle is not None and settle <= 3.0 and not recovery["steer_chatter"])
        assert recovery["verdict"] == "pass" or recovery["label"] in ("fail (not settled)", "fail (chatter)")
        assert recovery["hold_steer_tv_per_s"] is not None
    assert s["margins"]["latency"]["value"] in (None, 0.0, 20.0)
    md = (out / "scorecard.md").read_text()
    assert "| pass share, all cells |" in md and "## Cells: lqr" in md
    assert "plotly" in (out / "scorecard.html").read_text()
    assert "10 cells (10 run now)" in capsys.readouterr().out
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    assert len(stamps) == 10
    assert main(["certify", "--controllers", "stanley,lqr", "--battery", str(battery), "--out", str(out), "--workers", "1"]) == 0
    assert "10 cells (0 run now)" in capsys.readouterr().out  # resumed: every finished cell skipped
    assert {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")} == stamps
    assert json.loads((out / "scorecard.json").read_text())["cells"] == card["cells"]


def test_the_plugin_controller_certifies_like_a_built_in_one(battery, tmp_path):
    out = tmp_path / "mine"
    assert main(["--plugin", str(ROOT / "examples" / "my_controller.py"), "certify", "--controller", "feedforward-pd", "--battery", str(battery),
                 "--out", str(out), "--quick", "--workers", "1"]) == 0
    card = json.loads((out / "scorecard.json").read_text())
    mine = card["controllers"]["feedforward-pd"]
    assert mine["n_cells"] == 4 and "map-path" not in mine["axes"] and mine["gain_conditions"] is None  # --quick leaves the map path out
    assert card["battery"]["quick"] is True


def test_gain_conditions_come_with_the_laws_that_have_them():
    from pathfollow.analysis.sta_rate_gains import sta_rate_report
    from pathfollow.controllers.registry import make_controller
    from pathfollow.experiments.certify import gain_conditions

    assert gain_conditions("stanley") is None
    rate = gain_conditions("sta-rate")
    assert rate["overall"] == sta_rate_report(make_controller("sta-rate").params)["verdict"]
    sta = gain_conditions("sta")
    assert sta["eq41_as_printed"] is False and sta["k2_relation"] is False  # the paper's gains break its own conditions (`pathfollow gains`)


@pytest.mark.parametrize("args, text", [
    (["--controller", "nosuch"], "--controllers"),
    ([], "give one of --controller NAME or --controllers"),
    (["--controller", "stanley", "--reading", "nosuch"], "--reading"),
    (["--controller", "stanley", "--workers", "0"], "--workers"),
    (["--controller", "stanley", "--plant", "nosuch"], "--plant"),
])
def test_bad_options_exit_2_before_any_work(args, text, battery, tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(["certify", *args, "--battery", str(battery), "--out", str(out)]) == 2
    assert text in capsys.readouterr().err
    assert not out.exists()


def test_controller_and_controllers_together_is_a_usage_error(battery, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["certify", "--controller", "stanley", "--controllers", "lqr", "--battery", str(battery), "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


@pytest.mark.parametrize("change, text", [
    (("latency_ms = [0, 20]", "latency_ms = [0, -20]"), "axes.latency.cells[0].latency_ms[1]=-20"),
    (("speed_kmh = [30]", "speed_kmh = [0]"), "axes.recovery.cells[0].params.speed_kmh=0"),
    (('scenarios = ["corner"]', 'scenarios = ["cornr"]'), "did you mean 'corner'"),
    (("latency_ms = [0, 20]", "latency_ms = [0, 20]\nfaults = [\"nosuch\"]"), "axes.latency.cells[0].faults[0]"),
    (("latency_ms = [0, 20]", "latency_ms = [0, 20]\nlatncy = 1"), "latncy"),
    # a cell that cannot run on its car: the fault would leave it without mass
    (("latency_ms = [0, 20]", "latency_ms = [0, 20]\nfaults = [\"mass-step:delta_kg=-2000\"]"), "mass-step.delta_kg"),
    (("radius_m = [15]", "radius_m = [1]"), "corner.radius_m"),
])
def test_bad_batteries_exit_2_naming_the_place(change, text, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(TINY.replace(*change, 1))
    assert main(["certify", "--controller", "stanley", "--battery", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and text in err
    assert not (tmp_path / "o").exists()  # nothing written


def test_docs_from_certify_input_errors_exit_2(tmp_path):
    assert main(["docs", "--from-certify", str(tmp_path), "--docs", str(tmp_path)]) == 2  # needs --write
    assert main(["docs", "--write", "--from-certify", str(tmp_path), "--docs", str(tmp_path)]) == 2  # no scorecard.json there


def test_a_lost_scheduler_is_exit_1_saying_so(battery, tmp_path, capsys, monkeypatch):
    """As `sweep`: the Dask scheduler gone mid-battery is a failed command that says what happened, not a traceback."""
    import pathfollow.experiments.certify as certify
    from pathfollow.experiments.executor_dask import SchedulerLost

    def lost(*args, **kwargs):
        raise SchedulerLost("the Dask scheduler tcp://127.0.0.1:1 was lost (CommClosedError: gone)")

    monkeypatch.setattr(certify, "run_certify", lost)
    code = main(["certify", "--controller", "stanley", "--battery", str(battery), "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert code == 1 and "was lost" in err and "resume with the same command" in err and "Traceback" not in err
