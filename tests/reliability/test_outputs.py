"""Issue 14 items 1, 2, 11 (trace streamed) and 12: output locations, run files as a set, stale temporaries."""

from __future__ import annotations

import errno
import json
import os
import time

import pytest

import pathfollow.io as pio
import pathfollow.outputs as outputs
from pathfollow.cli import main
from pathfollow.errors import OutputError, ValidationError
from pathfollow.experiments.case import Case, resolve, run_case
from pathfollow.experiments.run_files import run_to_dir, write_run
from pathfollow.params.vehicle import C_CLASS
from pathfollow.sim.config import SimConfig

SHORT = ["--scenario", "straight", "--controller", "stanley", "--speed-kmh", "60"]


def _bad_outs(tmp_path):
    regular = tmp_path / "regular"
    regular.write_text("x")
    return {
        "regular file": (str(regular), "regular file"),
        "under a file": (str(regular / "sub"), "under"),
        "proc": ("/proc/self/pathfollow-out", "cannot be written"),
        "device": ("/dev/null", "device"),
        "long name": (str(tmp_path / ("n" * 256)), "255 bytes"),
        "empty": ("", "empty path"),
    }


@pytest.mark.parametrize("kind", ["regular file", "under a file", "proc", "device", "long name", "empty"])
@pytest.mark.parametrize("command", [
    ["run", *SHORT],
    ["compare", "--scenario", "straight", "--controllers", "stanley"],
    ["robustness", "--scenario", "straight", "--controllers", "stanley"],
    ["sweep", *SHORT, "--param", "controller.k=1,2"],
    ["stability", "--controllers", "stanley", "--quick"],
    ["reproduce", "--quick"],
    ["scenario", "export", "straight"],
])
def test_unusable_out_is_refused_before_any_work(tmp_path, capsys, monkeypatch, command, kind):
    out, needle = _bad_outs(tmp_path)[kind]
    import pathfollow.sim.simulator as simulator

    def no_simulation(*a, **k):  # the check comes before any work
        raise AssertionError("a simulation started")

    monkeypatch.setattr(simulator, "simulate", no_simulation)
    rc = main([*command, "--out", out])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "--out" in err and needle in err and "Traceback" not in err


def test_faults_matrix_out_is_a_file(tmp_path, capsys):
    assert main(["faults", "matrix", "--out", str(tmp_path)]) == 2
    assert "is a directory; give a file name" in capsys.readouterr().err
    assert main(["faults", "matrix", "--out", "/dev/null"]) == 2
    assert "device" in capsys.readouterr().err


