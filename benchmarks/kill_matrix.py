"""Kill/interrupt matrix (issue 29): kill -9, SIGINT and SIGTERM at random moments over `run`,
`sweep`, `stability`, `tune` and `sweep --dask-local`; after each, the same command again, whose
table must equal the uninterrupted run's.

    python benchmarks/kill_matrix.py                  # 20 moments per signal and command (about 40 min on 2 cores)
    python benchmarks/kill_matrix.py --repeats 2 --commands run,sweep

Per cell it prints: how many of the resumed tables equal the reference, the exit codes the
interrupted commands gave (130 SIGINT, 143 SIGTERM, -9 kill; 0 when the command had already
finished), the slowest stop (signal to exit, over the commands the signal found running) and what was left in the folder. The moments are drawn
uniformly over the first 90 % of the reference's own (warm) duration with a fixed seed; "landed"
counts the signals that found the command still running (the others came after it had finished);
an exit 0 more than 1 s after the signal counts as a swallowed signal, and a stop slower than 3 s as a
slow one: both are failures. ``run`` is not resumable: its promise
is that ``--out`` holds the old complete pair or nothing, and that the re-run leaves no staging folder.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from pathfollow.experiments.sweep_run import TIMING_METRICS

CONSOLE = [sys.executable, "-c", "import sys; from pathfollow.entry import main; sys.exit(main())"]
MASSES = "plant.mass=1300,1400,1500,1600,1700,1800"
COMMANDS: dict[str, list[str]] = {
    "run": ["run", "--scenario", "dlc-120", "--controller", "sta-rate"],
    "sweep": ["sweep", "--scenario", "dlc-120", "--controller", "stanley", "--param", MASSES, "--workers", "2"],
    "stability": ["stability", "--controller", "stanley", "--quick", "--workers", "2"],
    "tune": ["tune", "--controller", "stanley", "--train", "slalom", "--test", "dlc-120", "--budget", "8", "--batch-size", "2", "--workers", "2"],
    "dask-local": ["sweep", "--scenario", "dlc-120", "--controller", "stanley", "--param", MASSES, "--dask-local", "2"],
}
SIGNALS = {"kill -9": signal.SIGKILL, "SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}
SLOW_STOP_S = 3.0  # the promise: within 2 s, plus a Dask cluster's own process teardown (tests/reliability/test_interrupts.py)
SWALLOWED_S = 1.0  # a command that had finished exits within this after a late signal (its shutdown)
RUN_TIMING = {"wall_time_s", "real_time_factor", "step_time_median_us", "step_time_p99_us", "step_time_max_us", "step_time_total_ms", "created_unix"}


def table(command: str, out: Path):
    """What must not change between an uninterrupted and a resumed command (wall-clock figures left out)."""
    if command == "run":
        metrics = json.loads((out / "metrics.json").read_text())
        trace = pd.read_csv(out / "trace.csv")
        return {k: v for k, v in metrics.items() if k not in RUN_TIMING}, trace.drop(columns=["step_time_us"], errors="ignore")
    if command == "stability":
        t = pd.read_csv(out / "stability.csv")
        return t.drop(columns=["wall_s", *TIMING_METRICS], errors="ignore").sort_values("key").reset_index(drop=True)
    if command == "tune":
        trials = pd.read_csv(out / "trials.csv")
        gains = [line for line in (out / "gains.toml").read_text().splitlines() if not line.startswith("#")]
        return trials, gains
    t = pd.read_csv(out / "results.csv")
    t = t[~t["metric"].isin(TIMING_METRICS)].drop(columns=["wall_s"], errors="ignore")
    return t.sort_values(["key", "metric"]).reset_index(drop=True)


def same(a, b) -> bool:
    if isinstance(a, tuple):
        return all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, pd.DataFrame):
        try:
            pd.testing.assert_frame_equal(a, b)
            return True
        except AssertionError:
            return False
    return a == b


def leftovers(out: Path) -> list[str]:
    """Temporaries and staging folders still in ``out`` (there should be none after a finished command)."""
    if not out.exists():
        return []
    return sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.name.endswith((".tmp", ".part")) or p.name.startswith(".run-"))


def _default_signals() -> None:
    """A job started in the background (``nohup``, ``&``) inherits SIGINT ignored; the commands must see it as a user's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def run_command(argv: list[str], out: Path, after_s: float | None = None, sig: int | None = None):
    """(return code, seconds from the signal to the exit (None: it had finished before the moment, no signal sent), stderr)."""
    proc = subprocess.Popen([*CONSOLE, *argv, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_default_signals)
    t0, sent = time.monotonic(), after_s is None
    if after_s is not None:
        try:
            proc.wait(timeout=after_s)
        except subprocess.TimeoutExpired:
            t0, sent = time.monotonic(), True
            proc.send_signal(sig)
    proc.wait(timeout=600)  # the command's own exit (a Dask cluster's processes may hold stderr a moment longer)
    took = time.monotonic() - t0 if sent else None
    _, err = proc.communicate(timeout=600)
    if sig == signal.SIGKILL:  # kill -9 spares nobody: its pool workers die with their parent, a Dask cluster's processes are reaped here
        subprocess.run(["pkill", "-9", "-s", str(proc.pid)], check=False)
    return proc.returncode, took, err


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=20, help="random moments per signal and command (default 20)")
    ap.add_argument("--commands", default=",".join(COMMANDS), help="comma-separated, of: " + ", ".join(COMMANDS))
    ap.add_argument("--signals", default=",".join(SIGNALS), help="comma-separated, of: " + ", ".join(SIGNALS))
    ap.add_argument("--seed", type=int, default=29)
    ap.add_argument("--json", type=Path, help="also write the matrix here")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    work = Path(tempfile.mkdtemp(prefix="pathfollow-kill-matrix-"))
    rows = []
    failures = 0
    try:
        for command in args.commands.split(","):
            argv = COMMANDS[command]
            run_command(argv, work / f"{command}-warm-up")  # compiled kernels cached: the reference's duration is a warm one
            code, duration, err = run_command(argv, work / f"{command}-reference")
            if code != 0:
                raise SystemExit(f"{command}: the uninterrupted command failed ({code}): {err[-2000:]}")
            reference = table(command, work / f"{command}-reference")
            for name in args.signals.split(","):
                sig = SIGNALS[name]
                equal, codes, stops, left = 0, [], [], []
                for i in range(args.repeats):
                    out = work / f"{command}-{sig}-{i}"
                    after = rng.uniform(0.1, 0.9 * duration)
                    if command == "run" and i % 2:  # half of the runs interrupt a re-run over an earlier complete pair
                        shutil.copytree(work / f"{command}-reference", out)
                    code, stop, err = run_command(argv, out, after, sig)
                    codes.append(code)
                    if stop is None:  # it had finished before the moment: nothing was sent
                        pass
                    elif code != 0:
                        stops.append(stop)
                        if sig != signal.SIGKILL and stop > SLOW_STOP_S:
                            left.append(f"{name} at {after:.2f} s took {stop:.2f} s to stop")
                    elif stop > SWALLOWED_S:  # exit 0 long after the signal: it was swallowed and the command ran on
                        left.append(f"{name} at {after:.2f} s swallowed: exit 0 {stop:.2f} s later")
                    if command == "run" and (out / "metrics.json").exists():
                        equal_pair = same(table(command, out), reference)  # nothing half-new beside the old
                        if not equal_pair:
                            left.append(f"mixed pair after {name} at {after:.2f} s")
                    again, _, err = run_command(argv, out)
                    ok = again == 0 and same(table(command, out), reference)
                    equal += ok
                    left += leftovers(out)
                    if not ok:
                        print(f"  MISMATCH {command} {name} at {after:.2f} s: resume exit {again}: {err[-500:]}", file=sys.stderr)
                    shutil.rmtree(out, ignore_errors=True)
                failures += args.repeats - equal + len(left)
                landed = len(stops)
                row = {"command": command, "signal": name, "resumed_equal": equal, "repeats": args.repeats, "landed": landed,
                       "exit_codes": sorted(set(codes)), "slowest_stop_s": round(max(stops, default=0.0), 2), "reference_s": round(duration, 1),
                       "left": left}
                rows.append(row)
                print(f"{command:11s} {name:8s} {equal:2d}/{args.repeats} resumed equal   landed mid-command {landed:2d}   exit codes {row['exit_codes']}   "
                      f"slowest stop {row['slowest_stop_s']:.2f} s (run {duration:.1f} s)   left: {left or 'nothing'}", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(f"{sum(r['resumed_equal'] for r in rows)}/{sum(r['repeats'] for r in rows)} interrupted commands resumed to the uninterrupted table")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
