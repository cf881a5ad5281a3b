"""Standalone (C) controller FMUs: no Python at run time, checked against the native controllers.

Truth is pathfollow's own controller (its Python ``compute``), independent of the C port:
- fmpy drives each FMU with the measurement sequence a native run recorded (every
  Measurement the controller saw) and must give the native steer commands within 1e-9 rad;
- a C master (tests/fmi/c_master.c, compiled here with gcc: dlopen, fmi2Instantiate,
  SetupExperiment, DoStep, GetReal, SetReal) co-simulates the FMU against a linear
  single-track plant written in the master, and the same loop in Python with the native
  controller must agree within 1e-9 rad (our plant FMU is pythonfmu: it cannot be loaded from
  a C process, which is why the master has its own plant);
- 20 load/unload cycles in one C process exit 0 (under valgrind where it is installed);
- libcosimpy (where installed) runs the FMU and agrees with the native controller.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from pathfollow.cli import main  # noqa: E402
from pathfollow.controllers.base import ControlContext, Measurement  # noqa: E402
from pathfollow.controllers.registry import controller_class, make_controller  # noqa: E402
from pathfollow.experiments.case import Case, resolve  # noqa: E402
from pathfollow.experiments.readings import apply_reading  # noqa: E402
from pathfollow.observers.registry import make_observer  # noqa: E402
from pathfollow.sim.simulator import simulate  # noqa: E402
from tests.helpers import fmpy_load_unload_cycles, open_fmu_slave  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")
INPUTS = Measurement._fields[1:]
HERE = Path(__file__).parent
GAINS = {"stanley": {"k": 7.0}, "smc": {"alpha1": 3.0, "boundary_layer": 0.2}, "sta": {"k1": 2.5}, "sta-literal": {"k1": 2.5}, "lqr": {"q_lateral": 2.0},
         "sta-rate": {"k1": 3.5}}
CASES = [("stanley", False), ("smc", False), ("smc", True), ("sta", False), ("sta", True), ("sta-literal", False), ("lqr", False), ("sta-rate", False),
         ("sta-rate", True)]
# sta-rate's options and estimators, each branch of its C port against faults that drive it (a delay the estimate finds,
# a lag, lost samples, noise for the filter and the understeer estimate, the rate-feasible preview)
STA_RATE_VARIANTS = [
    ({}, ("delay:latency=0.03", "actuator-lag:time_constant=0.08", "dropout:probability=0.1")),
    ({"latency": 0.02, "understeer_estimation": True, "filter_time_ay": 0.02, "filter_time_error": 0.05, "rate_feasible_preview": True},
     ("delay:latency=0.02", "sensor-noise")),
    ({"latency_compensation": False, "prediction_gain_ratio": 2.0, "low_speed_horizon": False}, ("actuator-lag", "dropout")),
    ({"horizon_curvature": True}, ("delay:latency=0.02",)),
    ({"feasible_reference": True}, ("delay:latency=0.02",)),
]


def export(tmp: Path, controller: str, observer: bool = False, extra=(), gains=None, scenario="iso3888-1") -> Path:
    out = tmp / f"{controller}{'_sto' if observer else ''}.fmu"
    args = ["fmu", "export", "--controller", controller, "--out", str(out), "--reading", "no-rate-limit", "--runtime", "c", "--scenario", scenario]
    args += [a for name, value in (GAINS[controller] if gains is None else gains).items() for a in ("--gain", f"{name}={value}")]
    assert main(args + (["--observer", "sto"] if observer else []) + list(extra)) == 0
    return out


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cfmu")
    return {(name, obs): export(tmp, name, obs) for name, obs in CASES}


def case_of(controller: str, gains=None, faults=(), scenario="iso3888-1") -> Case:
    """The case the exported FMU was built from (the CLI's: the no-rate-limit reading)."""
    gains = GAINS[controller] if gains is None else gains
    return apply_reading(Case(scenario=scenario, controller=controller, gains=gains, faults=tuple(faults)), "no-rate-limit")


def recorded_native_run(controller: str, gains=None, faults=(), scenario="iso3888-1"):
    """A native run, every Measurement its controller saw (beta: the observer's estimate; after the
    sensor faults) and every command it gave (before the actuator faults)."""
    r = resolve(case_of(controller, gains, faults, scenario))
    seen: list[Measurement] = []
    given: list[float] = []
    compute = r.controller.compute

    def recording(m):
        seen.append(m)
        given.append(float(compute(m)))
        return given[-1]

    r.controller.compute = recording
    res = simulate(r.path, r.controller, r.plant, r.case.sim, observer=r.observer, nominal_vehicle=r.case.nominal_vehicle, faults=list(r.faults))
    assert np.array_equal(np.array(given), res["steer_cmd"]) or faults
    return res, seen, np.array(given)


class Slave:
    """The FMU through fmpy's low-level FMU2Slave."""

    def __init__(self, fmu_file: Path, start: dict | None = None) -> None:
        self.md, self.vr, self.fmu = open_fmu_slave(fmu_file, "c", start)
        self.refs = [self.vr[n] for n in INPUTS]

    def step(self, m: Measurement, names=("steer_cmd",)) -> list[float]:
        self.fmu.setReal(self.refs, [float(getattr(m, n)) for n in INPUTS])
        self.fmu.doStep(currentCommunicationPoint=float(m.t), communicationStepSize=float(self.md.defaultExperiment.stepSize))
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_standalone_fmus_pass_fmpy_validation_and_need_no_python(fmus):
    for (name, observer), fmu in fmus.items():
        assert validate_fmu(str(fmu)) == [], name
        md = read_model_description(str(fmu), validate=True)
        cls = controller_class(name)
        by = {}
        for v in md.modelVariables:
            by.setdefault(v.causality, []).append(v)
        assert [v.name for v in by["input"]] == list(INPUTS)  # the Python-hosted FMU's inputs: a master can swap them
        assert [v.name for v in by["output"]] == ["steer_cmd", *cls.diagnostic_names, *(["beta_est"] if observer else [])]
        assert all(v.initial == "exact" and float(v.start) == 0.0 for v in by["output"])  # what they read before the first step
        assert all(v.unit and v.description for v in by["input"]) and by["output"][0].unit == "rad"
        assert {u.name for u in md.unitDefinitions} >= {"m", "rad", "m/s", "rad/s", "1/m"}
        assert float(md.defaultExperiment.stepSize) == 0.01 and md.defaultExperiment.startTime == "0.0"
        assert float({v.name: v for v in md.modelVariables}["nominal_mass"].start) == 1270.0
        params = {v.name: v for v in by.get("parameter", [])}
        for gain, value in GAINS[name].items():
            assert float(params[gain].start if gain in params else {v.name: v for v in md.modelVariables}[gain].start) == value
        with zipfile.ZipFile(fmu) as z:
            files = z.namelist()
            so = z.read(f"binaries/linux64/{md.coSimulation.modelIdentifier}.so")
        assert {"sources/pathfollow_fmu.c", "sources/pathfollow_model.h", "sources/fmi2Functions.h", "sources/LICENSE-FMI.txt"} <= set(files)
        assert b"libpython" not in so and b"Py_" not in so and b"pythonfmu" not in so
    lqr = {v.name: v for v in read_model_description(str(fmus["lqr", False])).modelVariables}
    assert lqr["q_lateral"].causality == "local" and lqr["q_lateral"].variability == "constant"  # in the Riccati table, not tunable
    assert lqr["feedforward"].causality == "parameter" and lqr["feedforward"].type == "Boolean"
    sta_rate = read_model_description(str(fmus["sta-rate", False])).modelVariables
    assert not [v for v in sta_rate if v.causality == "parameter"]  # its packed vector is baked at export: every gain a constant
    assert {v.name for v in sta_rate if v.variability == "constant"} >= {"k1", "lam", "latency_compensation"}


@pytest.mark.parametrize("name,observer", CASES)
def test_standalone_fmu_repeats_the_native_steer_trace(fmus, name, observer):
    """Every Measurement of a native run through the FMU: the native commands within 1e-9 rad (0.0 measured)."""
    res, seen, _ = recorded_native_run(name)
    assert res.status == "completed" and len(seen) == len(res["steer_cmd"]) > 1000
    slave = Slave(fmus[name, observer])
    names = ("steer_cmd", "beta_est") if observer else ("steer_cmd",)
    got = np.array([slave.step(m, names) for m in seen])
    slave.close()
    assert np.max(np.abs(got[:, 0] - res["steer_cmd"])) <= 1e-9
    if observer:  # the observer inside the FMU gives the native observer's estimate (the beta input is not used)
        assert np.max(np.abs(got[:, 1] - res["beta_est"])) <= 1e-9 and np.max(np.abs(res["beta_est"])) > 1e-3
    assert np.max(np.abs(res["steer_cmd"])) > 0.05


@pytest.mark.parametrize("gains,faults", STA_RATE_VARIANTS, ids=["delay-lag-dropout", "filter-estimator-preview", "no-latency-lag-dropout", "horizon-curvature-delay",
                                                             "feasible-reference-delay"])
def test_sta_rate_options_repeat_the_native_commands(tmp_path, gains, faults):
    """sta-rate's estimators and options (every parameter is a constant of its FMU, baked at export)."""
    res, seen, given = recorded_native_run("sta-rate", gains, faults)
    slave = Slave(export(tmp_path, "sta-rate", gains=gains))
    got = np.array([slave.step(m, ("steer_cmd", "steering_lag_share", "measurement_delay", "understeer_gradient")) for m in seen])
    slave.close()
    assert np.max(np.abs(got[:, 0] - given)) <= 1e-9 and np.max(np.abs(given)) > 0.05
    assert np.max(np.abs(got[:, 1:] - np.column_stack([res[n] for n in ("steering_lag_share", "measurement_delay", "understeer_gradient")]))) <= 1e-9
    if any(f.startswith("actuator-lag") for f in faults):
        assert np.min(res["steering_lag_share"]) < 0.9  # the lag estimate moved
    if gains.get("latency", 0.0) == 0.0 and "delay:latency=0.03" in faults:
        assert np.max(res["measurement_delay"]) > 0.0  # the delay estimate found it


@pytest.mark.parametrize("gains", [{}, {"rate_feasible_preview": True}, {"horizon_curvature": True}], ids=["eq8-rate", "preview", "horizon"])
def test_sta_rate_on_a_closed_path(tmp_path, gains):
    """The feed-forward tables wrap on a closed path (Python's float modulo, ported): the handling track, 2.3 km."""
    res, seen, given = recorded_native_run("sta-rate", gains, scenario="handling")
    slave = Slave(export(tmp_path, "sta-rate", gains=gains, scenario="handling"))
    got = np.array([slave.step(m)[0] for m in seen])
    slave.close()
    path = resolve(case_of("sta-rate", gains, scenario="handling")).path
    assert res.status == "completed" and path.closed and max(m.s for m in seen) + 0.2 * 10.0 > path.length  # the preview looks past the seam
    assert np.max(np.abs(got - given)) <= 1e-9 and np.max(np.abs(res["feedforward"])) > 0.01


def test_tunable_gain_and_bad_gain(fmus):
    res, seen, _ = recorded_native_run("sta")
    ctrl = make_controller("sta", {"k1": 4.0, "k2": 3.0})
    r = resolve(case_of("sta"))
    ctrl.reset(ControlContext(r.path, r.case.nominal_vehicle, r.case.sim.control_dt))
    slave = Slave(fmus["sta", False], start={"k1": 4.0, "k2": 3.0})
    got = np.array([slave.step(m)[0] for m in seen])
    want = np.array([ctrl.compute(m) for m in seen])
    assert np.max(np.abs(got - want)) <= 1e-9 and np.max(np.abs(got - res["steer_cmd"])) > 1e-4
    with pytest.raises(Exception, match="fmi2SetReal failed"):
        slave.fmu.setReal([slave.vr["lam"]], [-1.0])  # lam must be > 0: refused, logged naming it
    slave.close()


def test_export_errors_exit_2(tmp_path, capsys, monkeypatch):
    assert main(["fmu", "export", "--controller", "mpc", "--runtime", "c", "--out", str(tmp_path / "a.fmu")]) == 2
    assert main(["fmu", "export", "--controller", "lqr", "--observer", "sto", "--out", str(tmp_path / "b.fmu")]) == 2
    assert main(["fmu", "export", "--controller", "pure-pursuit", "--observer", "sto", "--out", str(tmp_path / "c.fmu")]) == 2
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["fmu", "export", "--controller", "sta", "--runtime", "c", "--out", str(tmp_path / "d.fmu")]) == 2
    err = capsys.readouterr().err
    assert "'mpc' has no C port" in err and "'lqr' does not use the sideslip" in err and "--runtime python" in err
    assert "C compiler='no-such-cc'" in err and "not found" in err
    assert not list(tmp_path.iterdir())


