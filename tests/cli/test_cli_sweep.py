"""`pathfollow sweep` and `sweep-plot` from the command line: nothing lost, bad input refused up front."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.experiments.sweep_run import SCALAR_METRICS, TIMING_METRICS

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _plan(tmp_path, duration: float, name="plan.toml") -> Path:
    masses = ", ".join(str(1270 + 40 * i) for i in range(13))
    path = tmp_path / name
    path.write_text(f"""
[base]
scenario = "dlc-120"
controller = "stanley"
plant = "linear-single-track"
[base.sim]
duration = {duration}
initial_offset = 0.3
[axes]
"plant.mass" = [{masses}]
"controller.k" = [0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5, 5]
""")
    return path


def _spawn(*args):
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-m", "pathfollow.cli", "sweep", *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def _wait_reported(proc, n: int) -> int:
    """Read the progress lines until ``n`` cases are reported done; returns the count reported."""
    for line in proc.stderr:
        m = re.search(r"\] (\d+)/\d+ done", line)
        if m and int(m.group(1)) >= n:
            return int(m.group(1))
    raise AssertionError(f"the sweep ended before {n} cases were reported ({proc.wait()})")


def _comparable(path: Path) -> pd.DataFrame:
    table = pd.read_parquet(path)
    return table[~table["metric"].isin(TIMING_METRICS)].drop(columns=["wall_s"]).reset_index(drop=True)


def _summary(out: str) -> tuple[int, int]:
    m = re.search(r"(\d+) cases \((\d+) run now, (\d+) done before\)", out)
    assert m, out
    return int(m.group(2)), int(m.group(3))


def _children(pid: int) -> list[int]:
    """Process IDs whose parent is ``pid`` (Linux /proc; none elsewhere)."""
    found = []
    for entry in (Path("/proc").iterdir() if Path("/proc/self/stat").exists() else ()):
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited (its new parent has not reaped it yet)


def test_kill_9_then_rerun_computes_only_the_rest_and_gives_the_same_table(tmp_path, capsys):
    plan = _plan(tmp_path, duration=5.0)
    assert main(["sweep", str(plan), "--out", str(tmp_path / "whole"), "--workers", "2"]) == 0
    assert _summary(capsys.readouterr().out) == (130, 0)
    with _spawn(plan, "--out", tmp_path / "killed", "--workers", "2") as proc:
        reported = _wait_reported(proc, 40)
        workers = _children(proc.pid)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # the pool's workers do not outlive their killed parent (checked where /proc lists processes)
    assert len(workers) == 2 or not Path("/proc/self/stat").exists()
    deadline = time.monotonic() + 5.0
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in workers), workers
    kept = len(list((tmp_path / "killed" / "cases").glob("*.json")))
    assert 40 <= reported <= kept < 130  # every case reported done was committed first
    assert main(["sweep", str(plan), "--out", str(tmp_path / "killed"), "--workers", "2"]) == 0
    assert _summary(capsys.readouterr().out) == (130 - kept, kept)
    whole, resumed = _comparable(tmp_path / "whole" / "results.parquet"), _comparable(tmp_path / "killed" / "results.parquet")
    assert len(whole) == 130 * (len(SCALAR_METRICS) - len(TIMING_METRICS)) and whole["case_id"].nunique() == 130
    pd.testing.assert_frame_equal(whole, resumed)
    # polars reads the same table
    pl = pytest.importorskip("polars")
    frame = pl.read_parquet(tmp_path / "killed" / "results.parquet")
    assert frame.columns[:5] == ["case_id", "plant.mass", "controller.k", "metric", "value"] and frame.height == len(pd.read_parquet(tmp_path / "killed" / "results.parquet"))
    assert frame.filter(pl.col("metric") == "iwpei")["value"].to_list() == whole[whole["metric"] == "iwpei"]["value"].to_list()


def test_sigint_stops_within_two_seconds_keeps_what_finished_and_says_how_to_resume(tmp_path):
    plan = _plan(tmp_path, duration=30.0)
    with _spawn(plan, "--out", tmp_path / "s", "--workers", "2") as proc:
        _wait_reported(proc, 6)
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=10)
        stopped = time.perf_counter() - t0
        err = proc.stderr.read()
    assert rc == 130 and stopped < 2.0, (rc, stopped, err)
    assert "resume with: pathfollow sweep" in err and str(tmp_path / "s") in err
    kept = len(list((tmp_path / "s" / "cases").glob("*.json")))
    assert 6 <= kept < 130


def test_a_bad_axis_value_is_refused_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "bad"
    args = ["sweep", "--scenario", "dlc-120", "--controller", "stanley", "--plant", "linear-single-track", "--out", str(out)]
    assert main([*args, "--param", "scenario.speed_kmh=60,300"]) == 2
    err = capsys.readouterr().err
    assert "scenario.speed_kmh=300" in err and err.count("\n") == 1
    assert not out.exists()  # the valid case is not recorded as an error (nothing is recorded)
    assert main([*args, "--param", "plant.mass=1270,1470", "--param", "plant.mass=1670"]) == 2
    assert "plant.mass" in capsys.readouterr().err
    assert main([*args, "--param", "plant.mass=1270,1470,1270"]) == 2
    assert "given twice" in capsys.readouterr().err
    plan = _plan(tmp_path, duration=1.0)
    assert main(["sweep", str(plan), "--mass", "1500", "--out", str(out)]) == 2
    assert "--mass" in capsys.readouterr().err
    assert main(["sweep", str(plan), "--out", str(out), "--dask-local", "0"]) == 2
    assert main(["sweep", str(plan), "--out", str(out), "--dask-local", "2", "--workers", "2"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert not out.exists()


def test_sweep_plot_draws_each_axis_and_a_heat_map(tmp_path, capsys):
    out = tmp_path / "s"
    args = ["sweep", "--scenario", "dlc-120", "--controller", "stanley", "--plant", "linear-single-track", "--out", str(out)]
    assert main([*args, "--param", "controller.k=1,3", "--param", "plant.tire=A,B", "--param", "sim.duration=2.0", "--workers", "1"]) == 0
    assert "4 completed" in capsys.readouterr().out
    assert main(["sweep-plot", str(out), "--metric", "rms_lateral_error_m"]) == 0
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["sweep_rms_lateral_error_m_vs_controller_k.png", "sweep_rms_lateral_error_m_vs_plant_tire.png", "sweep_rms_lateral_error_m_vs_sim_duration.png"]
    assert main(["sweep-plot", str(out), "--metric", "iwpei", "--x", "controller.k", "--y", "plant.tire"]) == 0
    heat = out / "figures" / "sweep_iwpei_controller_k_x_plant_tire.png"
    assert heat.read_bytes()[:4] == b"\x89PNG" and heat.stat().st_size > 5000
    capsys.readouterr()
    assert main(["sweep-plot", str(out), "--metric", "nosuch"]) == 2
    assert "--metric" in capsys.readouterr().err
    assert main(["sweep-plot", str(out), "--metric", "iwpei", "--x", "plant.mass"]) == 2
