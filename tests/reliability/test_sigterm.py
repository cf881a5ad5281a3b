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
    """One random SIGTERM per command (run, sweep, stability, tune, --dask-local), each resumed; `python
    benchmarks/kill_matrix.py` runs 20 moments of each of kill -9, SIGINT and SIGTERM (SIGINT at random
    moments is also in test_interrupts.py; kill -9 in tests/cli/test_cli_sweep.py and tests/experiments/test_tuning_resume.py)."""
    pytest.importorskip("distributed")
    pytest.importorskip("optuna")
    report = tmp_path / "matrix.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "kill_matrix.py"), "--repeats", "1", "--signals", "SIGTERM", "--json", str(report)],
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "5/5 interrupted commands resumed" in done.stdout, done.stdout


def test_an_interrupt_swallowed_while_the_cli_loads_is_raised_before_the_command_runs(tmp_path, capsys):
    """A signal whose KeyboardInterrupt lands where it is swallowed (an ``Exception ignored in ...`` callback:
    one sweep in the kill matrix exited 0 after a SIGTERM at 0.4 s) is recorded by the handler and raised
    again by the CLI before the command runs, and by a sweep after its next finished case."""
    from pathfollow import interrupts
    from pathfollow.cli import main

    interrupts.PENDING.append(interrupts.Terminated)  # as _on_sigterm records it
    assert main(["run", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--out", str(tmp_path / "run")]) == 143
    assert capsys.readouterr().err.strip() == "pathfollow: terminated"
    assert not (tmp_path / "run" / "metrics.json").exists() and interrupts.PENDING == []
    assert main(["run", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--out", str(tmp_path / "run")]) == 0


def test_a_sweep_stops_at_the_next_finished_case_after_a_swallowed_interrupt(tmp_path, capsys, monkeypatch):
    from pathfollow import interrupts
    from pathfollow.cli import main
    from pathfollow.experiments import sweep_run

    real = sweep_run._commit_record
    seen = []

    def swallowed_during_the_first_case(*args):
        if not seen:
            interrupts.PENDING.append(KeyboardInterrupt)  # arrived during the first case, its raise swallowed somewhere
        seen.append(args)
        return real(*args)

    monkeypatch.setattr(sweep_run, "_commit_record", swallowed_during_the_first_case)
    out = tmp_path / "sweep"
    code = main(["sweep", "--scenario", "straight", "--speed-kmh", "60", "--controller", "stanley", "--param", "controller.k=1,2,3,4",
                 "--workers", "1", "--out", str(out)])
    assert code == 130, capsys.readouterr().err
    assert len(list((out / "cases").glob("*.json"))) == 1  # the first case is committed; none after it ran
    assert interrupts.PENDING == []


def test_an_interrupt_python_cannot_propagate_is_recorded_not_printed(monkeypatch, capsys):
    """Issue 29: SIGINT inside a ctypes callback (numba's object cache) or an importlib callback was printed by
    Python as 'Exception ignored ... Traceback ... KeyboardInterrupt' (1 in about 56 tries at 0.9 s into a sweep):
    under install_sigterm it is recorded for the next check() instead, and other unraisable errors still print."""
    import sys

    from pathfollow import interrupts

    monkeypatch.setattr(sys, "unraisablehook", sys.__unraisablehook__)
    monkeypatch.setattr(interrupts, "PENDING", [])
    import signal

    monkeypatch.setattr(signal, "signal", lambda *a: None)  # leave this process's handlers as they are
    interrupts.install_sigterm()
    assert sys.unraisablehook is interrupts._unraisable

    class Boom:  # an exception in __del__ is unraisable: Python hands it to sys.unraisablehook
        def __init__(self, exc):
            self.exc = exc

        def __del__(self):
            raise self.exc

    Boom(KeyboardInterrupt())
    assert interrupts.PENDING == [KeyboardInterrupt] and capsys.readouterr().err == ""
    with pytest.raises(KeyboardInterrupt):
        interrupts.check()
    Boom(ValueError("other"))
    assert "ValueError" in capsys.readouterr().err


def test_a_tuning_stops_at_the_next_finished_trial_after_a_swallowed_interrupt(tmp_path, capsys, monkeypatch):
    """The CI kill matrix: SIGTERM at 1.84 s into `tune` was swallowed and the tuning ran on to exit 0, 3.9 s later
    (tune checked nowhere between trials). Now each finished trial checks, and the trial is kept for the resume."""
    from pathfollow import interrupts
    from pathfollow.cli import main
    from pathfollow.experiments import tuning_storage

    real = tuning_storage.TrialStore.commit
    seen = []

    def swallowed_during_the_first_trial(self, *args, **kwargs):
        if not seen:
            interrupts.PENDING.append(interrupts.Terminated)  # arrived during the first trial, its raise swallowed somewhere
        seen.append(args)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(tuning_storage.TrialStore, "commit", swallowed_during_the_first_trial)
    out = tmp_path / "tune"
    code = main(["tune", "--controller", "stanley", "--train", "straight", "--test", "straight", "--budget", "6", "--batch-size", "1",
                 "--workers", "1", "--out", str(out)])
    assert code == 143, capsys.readouterr().err
    assert len(seen) == 1  # the first trial committed, none after it ran
    assert interrupts.PENDING == []


def test_an_interrupt_swallowed_after_the_last_check_is_reported_at_the_end(capsys, monkeypatch):
    """A command whose last check had passed when the signal's raise was swallowed: it exits as interrupted
    (its files are written), not 0."""
    from pathfollow import interrupts
    from pathfollow.cli import listings, main

    real = listings.cmd_controllers

    def swallowed(args):
        out = real(args)
        interrupts.PENDING.append(KeyboardInterrupt)
        return out

    monkeypatch.setattr(listings, "cmd_controllers", swallowed)
    assert main(["controllers"]) == 130
    assert capsys.readouterr().err.strip().splitlines()[-1] == "pathfollow: interrupted"
