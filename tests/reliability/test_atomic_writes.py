"""Result files are written atomically, and a blown-up run still writes clean files.

A write that fails midway (in the serialiser, in the middle of the output, at
fsync, or at the final rename; an exception or an interrupt) leaves neither a
truncated target nor a temporary file, and never clobbers a complete file
that was there before. A run whose state or command goes non-finite ends
``diverged``, and its metrics.json is strict JSON (no NaN/Infinity tokens).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

import pathfollow.io as pio
from pathfollow.experiments.case import Case, RunOutput, score
from pathfollow.experiments.run_files import write_run
from pathfollow.paths.reference_path import ReferencePath
from pathfollow.sim.config import SimConfig
from pathfollow.sim.simulator import Fault, PlantSetup, simulate
from tests.helpers import ConstantSteer, ConstantSteerParams, SequenceSteer

OLD = b"complete old content\n"


def _reject(token):
    raise ValueError(f"non-finite JSON token {token!r}")


def strict_load(path):
    return json.loads(path.read_text(), parse_constant=_reject)


def _leftovers(directory):
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp") or p.name.startswith("."))


class Boom(RuntimeError):
    pass


def _boom(*a, **k):
    raise Boom("injected failure")


WRITERS = {
    "json": lambda path: pio.write_json(path, {"a": 1.0, "b": [1, 2, 3], "nan": float("nan")}),
    "text": lambda path: pio.write_text(path, "x" * 100_000),
    "bytes": lambda path: pio.write_bytes(path, b"\0" * 100_000),
    "csv": lambda path: pio.write_frame_csv(path, pd.DataFrame({"t": np.arange(5000) * 0.01, "v": np.ones(5000)})),
}


@pytest.mark.parametrize("writer", list(WRITERS))
@pytest.mark.parametrize("where", ["replace", "fsync", "interrupt-at-replace"])
@pytest.mark.parametrize("existing", [False, True])
def test_failed_write_leaves_no_partial_target_and_no_temp(tmp_path, monkeypatch, writer, where, existing):
    target = tmp_path / "out" / "result.file"
    if existing:
        target.parent.mkdir()
        target.write_bytes(OLD)
    if where == "replace":
        monkeypatch.setattr(pio.os, "replace", _boom)
        exc = Boom
    elif where == "fsync":
        monkeypatch.setattr(pio.os, "fsync", _boom)
        exc = Boom
    else:
        def interrupt(*a, **k):
            raise KeyboardInterrupt

        monkeypatch.setattr(pio.os, "replace", interrupt)
        exc = KeyboardInterrupt
    with pytest.raises(exc):
        WRITERS[writer](target)
    monkeypatch.undo()
    if existing:
        assert target.read_bytes() == OLD  # not clobbered
    else:
        assert not target.exists()
    assert _leftovers(target.parent) == []


def test_failure_after_partial_output_removes_the_temp(tmp_path):
    target = tmp_path / "r.bin"
    target.write_bytes(OLD)

    def half_then_fail(fh):
        fh.write(b"half of the data")
        fh.flush()
        raise Boom("disk full")

    with pytest.raises(Boom):
        pio._atomic_write(target, half_then_fail)
    assert target.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_serialiser_failure_midway_keeps_the_old_csv(tmp_path, monkeypatch):
    target = tmp_path / "trace.csv"
    target.write_bytes(OLD)
    real = pd.DataFrame.to_csv

    def partial_to_csv(self, *a, **k):
        real(self.iloc[:3], tmp_path / "partial-side-output.csv")  # some output happened
        raise Boom("serialiser died")

    monkeypatch.setattr(pd.DataFrame, "to_csv", partial_to_csv)
    with pytest.raises(Boom):
        pio.write_frame_csv(target, pd.DataFrame({"t": [0.0, 1.0, 2.0, 3.0]}))
    assert target.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_successful_write_replaces_and_cleans(tmp_path):
    target = tmp_path / "m.json"
    target.write_bytes(OLD)
    pio.write_json(target, {"x": float("inf"), "y": np.float64(2.5), "z": (1, np.int64(2))})
    assert strict_load(target) == {"x": None, "y": 2.5, "z": [1, 2]}
    assert _leftovers(tmp_path) == []


def test_write_json_rejects_what_clean_json_cannot_fix(tmp_path):
    # objects are stringified, never written half
    pio.write_json(tmp_path / "o.json", {"obj": object()})
    assert strict_load(tmp_path / "o.json")["obj"].startswith("<object")


# --------------------------------------------------------------------- runs
def straight(length=200.0, v=15.0):
    return ReferencePath.from_curvature([0.0, length], [0.0, 0.0], v)


LIN = PlantSetup(model="linear-single-track")


def _output(result, case=None):
    case = case or Case(scenario=None, plant=LIN.model)
    return RunOutput(case, result, score(case, result, None))


def _small_run():
    res = simulate(straight(), ConstantSteer(ConstantSteerParams(steer=0.0)), LIN, SimConfig(duration=0.5))
    return _output(res, Case(scenario=None, plant=LIN.model, sim=SimConfig(duration=0.5)))


def test_write_run_failing_on_metrics_leaves_no_metrics_file(tmp_path, monkeypatch):
    """metrics.json is written last: a directory without it is an unfinished run."""
    out = _small_run()
    real = pio.write_json
    monkeypatch.setattr(pio, "write_json", _boom)
    with pytest.raises(Boom):
        write_run(tmp_path / "run", out)
    monkeypatch.setattr(pio, "write_json", real)
    assert not (tmp_path / "run" / "metrics.json").exists()
    assert _leftovers(tmp_path / "run") == []


def test_write_run_failing_on_trace_keeps_the_previous_run(tmp_path, monkeypatch):
    out = _small_run()
    write_run(tmp_path / "run", out)
    before = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()}
    monkeypatch.setattr(pio, "write_trace", _boom)
    with pytest.raises(Boom):
        write_run(tmp_path / "run", out)
    monkeypatch.undo()
    after = {p.name: p.read_bytes() for p in (tmp_path / "run").iterdir()}
    assert after == before


class PoisonPlant(Fault):
    """Makes the plant's parameter vector NaN from ``at`` on: the state must blow up."""

    name = "poison"

    def __init__(self, at=0.5, value=float("nan")):
        self.at, self.value = at, value

    def plant(self, t, s, p, actuator):
        if t >= self.at:
            p[:] = self.value


