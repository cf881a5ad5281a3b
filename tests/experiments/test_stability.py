"""Stability maps (issue 10): settling metrics, the circle's friction filter, the CLI end to end, resumability."""

import json
import math

import numpy as np
import pandas as pd
import pytest

from pathfollow.errors import ValidationError

from pathfollow.cli import main
from pathfollow.experiments import stability as st
from pathfollow.metrics.settling import peak_abs, settling_metrics, settling_time, total_variation

# ---------------------------------------------------------------- settling metrics on hand-made traces


def test_settling_time_of_an_exponential_decay():
    tau, e0, band = 0.8, 1.0, 0.05
    t = np.arange(0.0, 10.0, 1e-3)
    e = e0 * np.exp(-t / tau)
    assert settling_time(t, e, band) == pytest.approx(tau * math.log(e0 / band), abs=1e-5)
    assert settling_time(t, -e, band) == pytest.approx(tau * math.log(e0 / band), abs=1e-5)  # sign does not matter


def test_settling_counts_the_last_excursion_and_interpolates_the_crossing():
    t = np.arange(0.0, 11.0)  # 0, 1, ..., 10 s
    e = np.array([0.5, 0.2, 0.01, 0.0, -0.02, 0.0, 0.15, -0.03, 0.01, 0.0, 0.0])
    # outside for the last time at t = 6 (0.15); crosses +0.05 on the way to -0.03 at 6 + 0.10/0.18
    assert settling_time(t, e, 0.05) == pytest.approx(6.0 + 0.10 / 0.18)
    # measured from the first sample, not from t = 0
    assert settling_time(t + 3.0, e, 0.05) == pytest.approx(6.0 + 0.10 / 0.18)


def test_settling_edge_cases():
    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.full(11, 0.049), 0.05) == 0.0  # inside all along
    assert settling_time(t, np.full(11, 0.05), 0.05) == 0.0  # the edge is inside
    assert settling_time(t, np.r_[np.zeros(10), 0.2], 0.05) is None  # leaves at the end: never settled
    assert settling_time(t, np.r_[0.0, np.nan, np.zeros(9)], 0.05) == pytest.approx(0.2)  # NaN counts as outside
    with pytest.raises(ValueError):
        settling_time(t, np.zeros(11), 0.0)
    with pytest.raises(ValueError):
        settling_time(t, np.zeros(5), 0.05)


def test_peak_and_total_variation():
    t = np.linspace(0.0, 4.0, 4001)
    steer = 0.1 * np.sin(2.0 * math.pi * t)  # four periods: travel 4 amplitudes each
    assert total_variation(steer) == pytest.approx(16 * 0.1, rel=1e-6)
    assert peak_abs([0.1, -0.7, 0.3]) == 0.7
    m = settling_metrics(t, -0.7 * np.exp(-t), steer, 0.05)
    assert m["peak_abs_lateral_error_m"] == pytest.approx(0.7)
    assert m["settle_time_s"] == pytest.approx(math.log(0.7 / 0.05), abs=1e-5)
    assert m["final_abs_lateral_error_m"] == pytest.approx(0.7 * math.exp(-4.0))
    assert m["steer_tv_rad"] == pytest.approx(1.6, rel=1e-6)


# ---------------------------------------------------------------- the circle's friction filter


def test_circle_speeds_fit_the_friction_in_closed_form():
    mu, margin, radius = 0.85, 0.7, 150.0
    v_max = math.sqrt(margin * mu * 9.80665 * radius)  # V^2/R = margin*mu*g
    assert st.circle_speed_limit(radius, mu, margin) == pytest.approx(v_max)
    assert 3.6 * v_max == pytest.approx(106.50, abs=0.01)
    grid = st.StabilityGrid()
    kept, dropped = st.road_speeds("circle", grid, mu)
    assert kept == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0]
    assert dropped == [110.0, 120.0, 130.0]
    assert st.road_speeds("straight", grid, mu) == (list(grid.speeds_kmh), [])
    # every kept speed's steady lateral demand, as the circle scenario itself reports it, fits
    from pathfollow.scenarios.registry import get_scenario

    for v in kept:
        assert get_scenario("circle", radius_m=radius, speed_kmh=v).params["lat_accel_mps2"] <= margin * mu * 9.80665
    assert get_scenario("circle", radius_m=radius, speed_kmh=dropped[0]).params["lat_accel_mps2"] > margin * mu * 9.80665
    # lower friction drops more speeds; sqrt scaling of the limit
    assert st.circle_speed_limit(radius, 0.5, margin) == pytest.approx(v_max * math.sqrt(0.5 / mu))
    assert st.road_speeds("circle", grid, 0.5)[0][-1] == 80.0


