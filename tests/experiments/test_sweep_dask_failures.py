"""Dask failure paths (issue 26, item 3): files resolved on the client, a lost scheduler is a non-zero exit."""

import socket
import subprocess
import time

import numpy as np
import pandas as pd
import pytest

from pathfollow.errors import ValidationError
from pathfollow.experiments.case import Case
from pathfollow.experiments.executor_dask import client_paths

distributed = pytest.importorskip("distributed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_client_paths_are_absolute_and_checked(tmp_path, monkeypatch):
    (tmp_path / "road.csv").write_text("x,y\n0,0\n")
    monkeypatch.chdir(tmp_path)
    case = client_paths(Case(scenario=None, path_file="road.csv", plant="linear-single-track"))
    assert case.path_file == str(tmp_path / "road.csv")
    assert client_paths(Case(scenario="dlc-120")) == Case(scenario="dlc-120")
    with pytest.raises(ValidationError, match="no such file"):
        client_paths(Case(scenario=None, path_file="elsewhere.csv"))
    with pytest.raises(ValidationError, match="--plant"):
        client_paths(Case(scenario="dlc-120", plant="fmu:missing.fmu"))


def test_relative_path_from_another_cwd_and_a_killed_scheduler(tmp_path):  # about 7 s
    """A real scheduler and worker (the worker in a folder of its own); the sweep's path is relative to the client's folder."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    (tmp_path / "worker").mkdir()
    (tmp_path / "data").mkdir()
    s = np.linspace(0.0, 200.0, 201)
    pd.DataFrame({"x": s, "y": 2.0 * np.sin(s / 30.0), "v_kmh": 60.0}).to_csv(tmp_path / "data" / "road.csv", index=False)
    sched = subprocess.Popen(["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen(["dask", "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"], cwd=tmp_path / "worker",
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=30)
        run = subprocess.run(["pathfollow", "sweep", "--path", "data/road.csv", "--controller", "stanley", "--plant", "linear-single-track",
                              "--param", "sim.seed=1,2", "--scheduler", address, "--out", "rel"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        table = pd.read_csv(tmp_path / "rel" / "results.csv")
        # data/road.csv does not exist in the worker's folder: only a client-side absolute path completes
        assert set(table.loc[table["metric"] == "status", "value"]) == {"completed"}
        seeds = ",".join(str(i) for i in range(1, 31))
        cmd = ["pathfollow", "sweep", "--scenario", "dlc-120", "--controller", "stanley", "--param", f"sim.seed={seeds}", "--scheduler", address, "--out", "big"]
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        cases = tmp_path / "big" / "cases"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(list(cases.glob("*.json")) if cases.is_dir() else []) < 3:
            time.sleep(0.05)
        sched.kill()
        out, err = proc.communicate(timeout=60)
        committed = len(list(cases.glob("*.json")))
        assert 3 <= committed < 30, "the sweep finished before the scheduler was killed"
        assert proc.returncode == 1, err
        assert "scheduler" in err and "was lost" in err and "resume with" in err and "worker process died" not in err + out
        assert not list(cases.glob("*.error.json"))  # the unfinished cases are not error records
        # the committed cases are kept: a re-run on the local pool skips them
        again = subprocess.run([*cmd[:-4], "--workers", "2", "--out", "big"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert again.returncode == 0, again.stderr
        assert f"{committed} done before" in again.stderr
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait()
