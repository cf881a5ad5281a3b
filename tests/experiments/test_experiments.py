"""compare, robustness and reproduce end to end, with the file contracts of their issues."""

import json
from pathlib import Path

import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.experiments.case import Case, run_case
from pathfollow.experiments.reproduce import READINGS, REPRODUCE_CONTROLLERS
from pathfollow.metrics.iwpei import comparison_normalisers

COMPARE_COLUMNS = ["controller", "status", "iwpei", "iate", "iape", "iasa", "max_abs_lateral_error_m", "rms_lateral_error_m",
                   "steer_tv_per_s", "cone_hits", "step_time_median_us"]


def test_compare_writes_table_runs_and_figures(tmp_path):
    out = tmp_path / "cmp"
    rc = main(["compare", "--scenario", "dlc-120", "--speed-kmh", "70", "--plant", "linear-single-track", "--controllers", "stanley,sta,lqr",
               "--workers", "1", "--out", str(out)])
    assert rc == 0
    table = pd.read_csv(out / "table.csv")
    assert list(table.columns)[: len(COMPARE_COLUMNS)] == COMPARE_COLUMNS
    assert list(table["controller"]) == ["stanley", "sta", "lqr"]
    assert json.loads((out / "table.json").read_text())["rows"][0]["controller"] == "stanley"
    assert (out / "table.md").read_text().startswith("| controller")
    for c in ("stanley", "sta", "lqr"):
        assert (out / "runs" / c / "trace.csv").is_file()
        assert (out / "runs" / c / "metrics.json").is_file()
    for fig in ("trajectory", "lateral_deviation", "steer", "yaw_rate", "lateral_acceleration"):
        assert (out / "figures" / f"{fig}.png").stat().st_size > 5000
    # one comparison, one pair of normalisers: shared by every run and equal to the largest values
    norms = {(r["iwpei_norm_error"], r["iwpei_norm_steer"]) for _, r in table.iterrows()}
    assert len(norms) == 1
    traces = [pd.read_csv(out / "runs" / c / "trace.csv") for c in ("stanley", "sta", "lqr")]
    ne, ns = comparison_normalisers([{k: t[k].to_numpy() for k in t.columns} for t in traces])
    assert norms.pop() == pytest.approx((ne, ns), rel=1e-6)


def test_iwpei_in_a_single_run_uses_its_own_normalisers():
    o = run_case(Case(scenario="dlc-120", scenario_params={"speed_kmh": 60.0}, plant="linear-single-track", controller="sta"))
    import numpy as np

    r = o.result
    e = np.maximum(np.abs(r["lateral_error"]), np.abs(r["yaw_rate"] - r["yaw_rate_ref"]))
    assert o.metrics["iwpei_norm_error"] == pytest.approx(float(np.max(e)))
    assert o.metrics["iwpei_norm_steer"] == pytest.approx(float(np.max(np.abs(r["steer"]))))


def test_robustness_table_five(tmp_path):
    out = tmp_path / "rob"
    rc = main(["robustness", "--scenario", "dlc-120", "--speed-kmh", "70", "--controllers", "stanley,sta", "--workers", "2", "--out", str(out)])
    assert rc == 0
    table = pd.read_csv(out / "table.csv")
    assert list(table["controller"]) == ["stanley", "sta"]
    variants = pd.read_csv(out / "variants.csv")
    assert len(variants) == 12
    assert set(variants["mass_kg"]) == {1270.0, 1470.0, 1670.0}
    assert set(variants["tire"]) == {"A", "B"}
    for _, row in table.iterrows():
        vals = variants[variants["controller"] == row["controller"]]["iwpei"]
        assert row["per"] == pytest.approx((vals.max() - vals.min()) / vals.max())
    assert (out / "figures" / "iwpei_bars.png").is_file()


RECORDED = Path(__file__).resolve().parents[2] / "docs" / "data" / "reproduce-results"
# the tables of the full run that docs/reproduce-results.md is rendered from (tests/reports/test_docs.py
# holds the document to them); recorded with every digit, compared to 1e-3 relative as before
RECORDED_RTOL = 1e-3
_RECORDED_FILES = {"Table III": "table3.csv", "Table IV": "table4.csv", "Table V": "table5.csv"}


def recorded_table(title: str) -> pd.DataFrame:
    """A table of the recorded full run, by its title in docs/reproduce-results.md."""
    return pd.read_csv(RECORDED / _RECORDED_FILES[title])


def _by_run(frame, *keys):
    return {tuple(r[k] for k in keys): r for _, r in frame.iterrows()}


# every reading x the paper's four and sta-rate
N_ROWS = len(READINGS) * len(REPRODUCE_CONTROLLERS)