def test_cells_carry_their_initial_condition_and_reading():
    grid = st.StabilityGrid(offsets_m=(0.0, 1.0), headings_deg=(3.0,), speeds_kmh=(50.0, 120.0))
    cells = st.stability_cells(["lqr"], grid, reading="no-rate-limit")
    # straight: 2 speeds x (2 offsets + 1 heading); circle: 50 km/h only
    assert len(cells) == 2 * 3 + 3
    c = next(c for c in cells if c.grid == "heading" and c.road == "circle")
    assert c.case.sim.initial_heading == pytest.approx(math.radians(3.0)) and c.case.sim.initial_offset == 0.0
    assert c.case.sim.duration == 10.0 and c.case.sim.max_lateral_error == st.OFF_PATH_M
    assert c.case.scenario_params["radius_m"] == 150.0
    assert c.case.vehicle.max_steer_rate > math.radians(100) and c.case.nominal_vehicle.max_steer_rate > math.radians(100)
    s = next(c for c in cells if c.road == "straight" and c.speed_kmh == 120.0)
    assert s.case.scenario_params["length_m"] >= 120.0 / 3.6 * 10.0  # the run never reaches the end of the road
    assert len({c.case.key() for c in cells}) == len(cells)
    matched = st.stability_cells(["lqr"], grid, reading="matched-tyres")
    assert {c.case.tire for c in matched} == {"A-matched"} and matched[0].case.vehicle.max_steer_rate == pytest.approx(math.radians(25.0))


# ---------------------------------------------------------------- the CLI end to end

TINY = ["--controllers", "lqr,stanley", "--offsets", "0,0.5", "--headings", "2", "--speeds-kmh", "40", "--duration-s", "6", "--green-within-s", "4", "--jobs", "1"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("stability") / "maps"
    rc = main(["stability", *TINY, "--out", str(out)])
    return rc, out


def test_cli_writes_table_summary_and_maps(tiny_run):
    rc, out = tiny_run
    assert rc == 0
    table = pd.read_csv(out / "stability.csv")
    assert list(table.columns) == list(st.TABLE_COLUMNS)
    assert len(table) == 2 * (2 + 1) * 2  # controllers x (offsets + headings) x roads
    assert set(table["grid"]) == {"offset", "heading"} and set(table["road"]) == {"straight", "circle"}
    # the aligned start on the straight is settled at once; LQR recovers 0.5 m at 40 km/h (linear regime)
    zero = table[(table.controller == "lqr") & (table.road == "straight") & (table.initial_offset_m == 0) & (table.grid == "offset")].iloc[0]
    assert zero.status == "completed" and zero.settle_time_s == 0.0 and bool(zero.green)
    half = table[(table.controller == "lqr") & (table.road == "straight") & (table.initial_offset_m == 0.5)].iloc[0]
    assert half.status == "completed" and 0.0 < half.settle_time_s < 4.0 and bool(half.green)
    assert half.peak_abs_lateral_error_m == pytest.approx(0.5, abs=0.02) and half.steer_tv_rad > 0
    # green means completed and settled by the limit, nothing else
    settled = table.status.eq("completed") & table.settle_time_s.notna()
    assert (table.green == (settled & (table.settle_time_s <= 4.0))).all()
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.columns) == list(st.SUMMARY_COLUMNS)
    both = summary[(summary.controller == "lqr") & (summary.grid == "offset") & (summary.road == "both")].iloc[0]
    cells = table[(table.controller == "lqr") & (table.grid == "offset")]
    assert both.n_cells == len(cells) and both.green_share == pytest.approx(cells.green.mean())
    for name in ("lqr", "stanley"):
        for grid in ("offset", "heading"):
            assert (out / "figures" / f"stability_{name}_{grid}.png").stat().st_size > 1000
    config = json.loads((out / "config.json").read_text())
    assert config["reading"] == "eq14" and config["plant"] == "dual-track" and config["grid"]["green_within_s"] == 4.0
    assert "version" in config


