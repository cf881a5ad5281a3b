"""Issue 29: a full disk in `sweep`, `stability`, `certify`, `plot`, `plant-fmu` and `fmu export` was a
20-40 line traceback ending in ``internal error: OSError: [Errno 28]``, and `plant-fmu` left a truncated
FMU at ``--out``. Now: one line naming what could not be written, exit 1, no half-written file at the
target; the resumable commands say that their finished cases are kept, and a re-run with space
resumes to the table of an uninterrupted run.

Two real failures, no monkeypatching: a tmpfs of a few pages mounted in a private mount namespace
(``unshare -rm``, skipped where user namespaces are off), and the process's file-size limit
(``RLIMIT_FSIZE``: EFBIG from the kernel for any writer, pyarrow, matplotlib and zipfile included),
which works everywhere on Linux.
"""

from __future__ import annotations

import os
import resource
import shlex
import shutil
import signal
import subprocess
import sys

import pandas as pd
import pytest

from pathfollow.experiments.sweep_run import TIMING_METRICS

CLI = [sys.executable, "-m", "pathfollow"]
SWEEP = ["sweep", "--scenario", "dlc-120", "--controller", "stanley", "--param", "plant.mass=1400,1500,1600,1700", "--workers", "1"]


def _unshare_works(tmp_path) -> bool:
    if not sys.platform.startswith("linux") or shutil.which("unshare") is None:
        return False
    probe = tmp_path / "probe"
    probe.mkdir()
    done = subprocess.run(["unshare", "-rm", "sh", "-c", f"mount -t tmpfs -o size=16k tmpfs {shlex.quote(str(probe))}"],
                          capture_output=True, timeout=30)
    return done.returncode == 0


def _errors(stderr: str) -> list[str]:
    """stderr without the progress lines (``[ 0.7 s] 1/4 done``, ``sweep: 4 cases, ...``)."""
    return [line for line in stderr.splitlines() if line and not line.startswith("[") and not line.startswith(("sweep:", "certify:"))]


def _one_line(stderr: str, where: str) -> str:
    lines = _errors(stderr)
    assert "Traceback" not in stderr, stderr[-3000:]
    assert len(lines) == 1 and lines[0].startswith(f"pathfollow: error: cannot write {where}"), stderr[-3000:]
    return lines[0]


def _table(folder) -> pd.DataFrame:
    """results.csv (a stability map's stability.csv) without the wall-clock figures (they differ between any two runs)."""
    name = "results.csv" if (folder / "results.csv").exists() or not (folder / "stability.csv").exists() else "stability.csv"
    t = pd.read_csv(folder / name)
    if "metric" in t.columns:
        t = t[~t["metric"].isin(TIMING_METRICS)]
    t = t.drop(columns=["wall_s", *TIMING_METRICS], errors="ignore")
    return t.sort_values([c for c in ("key", "case", "metric") if c in t.columns]).reset_index(drop=True)


@pytest.mark.slow
def test_sweep_on_a_full_tmpfs_says_one_line_and_resumes_with_space(tmp_path):
    if not _unshare_works(tmp_path):
        pytest.skip("no private mount namespace here (unshare -rm)")
    reference = tmp_path / "reference"
    assert subprocess.run([*CLI, *SWEEP, "--out", str(reference)], capture_output=True).returncode == 0
    disk = tmp_path / "disk"
    disk.mkdir()
    out = disk / "sweep"
    first, second = tmp_path / "first.err", tmp_path / "second.err"
    sweep = shlex.join([*CLI, *SWEEP, "--out", str(out)])
    script = (f"mount -t tmpfs -o size=16k tmpfs {disk} && {sweep} 2> {first}; echo $? > {first}.rc; "
              f"mount -o remount,size=8m {disk} && {sweep} 2> {second}; echo $? > {second}.rc; cp -r {out} {tmp_path / 'resumed'}")
    subprocess.run(["unshare", "-rm", "sh", "-c", script], check=True, timeout=600)
    assert first.with_suffix(".err.rc").read_text().strip() == "1", first.read_text()
    line = _one_line(first.read_text(), str(out))
    assert "No space left on device" in line and "run the same command again to resume" in line
    assert second.with_suffix(".err.rc").read_text().strip() == "0", second.read_text()
    pd.testing.assert_frame_equal(_table(tmp_path / "resumed"), _table(reference))


