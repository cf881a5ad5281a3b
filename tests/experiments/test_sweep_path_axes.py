"""Issue 25 item 4: a speed axis on a CSV path changes the runs; an unknown scenario.* axis is refused before any work."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

import pathfollow as pf
from pathfollow.cli import main
from pathfollow.errors import ValidationError

ROOT = Path(__file__).resolve().parents[2]
MY_PATH = ROOT / "examples" / "my_path.csv"


def _metric(out: Path, name: str) -> dict[str, float]:
    rows = pd.read_csv(out / "results.csv")
    return dict(zip(rows.loc[rows.metric == name, "case"], rows.loc[rows.metric == name, "value"].astype(float)))


def test_cli_speed_axis_on_a_path_file_changes_the_runs(tmp_path):
    out = tmp_path / "speed"
    assert main(["sweep", "--path", str(MY_PATH), "--controller", "lqr", "--param", "scenario.speed_kmh=40,90", "--out", str(out)]) == 0
    t = _metric(out, "sim_time_s")
    assert t["scenario.speed_kmh=40"] / t["scenario.speed_kmh=90"] == pytest.approx(90 / 40, rel=0.05)  # one length at two constant speeds
    e = _metric(out, "max_abs_lateral_error_m")
    assert e["scenario.speed_kmh=40"] < e["scenario.speed_kmh=90"]


def test_api_speed_scale_axis_scales_the_file_profile(tmp_path):
    table = pf.sweep({"scenario.speed_scale": [0.5, 1.0]}, path=MY_PATH, controller="lqr")
    t = dict(zip(table["scenario.speed_scale"], table["sim_time_s"]))
    assert t[0.5] / t[1.0] == pytest.approx(2.0, rel=0.05)


def test_unknown_scenario_key_is_exit_2_before_any_case(tmp_path, capsys, monkeypatch):
    import pathfollow.experiments.case as case_module

    def no_run(*a, **k):
        raise AssertionError("a case ran")

    monkeypatch.setattr(case_module, "run_case", no_run)
    out = tmp_path / "bogus"
    assert main(["sweep", "--path", str(MY_PATH), "--controller", "lqr", "--param", "scenario.bogus=1,2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "scenario.bogus" in err and "known: speed_kmh, speed_scale" in err and not out.exists()
    with pytest.raises(ValidationError, match=r"scenario\.bogus.*known: speed_kmh, speed_scale"):
        pf.sweep({"scenario.bogus": [1, 2]}, path=MY_PATH, controller="lqr")
    with pytest.raises(ValidationError, match=r"scenario\.bogus.*parameter of dlc-120.*known: friction"):
        pf.sweep({"scenario.bogus": [1, 2]}, scenario="dlc-120", controller="lqr")
