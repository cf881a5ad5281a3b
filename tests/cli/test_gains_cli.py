"""Gains files (--gains FILE) through run and compare, bad files, and the tune command (issue 12)."""

import json

import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.experiments.gains_file import gains_toml, load_gains_file, write_gains_file

SLALOM = ["--scenario", "slalom", "--plant", "linear-single-track"]


def test_gains_file_round_trip_is_exact(tmp_path):
    gains = {"sta-rate": {"k1": 4.123456789012345, "lam": 1.1, "understeer_estimation": True}, "stanley": {"k": 7}}
    for name in ("g.toml", "g.json"):
        assert load_gains_file(write_gains_file(tmp_path / name, gains, ["a comment"])) == gains
    assert gains_toml(gains).startswith("[sta-rate]\nk1 = 4.123456789012345\n")


def test_run_and_compare_use_the_file_and_gain_overrides_it(tmp_path, capsys):
    write_gains_file(tmp_path / "g.toml", {"stanley": {"k": 3.5, "softening_speed": 2.0}, "sta-rate": {"k1": 6.0}})
    assert main(["run", *SLALOM, "--controller", "stanley", "--gains", str(tmp_path / "g.toml"), "--out", str(tmp_path / "file")]) == 0
    assert main(["run", *SLALOM, "--controller", "stanley", "--gain", "k=3.5", "--gain", "softening_speed=2", "--out", str(tmp_path / "cli")]) == 0
    assert main(["run", *SLALOM, "--controller", "stanley", "--gains", str(tmp_path / "g.toml"), "--gain", "k=9", "--out", str(tmp_path / "over")]) == 0
    assert main(["run", *SLALOM, "--controller", "stanley", "--out", str(tmp_path / "default")]) == 0
    m = {d: json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("file", "cli", "over", "default")}
    assert m["file"]["config"]["gains"] == {"k": 3.5, "softening_speed": 2.0}
    assert {k: float(v) for k, v in m["over"]["config"]["gains"].items()} == {"k": 9.0, "softening_speed": 2.0}  # --gain on top of the file
    assert m["file"]["iate"] == m["cli"]["iate"] != m["default"]["iate"]
    out = tmp_path / "cmp"
    assert main(["compare", *SLALOM, "--controllers", "stanley,sta-rate,lqr", "--gains", str(tmp_path / "g.toml"), "--workers", "1",
                 "--out", str(out)]) == 0
    runs = {c: json.loads((out / "runs" / c / "metrics.json").read_text()) for c in ("stanley", "sta-rate", "lqr")}
    assert runs["stanley"]["config"]["gains"] == {"k": 3.5, "softening_speed": 2.0}
    assert runs["sta-rate"]["config"]["gains"] == {"k1": 6.0}
    assert runs["lqr"]["config"]["gains"] == {}  # no table: defaults
    assert runs["stanley"]["iate"] == pytest.approx(m["file"]["iate"], rel=1e-12)
    capsys.readouterr()


@pytest.mark.parametrize("text, field", [
    ("[no-such-controller]\nk = 1\n", "g.toml: no-such-controller"),
    ("[stanley]\nkk = 1\n", "g.toml: stanley.kk"),
    ("[stanley]\nk = -1.0\n", "g.toml: stanley.k"),
    ("[sta-rate]\nfeedforward_gain = 3.0\n", "g.toml: sta-rate.feedforward_gain"),
    ("[stanley]\nk = \"fast\"\n", "g.toml: stanley.k"),
    ("k = 3\n", "g.toml: k"),
    ("[stanley\nk = 1\n", "--gains"),
])
def test_bad_gains_file_is_exit_2_naming_the_field(tmp_path, capsys, text, field):
    (tmp_path / "g.toml").write_text(text)
    out = tmp_path / "out"
    assert main(["run", *SLALOM, "--controller", "stanley", "--gains", str(tmp_path / "g.toml"), "--out", str(out)]) == 2
    assert f"invalid {field}" in capsys.readouterr().err
    assert not out.exists()  # before any work


def test_file_without_the_commands_controllers_is_an_error(tmp_path, capsys):
    write_gains_file(tmp_path / "g.toml", {"sta-rate": {"k1": 6.0}})
    assert main(["compare", *SLALOM, "--controllers", "stanley,lqr", "--gains", str(tmp_path / "g.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no table for stanley, lqr" in capsys.readouterr().err


def test_tune_command_writes_gains_that_run_accepts(tmp_path, capsys):
    out = tmp_path / "tune"
    rc = main(["tune", "--controller", "stanley", "--train", "slalom", "--test", "dlc-120", "--budget", "3", "--seed", "5", "--batch-size", "3",
               "--workers", "1", "--out", str(out)])
    assert rc == 0
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials["trial"]) == [0, 1, 2] and trials.loc[0, "k"] == 9.0  # the defaults first
    pd.testing.assert_frame_equal(pd.read_parquet(out / "trials.parquet"), trials, check_exact=False, rtol=1e-8, check_dtype=False)
    best = trials.loc[trials["score"].idxmin()]
    gains = load_gains_file(out / "gains.toml")
    assert gains["stanley"]["k"] == pytest.approx(best["k"], rel=1e-9)
    scores = pd.read_csv(out / "scores.csv")
    assert set(scores["gains"]) == {"default", "tuned"} and set(scores["scenario"]) == {"slalom", "dlc-120"}
    assert main(["run", "--scenario", "slalom", "--controller", "stanley", "--gains", str(out / "gains.toml"), "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    assert main(["tune", "--controller", "stanley", "--train", "slalom", "--test", "nowhere", "--out", str(tmp_path / "bad")]) == 2
    assert "nowhere" in capsys.readouterr().err


def test_experiments_give_each_controller_its_own_table():
    from pathfollow.experiments.case import Case
    from pathfollow.experiments.robustness import robustness_cases
    from pathfollow.experiments.stability import StabilityGrid, stability_cells

    gains = {"stanley": {"k": 4.0}, "sta-rate": {"k1": 6.0}}
    cases = robustness_cases(Case(scenario="dlc-120"), ["stanley", "sta-rate", "lqr"], gains=gains)
    assert {c.controller: c.gains for c in cases} == {"stanley": {"k": 4.0}, "sta-rate": {"k1": 6.0}, "lqr": {}} and len(cases) == 18
    grid = StabilityGrid.quick(offsets_m=(0.5,), headings_deg=(0.0,), speeds_kmh=(60.0,))
    cells = stability_cells(["stanley", "lqr"], grid, gains=gains)
    assert {c.case.controller: c.case.gains for c in cells} == {"stanley": {"k": 4.0}, "lqr": {}}
    assert {c.case.key() for c in cells}.isdisjoint(c.case.key() for c in stability_cells(["stanley", "lqr"], grid) if c.controller == "stanley")
