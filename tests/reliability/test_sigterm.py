"""Issue 29: SIGTERM (a service manager, ``kill``, a batch system's time limit) killed the process at
once and left the run's staging folder with a partial trace. Now it is a stop request handled as
Ctrl-C (:mod:`pathfollow.interrupts`): one line, exit 143, the staging folder removed, an earlier
complete pair untouched; and the kill/interrupt matrix (benchmarks/kill_matrix.py) resumes every
interrupted command to the uninterrupted table."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

CONSOLE = [sys.executable, "-c", "import sys; from pathfollow.entry import main; sys.exit(main())"]
ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("entry", [CONSOLE, [sys.executable, "-m", "pathfollow"], [sys.executable, "-m", "pathfollow.cli"]])
def test_sigterm_mid_run_removes_the_staging_folder_and_keeps_the_old_pair(tmp_path, entry):
    out = tmp_path / "run"
    earlier = ["run", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--out", str(out)]
    assert subprocess.run([*entry, *earlier], capture_output=True).returncode == 0
    argv = ["run", "--scenario", "handling", "--controller", "stanley", "--out", str(out)]
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = subprocess.Popen([*entry, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t_end = time.monotonic() + 120
        while not any(p.name.startswith(".run-") for p in out.iterdir()):  # simulating: the trace streams into staging
            assert proc.poll() is None and time.monotonic() < t_end, proc.communicate()
            time.sleep(0.02)
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err[-2000:]
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "pathfollow: terminated", err[-2000:]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no staging folder, the old pair as it was


@pytest.mark.slow
def test_the_kill_matrix_resumes_every_interrupted_command_to_the_uninterrupted_table(tmp_path):
    """One random moment per signal (kill -9, SIGINT, SIGTERM) and command (run, sweep, stability, tune,
    --dask-local); `python benchmarks/kill_matrix.py` runs 20 of each."""
    pytest.importorskip("distributed")
    pytest.importorskip("optuna")
    report = tmp_path / "matrix.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "kill_matrix.py"), "--repeats", "1", "--json", str(report)],
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "15/15 interrupted commands resumed" in done.stdout, done.stdout
