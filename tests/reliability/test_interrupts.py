"""Issue 29 items 1 and 6: Ctrl-C stops any run (CasADi's IPOPT swallows it otherwise), and a
controller's SystemExit (any BaseException but KeyboardInterrupt) is the run's named error."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest


def _wait_for_staging(out, proc, limit=120.0):
    """Until the run has started simulating (its staging directory exists)."""
    t_end = time.monotonic() + limit
    while time.monotonic() < t_end:
        if out.exists() and any(p.name.startswith(".run-") for p in out.iterdir()):
            return
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before it was interrupted: {proc.communicate()}")
        time.sleep(0.05)
    raise AssertionError("the run never started")


def test_sigint_stops_an_ipopt_run_within_two_seconds(tmp_path):
    pytest.importorskip("casadi")
    out = tmp_path / "ipopt"
    proc = subprocess.Popen([sys.executable, "-m", "pathfollow.cli", "run", "--scenario", "dlc-120", "--controller", "mpc-ipopt",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_staging(out, proc)
        time.sleep(1.5)  # well inside the solves (the run takes about 9 s)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0, err
    assert took < 2.0, f"{took:.2f} s from SIGINT to exit"
    assert "interrupted" in err
    metrics = out / "metrics.json"
    assert not metrics.exists() or json.loads(metrics.read_text()).get("status") != "completed"


_EXITING = '''
import dataclasses
import pathfollow as pf


@dataclasses.dataclass(frozen=True)
class ExitingParams(pf.Params):
    kind = "exits-in-compute"
    k: float = pf.param(1.0, "-", "unused")


@pf.register_controller
class Exiting(pf.Controller):
    name = "exits-in-compute"
    description = "raises SystemExit(0) in compute (issue 29 item 6)"
    params_type = ExitingParams

    def compute(self, m):
        raise SystemExit(0)
'''

CASE = ["--scenario", "straight", "--controller", "exits-in-compute", "--speed-kmh", "60"]


@pytest.mark.parametrize("command", [
    ["run", *CASE],
    ["sweep", *CASE, "--param", "controller.k=1,2", "--workers", "1"],
    ["compare", "--scenario", "straight", "--controllers", "stanley,exits-in-compute", "--workers", "1"],
])
def test_system_exit_in_compute_is_the_runs_named_error(tmp_path, command):
    plugin = tmp_path / "exiting.py"
    plugin.write_text(_EXITING)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "--plugin", str(plugin), *command, "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    if command[0] == "run":  # exit 1, one line naming the controller, no result
        assert proc.returncode == 1, proc.stderr
        assert "exits-in-compute" in proc.stderr and "SystemExit" in proc.stderr and "Traceback" not in proc.stderr
        assert not (out / "metrics.json").exists()
        return
    assert proc.returncode == 0, proc.stderr  # a batch: the case is an error row, the others are results
    import pandas as pd

    table = out / ("results.parquet" if command[0] == "sweep" else "table.csv")
    frame = pd.read_parquet(table) if table.suffix == ".parquet" else pd.read_csv(table)
    text = frame.to_csv()
    assert "error" in text and "SystemExit" in text and "exits-in-compute" in text, text[:2000]


_CONSOLE_SCRIPT = "import sys; from pathfollow.entry import main; sys.exit(main())"  # what pip's `pathfollow` script runs


def _interrupted(argv: list[str], after_s: float, psutil=None):
    """``pathfollow ARGV`` as the console script runs it, sent SIGINT ``after_s`` seconds in: (return code,
    stderr, seconds from the signal to the exit, the process's children just before the signal)."""
    proc = subprocess.Popen([sys.executable, "-c", _CONSOLE_SCRIPT, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(after_s)
        children = psutil.Process(proc.pid).children(recursive=True) if psutil is not None else []
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode == 0:
        pytest.skip(f"the command finished within {after_s} s, before the interrupt")
    return proc.returncode, err, took, children


@pytest.mark.slow
@pytest.mark.parametrize("after_s", [0.3, 0.5, 0.8, 1.1, 1.4, 2.0])
def test_sigint_while_the_cli_loads_is_one_line_and_exit_130(tmp_path, after_s):
    """Issue 29: Ctrl-C in the first second of a sweep (imports, the parser, the plan) was a 16-57 line
    traceback and exit -2 (SIGINT), from 0.1 s to 1.3 s on this machine; from 1.5 s on it was already one
    line. The interpreter's own start (site's .pth imports, the first ~0.1 s) is before any of our code."""
    code, err, took, _ = _interrupted(["sweep", "--scenario", "dlc-120", "--controller", "sta-rate", "--param", "plant.mass=1270,1470,1670,1870",
                                       "--workers", "2", "--out", str(tmp_path / "sweep")], after_s)
    assert code == 130, err[-2000:]
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("pathfollow: interrupted"), err[-2000:]
    assert took < 2.0, f"{took:.2f} s from SIGINT to exit"


@pytest.mark.slow
@pytest.mark.parametrize("after_s", [3.0, 8.0])
def test_sigint_stops_a_dask_local_sweep_at_once_and_leaves_no_process(tmp_path, after_s):
    """Issue 29: `--dask-local` took about 10 s to stop (4-6 s here), printed Dask's tracebacks
    (`Nanny failed to start`, `AssertionError: Status.init` at exit) and could leave a worker behind.
    Now its workers are killed on the interrupt: measured 0.5-1.7 s from SIGINT to exit, one line."""
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    # 96 handling runs (139 s of driving each): 15-30 s of work on 2 workers, so the interrupt lands mid-sweep
    code, err, took, children = _interrupted(
        ["sweep", "--scenario", "handling", "--controller", "sta-rate", "--param", "plant.mass=1270,1370,1470,1570,1670,1770,1870,1970,2070,2170,2270,2370",
         "--param", "plant.tire=A,B", "--param", "plant.friction=0.7,0.8,0.9,1.0", "--dask-local", "2", "--out", str(tmp_path / "sweep")], after_s, psutil)
    assert code == 130, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    assert err.strip().splitlines()[-1].startswith("pathfollow: interrupted"), err[-3000:]
    assert took < 3.0, f"{took:.2f} s from SIGINT to exit"  # the 2 s promise plus Dask's own process teardown
    time.sleep(1.0)
    left = [c.pid for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert left == [], f"processes left behind: {left}"


def test_an_interrupt_during_the_clusters_graceful_close_kills_it_at_once(monkeypatch):
    """Issue 29: Ctrl-C or SIGTERM after every case of a `--dask-local` sweep was done, while the cluster closed
    gracefully, took 10.2-10.4 s to stop (Dask's own close at exit waited out its timeout); the kill matrix
    found it. Now the interrupted close kills the cluster's processes as an interrupt mid-sweep does."""
    pytest.importorskip("distributed")
    from pathfollow.experiments import executor_dask

    killed, closes = [], []

    class Client:
        def close(self, timeout):
            closes.append(("client", timeout))

    class Cluster:
        pathfollow_children = {1}

        def close(self, timeout):
            closes.append(("cluster", timeout))
            if len(closes) == 2:  # the graceful close is interrupted
                raise KeyboardInterrupt

    monkeypatch.setattr(executor_dask, "_kill_children_since", lambda before: killed.append(before))
    with pytest.raises(KeyboardInterrupt):
        executor_dask._stop(Client(), Cluster(), interrupted=False)
    assert killed == [{1}] and closes[:2] == [("client", 2), ("cluster", 5)] and ("cluster", 0.5) in closes


@pytest.mark.slow
def test_the_killed_workers_of_an_interrupted_local_cluster_are_not_restarted():
    """The dask-local interrupt above was flaky (2 in 16 under load, 1 in 20 idle: 10.9-11.7 s to stop, or a
    resource_tracker warning as the last line): a nanny that saw its killed worker exit before the cluster's
    close reached it started a new one, the 0.5 s close timed out and Dask's close at exit waited 10 s. The
    interrupted stop now marks the nannies closing first; left alone (no close), a nanny restarts within a second."""
    pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    import logging

    from pathfollow.experiments import executor_dask

    levels = {name: logging.getLogger(name).level for name in ("distributed", "tornado", "asyncio")}
    client, cluster = executor_dask._connect(None, 1)
    try:
        executor_dask._no_restarts(cluster)
        executor_dask._kill_children_since(cluster.pathfollow_children)
        time.sleep(2.0)
        started = [p.pid for p in psutil.Process().children(recursive=True)
                   if p.pid not in cluster.pathfollow_children and p.status() != psutil.STATUS_ZOMBIE
                   and not any("resource_tracker" in part for part in p.cmdline())]
    finally:
        executor_dask._stop(client, cluster, True)
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)
    assert started == [], f"worker processes started again after the kill: {started}"