def test_auto_falls_back_to_the_python_hosted_fmu_without_a_compiler(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pythonfmu")
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["fmu", "export", "--controller", "sta", "--out", str(tmp_path / "auto.fmu")]) == 0
    assert "run it where `import pathfollow` works" in capsys.readouterr().out
    with zipfile.ZipFile(tmp_path / "auto.fmu") as z:
        assert "resources/pathfollow_fmu.json" in z.namelist() and not any(n.startswith("sources/") for n in z.namelist())


# ------------------------------------------------------------------------------------ C master


def unpack(fmu: Path, tmp: Path) -> tuple[str, str, Path]:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = Path(extract(str(fmu), str(tmp / fmu.stem)))
    vr_file = tmp / f"{fmu.stem}.vr"
    vr_file.write_text("".join(f"{n} {vr[n]}\n" for n in (*INPUTS, "steer_cmd")))
    return str(folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"), md.guid, vr_file


def python_loop(controller: str, n: int, observer: bool, speed: float = 20.0) -> np.ndarray:
    """The C master's loop (c_master.c, MODE loop) with the native controller: the same operations in the same order."""
    r = resolve(case_of(controller))
    v_ = r.case.nominal_vehicle
    ctrl = make_controller(controller, GAINS[controller])
    context = ControlContext(r.path, v_, r.case.sim.control_dt)
    ctrl.reset(context)
    obs = make_observer("sto") if observer else None
    if obs is not None:
        obs.reset(context)
    m_, iz, lf, lr = v_.mass, v_.yaw_inertia, v_.cg_to_front_axle, v_.cg_to_rear_axle
    cf, cr = v_.friction * v_.cornering_stiffness_front, v_.friction * v_.cornering_stiffness_rear
    v, dt = speed, r.case.sim.control_dt
    x, y, yaw, beta, rr, delta = 0.0, 0.5, 0.05, 0.0, 0.0, 0.0

    def rates(beta, rr, delta):
        bd = -(cf + cr) / (m_ * v) * beta - (1.0 + (lf * cf - lr * cr) / (m_ * v * v)) * rr + cf / (m_ * v) * delta
        rd = -(lf * cf - lr * cr) / iz * beta - (lf * lf * cf + lr * lr * cr) / (iz * v) * rr + lf * cf / iz * delta
        return bd, rd

    out = []
    for k in range(n):
        bd, _ = rates(beta, rr, delta)
        t = k * dt
        m = Measurement(t, x, y, yaw, v, v * beta, rr, v * (bd + rr), beta, delta, x, y, yaw, v * math.sin(yaw + beta), 0.0, v,
                        y + lf * math.sin(yaw), yaw, x + lf * math.cos(yaw))
        if obs is not None:
            m = m._replace(beta=obs.update(m))
        cmd = float(ctrl.compute(m))
        out.append((t, cmd))
        delta = cmd
        bd, rd = rates(beta, rr, delta)
        x += dt * v * math.cos(yaw + beta)
        y += dt * v * math.sin(yaw + beta)
        yaw += dt * rr
        beta += dt * bd
        rr += dt * rd
    return np.array(out)


@pytest.mark.parametrize("name,observer", CASES)
def test_c_master_cosimulates_the_fmu_as_the_native_controller(fmus, master, tmp_path, name, observer):
    so, guid, vr_file = unpack(fmus[name, observer], tmp_path)
    v = resolve(case_of(name)).case.nominal_vehicle
    plant = " ".join(repr(float(x)) for x in (v.mass, v.yaw_inertia, v.cg_to_front_axle, v.cg_to_rear_axle, v.friction * v.cornering_stiffness_front,
                                              v.friction * v.cornering_stiffness_rear, 20.0, 0.01))
    n = 500
    done = subprocess.run([str(master), so, guid, str(vr_file), "loop", str(n), str(tmp_path / "out.csv")], capture_output=True, text=True,
                          env={**os.environ, "PF_PLANT": plant}, timeout=60)
    assert done.returncode == 0, done.stderr
    got = np.loadtxt(tmp_path / "out.csv", delimiter=",")
    want = python_loop(name, n, observer)
    assert got.shape == want.shape == (n, 2)
    assert np.max(np.abs(got[:, 0] - want[:, 0])) == 0.0
    assert np.max(np.abs(got[:, 1] - want[:, 1])) <= 1e-9
    assert np.max(np.abs(want[:, 1])) > 0.01 and abs(want[-1, 1]) < np.max(np.abs(want[:, 1]))  # steers back to the path


@pytest.mark.parametrize("name,observer", [("sta", True), ("sta-rate", False)])
def test_twenty_load_unload_cycles_exit_0(fmus, master, tmp_path, name, observer):
    so, guid, vr_file = unpack(fmus[name, observer], tmp_path)
    cmd = [str(master), so, guid, str(vr_file), "cycles", "20"]
    if shutil.which("valgrind"):
        cmd = ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite", *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "20 cycles ok" in done.stdout


def test_twenty_fmpy_load_unload_cycles_exit_0_without_pathfollow(fmus):
    """The issue's host: fmpy alone (pathfollow not importable), 20 loads and unloads in one process, exit 0."""
    fmpy_load_unload_cycles(fmus["sta-rate", True])


@pytest.mark.parametrize("name,observer", [("lqr", False), ("sta", True), ("sta-rate", False)])
def test_sources_in_the_fmu_rebuild_the_binary(fmus, tmp_path, name, observer):
    """sources/ is enough to build the FMU again (as its modelDescription's SourceFiles say), warning-free."""
    folder = Path(extract(str(fmus[name, observer]), str(tmp_path / "unpacked")))
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-o", str(tmp_path / "again.so"),
                    "pathfollow_fmu.c", "-lm"], cwd=folder / "sources", check=True)
    assert (tmp_path / "again.so").stat().st_size > 1000