@pytest.mark.parametrize("model", ["linear-single-track", "nonlinear-single-track", "dual-track"])
@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_non_finite_plant_parameters_end_diverged_with_clean_files(tmp_path, model, value):
    plant = PlantSetup(model=model)
    res = simulate(straight(), ConstantSteer(ConstantSteerParams(steer=0.01)), plant, SimConfig(), faults=[PoisonPlant(0.5, value)])
    assert res.status == "diverged", (res.status, res.message)
    assert "non-finite plant state" in res.message
    assert res.sim_time_s == pytest.approx(0.5, abs=0.011)
    case = Case(scenario=None, plant=model)
    write_run(tmp_path, _output(res, case))
    text = (tmp_path / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    data = strict_load(tmp_path / "metrics.json")
    assert data["status"] == "diverged"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_command_ends_diverged_with_clean_files(tmp_path, bad):
    commands = [0.0] * 30 + [bad]
    res = simulate(straight(), SequenceSteer(commands), LIN, SimConfig())
    assert res.status == "diverged"
    assert "non-finite steer command" in res.message
    assert res.n_samples == 31
    # the plant never saw the bad command
    assert np.all(np.isfinite(res["steer"])) and np.all(np.isfinite(res["yaw_rate"]))
    write_run(tmp_path, _output(res, Case(scenario=None, plant=LIN.model)))
    text = (tmp_path / "metrics.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    strict_load(tmp_path / "metrics.json")
    trace = pd.read_csv(tmp_path / "trace.csv")
    assert len(trace) == 31
    assert math.isnan(trace["steer_cmd"].iloc[-1])  # written as an empty cell, read back as missing
    csv_text = (tmp_path / "trace.csv").read_text()
    assert "inf" not in csv_text.lower() and "nan" not in csv_text.lower()


def test_absurd_finite_command_is_clipped_not_a_crash(tmp_path):
    res = simulate(straight(), SequenceSteer([1e300, -1e300] * 50), LIN, SimConfig(duration=1.0))
    assert res.status in ("completed", "off-path", "spun")
    from pathfollow.params.vehicle import C_CLASS

    assert np.max(np.abs(res["steer"])) <= C_CLASS.max_steer_angle + 1e-12
    write_run(tmp_path, _output(res, Case(scenario=None, plant=LIN.model)))
    strict_load(tmp_path / "metrics.json")


def test_no_nan_tokens_in_metrics_of_a_zero_length_run(tmp_path):
    # ends on the first sample: one row, zero duration, IWPEI undefined
    res = simulate(straight(), SequenceSteer([float("nan")]), LIN, SimConfig())
    assert res.status == "diverged" and res.n_samples == 1
    write_run(tmp_path, _output(res, Case(scenario=None, plant=LIN.model)))
    data = strict_load(tmp_path / "metrics.json")
    assert data["iwpei"] is None


def test_figure_save_failure_leaves_no_temp(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pathfollow.reports import figures

    fig = plt.figure()

    def partial(target, *a, **k):
        if hasattr(target, "write"):
            target.write(b"\x89PNG half")
        else:
            with open(target, "wb") as fh:
                fh.write(b"\x89PNG half")
        raise Boom("savefig died")

    monkeypatch.setattr(fig, "savefig", partial)
    target = tmp_path / "f.png"
    target.write_bytes(OLD)
    with pytest.raises(Boom):
        figures._save(fig, target)
    assert target.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_written_files_get_the_usual_permissions(tmp_path):
    import stat

    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    atomic = tmp_path / "atomic.txt"
    pio.write_text(atomic, "x")
    assert stat.S_IMODE(atomic.stat().st_mode) == stat.S_IMODE(plain.stat().st_mode)