def test_rerun_computes_nothing_and_gives_the_same_table(tiny_run, monkeypatch, capsys):
    rc, out = tiny_run
    before = pd.read_csv(out / "stability.csv")
    calls = []
    import pathfollow.experiments.executor_base as ex

    real = ex.run_case
    monkeypatch.setattr(ex, "run_case", lambda case: calls.append(case) or real(case))
    assert main(["stability", *TINY, "--out", str(out)]) == 0
    assert calls == []
    assert "0 cells computed" in capsys.readouterr().out
    pd.testing.assert_frame_equal(pd.read_csv(out / "stability.csv"), before)


def test_interrupted_run_keeps_finished_cells_and_completes(tiny_run, tmp_path):
    _, full = tiny_run
    grid = st.StabilityGrid(offsets_m=(0.0, 0.5), headings_deg=(2.0,), speeds_kmh=(40.0,), duration_s=6.0, green_within_s=4.0)
    seen = []

    def interrupt(i, case, res):
        seen.append(case.key())
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        st.run_stability(tmp_path, ["lqr", "stanley"], grid, on_done=interrupt)
    assert sorted(p.stem for p in (tmp_path / "cases").glob("*.json")) == sorted(seen)  # each committed as it finished
    res = st.run_stability(tmp_path, ["lqr", "stanley"], grid)
    assert res.n_computed == len(res.table) - 3
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "stability.csv"), pd.read_csv(full / "stability.csv"))
    # all done: the cells moved into one packed file, which a re-run reads as done
    assert (tmp_path / "cases.jsonl.gz").is_file() and not (tmp_path / "cases").exists() and not (tmp_path / "results.csv").exists()
    again = st.run_stability(tmp_path, ["lqr", "stanley"], grid)
    assert again.n_computed == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "stability.csv"), pd.read_csv(full / "stability.csv"))