def _limited(limit_bytes: int):
    def preexec():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead of killing the process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return preexec


def _run_limited(argv, limit_bytes, cwd):
    return subprocess.run([*CLI, *argv], capture_output=True, text=True, cwd=cwd, preexec_fn=_limited(limit_bytes), timeout=600)


@pytest.fixture(scope="module")
def a_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "r"
    assert subprocess.run([*CLI, "run", "--scenario", "dlc-120", "--controller", "stanley", "--out", str(out)], capture_output=True).returncode == 0
    return out


@pytest.mark.parametrize("command, target", [
    (["plot", "{run}", "--out", "{out}/p.png"], "p.png"),
    (["plant-fmu", "--out", "{out}/p.fmu"], "p.fmu"),
    (["fmu", "export", "--controller", "stanley", "--out", "{out}/c.fmu"], "c.fmu"),
])
def test_a_file_command_that_cannot_write_says_one_line_and_leaves_no_partial_file(tmp_path, a_run, command, target):
    pytest.importorskip("pythonfmu") if "fmu" in command[0] else None
    out = tmp_path / "out"
    out.mkdir()
    argv = [a.format(run=a_run, out=out) for a in command]
    done = _run_limited(argv, 8_000, tmp_path)
    assert done.returncode == 1, done.stderr[-3000:]
    line = _one_line(done.stderr, "")
    assert "File too large" in line, line
    assert sorted(p.name for p in out.iterdir()) == [], "a partial file was left"
    assert _run_limited(argv, resource.RLIM_INFINITY, tmp_path).returncode == 0
    assert (out / target).is_file()


@pytest.mark.parametrize("argv", [
    SWEEP,
    ["stability", "--controller", "stanley", "--quick"],
])
def test_a_resumable_command_that_cannot_write_keeps_its_cases_and_resumes(tmp_path, argv):
    out = tmp_path / "out"
    reference = tmp_path / "reference"
    assert subprocess.run([*CLI, *argv, "--out", str(reference)], capture_output=True).returncode == 0
    # the cases' records (a few kB each) fit, the tables do not
    done = _run_limited([*argv, "--out", str(out)], 3_000, tmp_path)
    assert done.returncode == 1, done.stderr[-3000:]
    line = _one_line(done.stderr, "")
    assert "File too large" in line and "the finished cases are kept in" in line, line
    assert not any(p.name.endswith(".tmp") for p in out.rglob("*")), "temporaries left behind"
    resumed = _run_limited([*argv, "--out", str(out)], resource.RLIM_INFINITY, tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    pd.testing.assert_frame_equal(_table(out), _table(reference))


def test_the_api_refuses_an_out_below_a_file_before_any_work(tmp_path):
    import pathfollow as pf

    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    for call in (lambda: pf.run("dlc-120", "stanley", out=blocker / "x"),
                 lambda: pf.compare("dlc-120", ["stanley"], out=blocker / "x"),
                 lambda: pf.sweep({"plant.mass": [1400, 1500]}, "dlc-120", "stanley", out=blocker / "x"),
                 lambda: pf.run("dlc-120", "stanley", out="/etc/pathfollow-x")):
        with pytest.raises(pf.ValidationError, match="out"):
            call()
    result = pf.run("straight", "stanley", speed_kmh=60.0)
    with pytest.raises(pf.ValidationError, match="out_dir"):
        result.save(blocker / "x")
    with pytest.raises(pf.ValidationError, match="out"):
        result.plot(blocker / "x.png")
    assert os.listdir(tmp_path) == ["a-file"]