def test_read_only_location_is_refused(tmp_path, monkeypatch):
    """A read-only mount answers EROFS to any create: the probe reports it (root ignores mode bits, so it is simulated)."""
    def read_only(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(outputs.tempfile, "mkstemp", read_only)
    with pytest.raises(ValidationError, match="Read-only file system"):
        outputs.check_output_dir("--out", tmp_path / "new")


def test_usable_outs_pass(tmp_path):
    assert outputs.check_output_dir("--out", tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert outputs.check_output_file("--out", tmp_path / "x.md") == tmp_path / "x.md"
    assert list(tmp_path.iterdir()) == []  # the check creates nothing


def _case(**sim):
    return Case(scenario="straight", scenario_params={"length_m": 60.0, "speed_kmh": 40.0}, controller="stanley", sim=SimConfig(**sim))


@pytest.mark.parametrize("case", [
    _case(),
    Case(scenario="slalom", scenario_params={"n_cones": 3, "speed_kmh": 50.0, "lead_in_m": 10.0, "run_out_m": 10.0}, controller="stanley"),  # cones
    Case(scenario="straight", scenario_params={"length_m": 200.0, "speed_kmh": 60.0}, controller="smc",
         vehicle=C_CLASS.replace(max_steer_rate=5.0), sim=SimConfig(initial_offset=0.3)),  # steer at its limits: the oscillation windows
], ids=["straight", "slalom-cones", "saturating"])
def test_streamed_run_equals_in_memory_run(tmp_path, monkeypatch, case):
    """Chunks of 7 samples streamed to disk give the trace of the whole in-memory run, and its metrics
    folded chunk by chunk equal those computed on the whole trace (to summation order)."""
    import pathfollow.sim.simulator as simulator

    memory = run_case(resolve(case))
    write_run(tmp_path / "memory", memory)
    monkeypatch.setattr(simulator._TraceBuffer.__init__, "__defaults__", (None, None, 7))
    streamed = run_to_dir(resolve(case), tmp_path / "streamed")

    def without_timing(name):  # step_time_us is measured, so it differs between two runs
        rows = [line.split(",") for line in (tmp_path / name / "trace.csv").read_text().splitlines()]
        i = rows[0].index("step_time_us")
        return [r[:i] + r[i + 1:] for r in rows]

    assert without_timing("streamed") == without_timing("memory")
    assert memory.result.n_samples == streamed.result.n_samples > 20
    assert streamed.result.columns == {}  # nothing of the trace stays in memory
    volatile = {"wall_time_s", "real_time_factor", "step_time_median_us", "step_time_p99_us", "step_time_max_us", "step_time_total_ms", "samples_over_control_period"}
    a = {k: v for k, v in streamed.metrics.items() if k not in volatile}
    b = {k: v for k, v in memory.metrics.items() if k not in volatile}
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == (pytest.approx(b[k], rel=1e-11, abs=1e-15) if isinstance(b[k], float) else b[k]), k


def test_streamed_metrics_see_what_the_cases_are_chosen_for(tmp_path):
    """The three cases above exercise cone hits, the rate limit and the limit-cycle windows (else the equality says little)."""
    slalom = run_case(resolve(Case(scenario="slalom", scenario_params={"n_cones": 3, "speed_kmh": 50.0, "lead_in_m": 10.0, "run_out_m": 10.0}, controller="stanley")))
    assert slalom.metrics["cone_hits"] is not None
    sat = run_case(resolve(Case(scenario="straight", scenario_params={"length_m": 200.0, "speed_kmh": 60.0}, controller="smc",
                                vehicle=C_CLASS.replace(max_steer_rate=5.0), sim=SimConfig(initial_offset=0.3))))
    assert sat.metrics["share_at_rate_limit"] > 0.1 and sat.metrics["share_at_angle_limit"] > 0.1
    assert sat.metrics["oscillation"] is True and sat.metrics["oscillation_share"] > 0.5


def test_disk_full_keeps_the_old_pair_and_says_one_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert main(["run", *SHORT, "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_write = pio.TraceWriter.write

    def full(self, columns):
        real_write(self, columns)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(pio.TraceWriter, "write", full)
    capsys.readouterr()
    rc = main(["run", *SHORT, "--mass", "1500", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 1
    assert err == f"pathfollow: error: cannot write {out}: No space left on device\n"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # old pair untouched, no temporaries


def test_metrics_failure_never_leaves_a_new_trace_beside_old_metrics(tmp_path, monkeypatch):
    out = tmp_path / "run"
    run_to_dir(resolve(_case()), out)
    old_metrics = json.loads((out / "metrics.json").read_text())

    def full(path, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(pio, "write_json", full)
    with pytest.raises(OutputError, match="No space left"):
        run_to_dir(resolve(_case(initial_offset=0.5)), out)
    monkeypatch.undo()
    assert json.loads((out / "metrics.json").read_text()) == old_metrics
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "trace.csv"]
    trace_first = (out / "trace.csv").read_text().splitlines()[1].split(",")
    assert float(trace_first[3]) == pytest.approx(0.0, abs=1e-9)  # y of the old run (no offset), not 0.5


def test_stale_temporaries_of_a_killed_run_are_removed(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    dead = 2**22 + 12345  # above the usual pid_max range: no such process
    stale = [out / ".trace.csv.k2j3h4.tmp", out / f".trace.csv.{dead}.abcd1234.tmp", out / f".metrics.json.{dead}.x.tmp"]
    for p in stale:
        p.write_bytes(b"x" * 1000)
    (out / f".run-{dead}-q1w2.tmp").mkdir()
    (out / f".run-{dead}-q1w2.tmp" / "trace.csv").write_text("t\n")
    alive = out / f".trace.csv.{os.getpid()}.live.tmp"  # a writer that is still running keeps its file
    alive.write_text("x")
    keep = out / "notes.txt"
    keep.write_text("user file")
    run_to_dir(resolve(_case()), out)
    assert sorted(p.name for p in out.iterdir()) == sorted(["metrics.json", "trace.csv", alive.name, "notes.txt"])


def test_no_progress_ends_timeout_quickly():
    """A path at v = 0 never advances: timeout after stall_time, not after the 2.5x-travel-time budget."""
    import numpy as np

    from pathfollow.controllers.registry import make_controller
    from pathfollow.paths.reference_path import ReferencePath
    from pathfollow.sim.simulator import PlantSetup, simulate

    path = ReferencePath.from_curvature(np.array([0.0, 5000.0]), np.zeros(2), 0.0)
    t0 = time.perf_counter()
    res = simulate(path, make_controller("stanley", {}), PlantSetup(model="linear-single-track"), SimConfig(stall_time=20.0))
    assert res.status == "timeout" and "no progress" in res.message
    assert res.sim_time_s == pytest.approx(20.0, abs=0.02)
    assert time.perf_counter() - t0 < 10


def test_every_registered_trace_metric_streams():
    """A trace metric the streaming fold does not know makes long runs keep their inputs in memory:
    a new metric must be folded in metrics/streaming.py too (this caught iwpei_own_* once)."""
    from pathfollow.metrics import streaming
    from pathfollow.metrics.registry import METRICS

    missing = sorted(spec.name for spec in METRICS.values() if spec.source == "trace" and spec.name not in streaming.KNOWN)
    assert missing == [] and streaming.supported()