@pytest.mark.parametrize("args, option", [
    (["--offsets", "0,abc"], "--offsets"),
    (["--offsets", "0,9"], "--offsets"),
    (["--headings", "60"], "--headings"),
    (["--speeds-kmh", "0"], "--speeds-kmh"),
    (["--speeds-kmh", "40,40"], "--speeds-kmh"),
    (["--reading", "wet-road"], "--reading"),
    (["--plant", "boat"], "--plant"),
    (["--jobs", "0"], "--jobs"),
    (["--duration-s", "4"], "--green-within-s"),
    (["--friction-margin", "1.5"], "--friction-margin"),
    (["--mu", "-1"], "--mu"),
])
def test_bad_input_exits_2_naming_the_option(tmp_path, capsys, args, option):
    out = tmp_path / "never"
    assert main(["stability", "--controllers", "lqr", "--quick", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert option in err and err.count("\n") == 1
    assert not out.exists()  # nothing ran


def test_unknown_controller_exits_2(tmp_path, capsys):
    assert main(["stability", "--controllers", "lqr,no-such-law", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--controllers" in err and "no-such-law" in err


def test_reproduce_maps_the_issue_controllers_and_all_are_registered():
    from pathfollow.controllers.registry import controller_names
    from pathfollow.experiments.reproduce import STABILITY_CONTROLLERS

    assert set(STABILITY_CONTROLLERS) == {"stanley", "smc", "sta", "sta-rate", "lqr", "mpc"}
    assert set(STABILITY_CONTROLLERS) <= set(controller_names())


@pytest.mark.slow
def test_reproduce_hook_writes_the_maps_into_its_report(tmp_path):
    from pathfollow.experiments.reproduce import reproduce
    from pathfollow.reports.reproduce_report import write_reproduce

    with pytest.raises(ValidationError):  # an unknown name is an error before any run, never silently dropped
        reproduce(quick=True, controllers=("stanley",), readings=("eq14",), stability_dir=tmp_path / "bad", stability_controllers=("lqr", "no-such-law"))
    res = reproduce(quick=True, controllers=("stanley",), readings=("eq14",), stability_dir=tmp_path / "stability", stability_controllers=("lqr",))
    assert res.stability is not None and {r["controller"] for r in res.stability.table} == {"lqr"}
    assert res.stability.grid == st.StabilityGrid.quick() and res.stability.reading == "eq14" and res.stability.plant == "dual-track"
    write_reproduce(tmp_path, res)
    assert (tmp_path / "stability" / "stability.csv").is_file() and (tmp_path / "stability" / "figures" / "stability_lqr_offset.png").is_file()
    assert "Stability maps" in (tmp_path / "report.md").read_text()


# ---------------------------------------------------------------- green means pass: a limit cycle is never green

def _cell_output(steer_cycles: bool | str):
    """A run's output, made by hand: |e| decays below the band by 2 s; the steer either limit-cycles at
    the rate limit (a triangle between +-8 deg at 25 deg/s) the whole run, or chatters ("chatter": 5 Hz,
    +-0.3 deg, far from either limit), or follows a gentle sine."""
    import types

    from pathfollow.metrics.summary import compute_metrics
    from pathfollow.metrics.verdict import with_verdict
    from pathfollow.params.vehicle import C_CLASS

    t = np.arange(0.0, 10.0, 0.01)
    rate, amplitude = C_CLASS.max_steer_rate, math.radians(8.0)
    phase = (t / (4.0 * amplitude / rate)) % 1.0
    steer = amplitude * np.where(phase < 0.5, 4.0 * phase - 1.0, 3.0 - 4.0 * phase) if steer_cycles is True else 0.02 * np.sin(t)
    if steer_cycles == "chatter":
        steer = math.radians(0.3) * np.sin(2 * np.pi * 5.0 * t)
    zero = np.zeros_like(t)
    cols = {"t": t, "lateral_error": 0.5 * np.exp(-2.0 * t), "yaw_rate": zero, "yaw_rate_ref": zero, "steer": steer, "heading_error": zero,
            "beta": zero, "ay": zero, "step_time_us": zero + 1.0}
    metrics = with_verdict({"status": "completed", **compute_metrics(cols, vehicle=C_CLASS, control_dt=0.01)})
    return types.SimpleNamespace(result=types.SimpleNamespace(columns=cols), metrics=metrics)


@pytest.mark.parametrize("cycles", [True, "chatter", False])
def test_a_cell_that_settles_while_its_steer_limit_cycles_is_not_green(cycles):
    grid = st.StabilityGrid(offsets_m=(0.5,), headings_deg=(0.0,), speeds_kmh=(50.0,))
    cell = next(c for c in st.stability_cells(["lqr"], grid) if c.grid == "offset" and c.road == "straight")
    output = _cell_output(cycles)
    record = {"status": "completed", **{k: output.metrics[k] for k in ("oscillation", "cone_hits")}, **st._cell_figures(grid)(output)}
    row = st.cell_row(cell, record, grid, "eq14", "dual-track")
    assert row["settled"] and row["settle_time_s"] < grid.green_within_s  # it does settle within the band, in time
    assert row["green"] is (not cycles)
    want = {True: ("fail", "oscillation"), "chatter": ("fail", "chatter"), False: ("pass", None)}[cycles]
    assert (row["verdict"], row["verdict_reason"]) == want
    # the chatter is far from both limits: the limit-cycle flag cannot see it, the hold window's steer travel does
    assert output.metrics["oscillation"] is (cycles is True)
    if cycles == "chatter":
        assert record["hold_steer_tv_per_s"] == pytest.approx(4 * 5.0 * math.radians(0.3), rel=0.02)  # 4 A f of a sine
    assert (record["verdict"], record["verdict_reason"]) == (row["verdict"], row["verdict_reason"])  # the sweep record says the same
