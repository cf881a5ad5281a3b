"""Issue 29 item 3: a results folder belongs to one plan, and one writer at a time.

``sweep`` and ``stability`` write ``DIR/plan.json`` (the command kind and a digest of the sorted
case keys) on entry: another plan entering the folder is exit 2 naming the folder and what it
belongs to; a resume of the same plan goes on. While one writes, ``DIR/.lock`` is held
(fcntl.flock): a second writer of the same plan is exit 2 with a clear line."""

from __future__ import annotations

import fcntl
import json
import os


from pathfollow.cli import main

CASE = ["--scenario", "straight", "--controller", "stanley", "--speed-kmh", "60"]


def _sweep(out, ks):
    return main(["sweep", *CASE, "--param", f"controller.k={ks}", "--workers", "1", "--out", str(out)])


def _no_simulation(monkeypatch):
    import pathfollow.sim.simulator as simulator

    def refuse(*a, **k):  # the refusal comes before any work
        raise AssertionError("a simulation started")

    monkeypatch.setattr(simulator, "simulate", refuse)


def test_another_sweep_plan_is_refused_and_the_first_folder_kept(tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    assert _sweep(out, "1,2") == 0
    plan = json.loads((out / "plan.json").read_text())
    assert plan["kind"] == "sweep" and plan["n_cases"] == 2
    sweep_json, tables = (out / "sweep.json").read_bytes(), (out / "results.parquet").read_bytes()
    capsys.readouterr()
    _no_simulation(monkeypatch)
    assert _sweep(out, "3,4") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and "sweep of 2 cases" in err, err
    assert (out / "sweep.json").read_bytes() == sweep_json and (out / "results.parquet").read_bytes() == tables


def test_stability_into_a_sweep_folder_is_refused(tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    assert _sweep(out, "1,2") == 0
    tables = (out / "results.parquet").read_bytes()
    capsys.readouterr()
    _no_simulation(monkeypatch)
    assert main(["stability", "--controllers", "stanley", "--quick", "--jobs", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err and "sweep" in err, err
    assert (out / "results.parquet").read_bytes() == tables and not (out / "stability.csv").exists()


def test_a_resume_of_the_same_plan_goes_on(tmp_path, capsys):
    out = tmp_path / "s"
    assert _sweep(out, "1,2") == 0
    assert _sweep(out, "2,1") == 0  # the same cases in another order: the same plan
    assert "0 run now, 2 done before" in capsys.readouterr().out


def test_a_second_writer_of_the_same_plan_is_refused_while_the_first_writes(tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    assert _sweep(out, "1,2") == 0
    capsys.readouterr()
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT)  # a writer holding the folder (flock: per open file)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _no_simulation(monkeypatch)
        (out / "cases" / os.listdir(out / "cases")[0]).unlink()  # there is work to do
        assert _sweep(out, "1,2") == 2
    finally:
        os.close(fd)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another pathfollow process" in err and str(out) in err, err
