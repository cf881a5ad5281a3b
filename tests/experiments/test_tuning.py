"""pathfollow tune: fixed normalisers, worst case, search spaces, determinism, cache (issue 12)."""

import math

import pandas as pd
import pytest

from pathfollow.controllers.registry import controller_class, controller_names
from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case, run_case
from pathfollow.experiments.tuning import pool_evaluator, search_space, tune
from pathfollow.experiments.tuning_score import fixed_normalisers, run_score
from pathfollow.metrics import iwpei as iw
from pathfollow.params.vehicle import C_CLASS

TUNED_AT_LEAST = ("stanley", "smc", "mpc", "sta", "sta-rate", "lqr")


def test_fixed_normalisers_of_a_circle_are_its_yaw_rate_and_eq8_steer():
    # independent truth: on a circle every reference value is constant; eq. 8 from Table I by hand
    radius, kmh = 80.0, 50.0
    v = kmh / 3.6
    norm = fixed_normalisers(Case(scenario="circle", scenario_params={"radius_m": radius, "speed_kmh": kmh}))
    m, lf, lr, mu = C_CLASS.mass, C_CLASS.cg_to_front_axle, C_CLASS.cg_to_rear_axle, C_CLASS.friction
    cf, cr = mu * C_CLASS.cornering_stiffness_front, mu * C_CLASS.cornering_stiffness_rear
    k_us = m / (lf + lr) * (lr / cf - lf / cr)
    assert norm.norm_error == pytest.approx(v / radius, rel=1e-6)
    assert norm.norm_steer == pytest.approx((lf + lr) / radius + k_us * v * v / radius, rel=1e-6)
    e_max, d_max, e = 2.0, math.radians(20.0), v / radius
    assert norm.worst == pytest.approx((e_max + e) / e / 3 + (e_max + e) / (2 * e) / 3 + d_max / norm.norm_steer / 3, rel=1e-9)


def test_straight_road_uses_the_floors():
    norm = fixed_normalisers(Case(scenario="straight"))
    assert (norm.norm_error, norm.norm_steer) == (0.05, 0.01)


def test_run_score_is_iwpei_on_the_fixed_normalisers_and_worst_on_failure():
    case = Case(scenario="slalom", controller="stanley")
    out = run_case(case)
    norm = fixed_normalisers(case)
    m = out.metrics
    score, value = run_score(m, norm)
    expected = iw.iwpei(m["iate"], m["iape"], m["iasa"], m["duration_s"], norm.norm_error, norm.norm_steer)
    assert m["status"] == "completed" and value == pytest.approx(expected, rel=1e-12) and score == value
    assert value != pytest.approx(m["iwpei"], rel=1e-3)  # not the run's own normalisers
    assert run_score({**m, "status": "off-path"}, norm) == (norm.worst, None)
    assert run_score(None, norm) == (norm.worst, None)


@pytest.mark.parametrize("name", controller_names())
def test_search_space_is_valid_with_defaults_inside(name):
    ptype = controller_class(name).params_type
    if name in TUNED_AT_LEAST:
        assert ptype.search_space, name
    if not ptype.search_space:
        pytest.skip(f"{name} declares no search space")
    defaults = ptype().to_dict()
    for dim in search_space(name):
        assert dim.low <= defaults[dim.name] <= dim.high
        ptype().replace(**{dim.name: dim.low})  # both ends are values the parameter accepts
        ptype().replace(**{dim.name: dim.high})


def test_untunable_and_bad_arguments_fail_before_any_run():
    with pytest.raises(ValidationError, match="budget"):
        tune("stanley", ["slalom"], ["dlc-120"], budget=0)
    with pytest.raises(ValidationError, match="no-such-road"):
        tune("stanley", ["slalom"], ["no-such-road"], budget=2)
    with pytest.raises(ValidationError, match="reading"):
        tune("stanley", ["slalom"], ["dlc-120"], budget=2, reading="eq15")


def test_same_seed_same_gains_on_any_evaluator_and_consistent_scores():
    kw = dict(budget=6, seed=3, batch_size=3, reading="no-rate-limit")
    a = tune("sta-rate", ["slalom"], ["dlc-120"], evaluate=pool_evaluator(1), **kw)
    b = tune("sta-rate", ["slalom"], ["dlc-120"], evaluate=pool_evaluator(2), **kw)
    assert a.tuned == b.tuned and a.trials == b.trials
    assert a.trials[0]["score"] == a.summary("train", "default")  # trial 0 is the defaults
    assert {k: a.trials[0][k] for k in a.defaults} == a.defaults
    best = min(a.trials, key=lambda r: r["score"])
    assert a.summary("train", "tuned") == best["score"] <= a.trials[0]["score"]  # rerun of the best trial repeats it exactly
    assert len({r["score"] for r in a.trials}) > 1
    c = tune("sta-rate", ["slalom"], ["dlc-120"], evaluate=pool_evaluator(1), **{**kw, "seed": 4})
    assert c.trials[1:] != a.trials[1:]


def test_cached_tune_does_not_retune(tmp_path, monkeypatch):
    from pathfollow.experiments.tuned_table import cached_tune

    monkeypatch.setenv("PATHFOLLOW_CACHE_DIR", str(tmp_path))
    calls = []

    def evaluate(cases):
        calls.append(len(cases))
        return pool_evaluator(1)(cases)

    kw = dict(budget=2, seed=0, reading="eq14", train=("slalom",), test=("dlc-120",))
    first, hit1 = cached_tune("stanley", evaluate=evaluate, **kw)
    n = len(calls)
    second, hit2 = cached_tune("stanley", evaluate=evaluate, **kw)
    assert (hit1, hit2) == (False, True) and len(calls) == n > 0
    assert second.to_dict() == first.to_dict()
    third, hit3 = cached_tune("stanley", evaluate=evaluate, **{**kw, "seed": 1})
    assert not hit3 and len(calls) > n