def check_against_recorded_run(t3, t4, t5):
    """Quick mode runs dlc-120 exactly as the full run (same cases, same comparison), the handling
    course for its first 30 s only, and Table V on 4 of the 6 plants (masses 1270 and 1670 kg)."""
    # Table IV: the same runs as the recorded full run, number for number
    full4 = _by_run(recorded_table("Table IV"), "reading", "controller")
    assert len(t4) == len(full4) == N_ROWS
    for _, row in t4.iterrows():
        ref = full4[(row["reading"], row["controller"])]
        where = f"table4 {row['reading']}/{row['controller']}"
        assert row["status"] == ref["status"], where
        assert row["cone_hits"] == ref["cone_hits"], where
        # the MPC's rows too: its closed loop differed between processes (up to 2 % in steer TV) while
        # the plant was compiled with fast-math reassociation (a fresh kernel and the cached one differed
        # in the last bits); without it every process gives the same numbers
        rtol = RECORDED_RTOL
        for col in ("iwpei_pct", "max_abs_lateral_error_m", "rms_lateral_error_m", "steer_tv_per_s"):
            assert row[col] == pytest.approx(ref[col], rel=rtol), f"{where} {col}"
    # Table III: the first 30 s of the recorded runs. A run that completed the course completes its
    # prefix, with at most the same peak error; one that left the path in the first 30 s left it the
    # same way, at the first sample past the 2 m limit
    full3 = _by_run(recorded_table("Table III"), "reading", "controller")
    assert len(t3) == len(full3) == N_ROWS
    for _, row in t3.iterrows():
        ref = full3[(row["reading"], row["controller"])]
        where = f"table3 {row['reading']}/{row['controller']}"
        if ref["status"] == "completed":
            assert row["status"] == "completed", where
            assert row["max_abs_lateral_error_m"] <= ref["max_abs_lateral_error_m"] * (1 + RECORDED_RTOL), where
        elif row["status"] == "off-path":
            assert ref["status"] == "off-path", where
            assert 2.0 < row["max_abs_lateral_error_m"] < 2.1, where
        else:
            # spun (or another failure) in the full run: the prefix completes when that came after 30 s,
            # or fails the same way when it came within them
            assert row["status"] in ("completed", ref["status"]), where
    # Table V: four of the six plants; a plant's status does not depend on the others
    full5 = _by_run(recorded_table("Table V"), "reading", "scenario", "controller")
    assert set(t5["scenario"]) == {"dlc-120"}
    for _, row in t5.iterrows():
        ref = full5[(row["reading"], row["scenario"], row["controller"])]
        assert row["n_variants"] == 4
        assert max(0, ref["n_completed"] - 2) <= row["n_completed"] <= min(4, ref["n_completed"]), row["controller"]
        assert 0.0 <= row["per_pct"] < 100.0 and row["iwpei_min"] <= row["iwpei_max"]


def test_recorded_tables_parse():
    t4 = recorded_table("Table IV")
    assert list(t4["controller"][:5]) == ["stanley", "smc", "mpc", "sta", "sta-rate"]
    assert t4["max_abs_lateral_error_m"].dtype.kind == "f" and set(t4["status"]) <= {"completed", "off-path", "spun", "diverged"}
    assert len(recorded_table("Table III")) == N_ROWS and len(recorded_table("Table V")) == 2 * N_ROWS


@pytest.mark.slow
def test_reproduce_quick_end_to_end(tmp_path):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    t3 = pd.read_csv(out / "table3.csv")
    t4 = pd.read_csv(out / "table4.csv")
    t5 = pd.read_csv(out / "table5.csv")
    check_against_recorded_run(t3, t4, t5)
    for t in (t3, t4):
        assert {"controller", "status", "iwpei_pct", "iwpei_pct_paper", "compute_time_paper_ms", "reading"} <= set(t.columns)
        assert set(t["controller"]) == {"stanley", "smc", "mpc", "sta", "sta-rate"}
        assert set(t["reading"]) == {"eq14", "no-rate-limit", "matched-tyres"}
    paper3 = dict(zip(t3[t3.reading == "eq14"].controller, t3[t3.reading == "eq14"].iwpei_pct_paper))
    paper4 = dict(zip(t4[t4.reading == "eq14"].controller, t4[t4.reading == "eq14"].iwpei_pct_paper))
    assert {k: v for k, v in paper3.items() if k != "sta-rate"} == {"stanley": 87.1, "smc": 72.4, "mpc": 57.5, "sta": 46.6}
    assert {k: v for k, v in paper4.items() if k != "sta-rate"} == {"stanley": 80.8, "smc": 42.3, "mpc": 25.1, "sta": 18.3}
    assert pd.isna(paper3["sta-rate"]) and pd.isna(paper4["sta-rate"])  # beyond the paper: no published value
    assert set(t5["per_pct_paper"].dropna()) == {29.4, 29.1, 12.7, 6.8} and t5[t5.controller == "sta-rate"]["per_pct_paper"].isna().all()
    # every run reports its limit shares and the oscillation flag, so that `completed` cannot hide a limit cycle
    assert {"share_at_angle_limit", "share_at_rate_limit", "oscillation"} <= set(t4.columns)
    for t in (t3, t4):  # the two laws that hold in every reading do so without a limit cycle
        held = t[t.controller.isin(["mpc", "sta-rate"])]
        assert (held.status == "completed").all() and not held["oscillation"].astype(bool).any()
    red = pd.read_csv(out / "reductions.csv")
    assert set(red["paper_points"]) >= {40.5, 25.8, 10.9, 62.5, 24.0, 6.8, 22.6, 22.3, 5.9}
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 10
    assert "What the paper left open" in (out / "report.md").read_text()
    assert (out / "computation_time.csv").is_file()