def test_libcosimpy_runs_the_fmu(fmus):
    """libcosim (OSP's C++ co-simulation library) loads the standalone FMU; constant inputs, the native commands."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    fmu = fmus["sta", False]
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    base = Measurement(*([0.0] * len(Measurement._fields)))
    m0 = base._replace(vx=20.0, lateral_error=0.3, lateral_error_rate=-0.1, beta=0.01, yaw_rate=0.02, heading_error=0.01)
    execution = CosimExecution.from_step_size(step_size=int(0.01 * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="ctrl"))
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    assert execution.add_manipulator(manipulator) and execution.add_observer(observer)
    for name in INPUTS:
        execution.real_initial_value(index, vr[name], float(getattr(m0, name)))
    r = resolve(case_of("sta"))
    ctrl = make_controller("sta", GAINS["sta"])
    ctrl.reset(ControlContext(r.path, r.case.nominal_vehicle, r.case.sim.control_dt))
    got, want = [], []
    for k in range(50):
        assert execution.step()
        got.append(observer.last_real_values(index, [vr["steer_cmd"]])[0])
        want.append(ctrl.compute(m0._replace(t=k * 0.01)))
    assert np.max(np.abs(np.array(got) - np.array(want))) <= 1e-9 and abs(want[-1] - want[0]) > 1e-4  # the integral term moves


def test_python_hosted_and_standalone_fmus_swap(tmp_path, fmus):
    """The same variable names and the same commands: a master swaps the pythonfmu FMU for the C one."""
    py = tmp_path / "sta_py.fmu"
    assert main(["fmu", "export", "--controller", "sta", "--out", str(py), "--reading", "no-rate-limit", "--runtime", "python", "--gain", "k1=2.5"]) == 0
    c_md, py_md = read_model_description(str(fmus["sta", False])), read_model_description(str(py))
    for causality in ("input", "output", "parameter"):
        assert [v.name for v in c_md.modelVariables if v.causality == causality] == [v.name for v in py_md.modelVariables if v.causality == causality]
    _, seen, _ = recorded_native_run("sta")
    a, b = Slave(fmus["sta", False]), Slave(py)
    got = np.array([(a.step(m)[0], b.step(m)[0]) for m in seen[:300]])
    a.close()
    b.close()
    assert np.max(np.abs(got[:, 0] - got[:, 1])) <= 1e-9