@pytest.mark.slow
def test_fair_table_files_and_report_section(tmp_path, monkeypatch):
    from pathfollow.experiments.gains_file import load_gains_file
    from pathfollow.experiments.tuned_table import TUNE_TEST, TUNE_TRAIN, tuned_table
    from pathfollow.reports.html import Report
    from pathfollow.reports.tuned_report import tuned_section, write_tuned

    monkeypatch.setenv("PATHFOLLOW_CACHE_DIR", str(tmp_path / "cache"))
    table = tuned_table(budget=1, seed=0, controllers=("stanley",), readings=("eq14",))
    assert [(r["scenario"], r["split"]) for r in table.rows] == [(s, "train") for s in TUNE_TRAIN] + [(s, "test") for s in TUNE_TEST]
    # budget 1 is the defaults alone: tuned == defaults, row for row
    assert all(r["score_tuned"] == r["score_default"] and r["status_tuned"] == r["status_default"] for r in table.rows)
    write_tuned(tmp_path / "out", table)
    assert load_gains_file(tmp_path / "out" / "tuned" / "eq14" / "gains.toml") == {"stanley": {"k": 9.0, "softening_speed": 1.0, "yaw_rate_gain": 0.0}}
    assert (tmp_path / "out" / "tuned" / "eq14" / "stanley" / "trials.csv").is_file()
    rep = Report("t")
    tuned_section(rep, table)
    text = rep.markdown()
    assert "Fair table" in text and "| eq14 | stanley |" in text
    assert tuned_table(budget=1, seed=0, controllers=("stanley",), readings=("eq14",)).from_cache == {"eq14/stanley": True}


def test_reproduce_tuned_checks_its_options_first(tmp_path, capsys):
    from pathfollow.cli import main

    assert main(["reproduce", "--tuned", "--budget", "0", "--out", str(tmp_path / "r")]) == 2
    assert "--budget" in capsys.readouterr().err and not (tmp_path / "r").exists()


@pytest.mark.slow
def test_dask_local_cluster_gives_the_pools_gains():
    from pathfollow.experiments.tuning_dask import dask_evaluator

    kw = dict(budget=4, seed=2, batch_size=2)
    pool = tune("stanley", ["slalom"], ["dlc-120"], evaluate=pool_evaluator(1), **kw)
    with dask_evaluator(local_workers=2) as evaluate:
        dask = tune("stanley", ["slalom"], ["dlc-120"], evaluate=evaluate, **kw)
    # the same trials and gains; scores to 1e-12, not bit for bit: a Dask worker is a new process whose
    # plant kernel comes from numba's disk cache, and a cached kernel differs from a freshly compiled
    # one in the last bits (fastmath; docs/fmu-plant.md notes 1.2e-12 over a 30 s run)
    assert len(dask.trials) == len(pool.trials)
    for a, b in zip(dask.trials, pool.trials):
        assert a.keys() == b.keys()
        for key in a:
            assert a[key] == (pytest.approx(b[key], rel=1e-12, abs=1e-15) if isinstance(b[key], float) else b[key]), (key, a, b)
    assert dask.tuned == pool.tuned


def test_bad_dask_options_are_exit_2(tmp_path, capsys):
    from pathfollow.cli import main

    base = ["tune", "--controller", "stanley", "--train", "slalom", "--test", "dlc-120", "--budget", "2", "--out", str(tmp_path / "t")]
    assert main([*base, "--dask-local", "0"]) == 2
    assert "--dask-local" in capsys.readouterr().err
    assert main([*base, "--scheduler", "localhost"]) == 2
    assert "tcp://HOST:PORT" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_tuned_sta_rate_beats_its_defaults_on_the_held_out_handling_course():
    res = tune("sta-rate", ["curvy", "slalom"], ["handling"], budget=8, seed=0, batch_size=4, evaluate=pool_evaluator(2))
    score = {(r["gains"], r["scenario"]): r["score"] for r in res.scores}
    assert res.summary("train", "tuned") < res.summary("train", "default")
    assert score["tuned", "handling"] < 0.95 * score["default", "handling"]


@pytest.mark.slow
def test_reproduce_tuned_writes_the_fair_table_into_the_report(tmp_path, monkeypatch, capsys):
    # the command's wiring, on one controller and one reading (the full table is docs/fair-tuning.md)
    import functools

    from pathfollow.cli import main
    from pathfollow.experiments import reproduce as rp
    from pathfollow.experiments import tuned_table as tt

    monkeypatch.setenv("PATHFOLLOW_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(rp, "reproduce", functools.partial(rp.reproduce, controllers=("stanley",), readings=("eq14",), stability_controllers=("stanley",)))
    monkeypatch.setattr(tt, "tuned_table", functools.partial(tt.tuned_table, controllers=("stanley",), readings=("eq14",)))
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--tuned", "--budget", "2", "--out", str(out)]) == 0
    rows = pd.read_csv(out / "table_tuned.csv")
    assert list(rows["scenario"]) == ["curvy", "slalom", "handling", "dlc-120"] and set(rows["budget"]) == {2}
    report = (out / "report.md").read_text()
    assert report.index("Fair table") < report.index("What the paper left open")
    assert "Fair table (--tuned)" in capsys.readouterr().out
