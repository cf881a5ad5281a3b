"""The standalone (C) dual-track plant FMU (``plant-fmu --runtime c``), held to the native plant.

Truth is pathfollow's own compiled plant, independent of the C port: ``dual_track.derivative_into``
in the RK4 step the Python-hosted FMU takes (``integrators.make_rk4_into``, numba, fast-math
contraction), stepped as that FMU steps it (plant_slave.py). Checks:
- fmpy drives the C FMU with an input sequence that brakes, drives and steers into the tyres'
  nonlinear range; every output agrees with the native plant within 1e-9 relative (to the
  output's range over the run) -- measured about 1e-14, not bit for bit (numba fuses
  multiply-adds, the C is built without);
- the C FMU and the pythonfmu FMU, both through fmpy, agree the same way, and have the same
  variables (names, value references, causalities, units, initial, starts);
- a C master (tests/fmi/c_master.c, compiled with gcc) co-simulates the standalone sta-rate,
  stanley and sta+sto controller FMUs against the C plant FMU on a circle, and the same loop in
  Python with the native controller and the native plant must give the steer commands within 1e-9 rad;
- 20 load/unload cycles in one C process (under valgrind where installed) and in an fmpy-only
  Python exit 0.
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
from pathfollow.models import dual_track  # noqa: E402
from tests.helpers import fmpy_load_unload_cycles, open_fmu_slave  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None, reason="no C compiler")
HERE = Path(__file__).parent
OUTPUTS = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "ay", "ax")
PLANT_VARS = ("x0", "y0", "yaw0", "speed0", "internal_step", "steer", "speed_target", *OUTPUTS)
INPUTS = Measurement._fields[1:]
RADIUS, SPEED, DT = 80.0, 15.0, 0.01
GAINS = {"stanley": {"k": 7.0}, "sta-rate": {"k1": 3.5}, "sta": {"k1": 2.5}}


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    out = tmp_path_factory.mktemp("cplant") / "dual_track_c.fmu"
    assert main(["plant-fmu", "--runtime", "c", "--out", str(out)]) == 0
    return out


class Plant:
    """A plant FMU through fmpy's FMU2Slave."""

    def __init__(self, fmu_file: Path, start: dict | None = None) -> None:
        self.md, self.vr, self.fmu = open_fmu_slave(fmu_file, "p", start)

    def outputs(self) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in OUTPUTS])

    def step(self, t: float, h: float, steer: float, speed_target: float) -> list[float]:
        self.fmu.setReal([self.vr["steer"], self.vr["speed_target"]], [steer, speed_target])
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return self.outputs()

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


class NativePlant:
    """plant_slave.py's stepping with the package's compiled plant (the C FMU's truth)."""

    def __init__(self, x0=0.0, y0=0.0, yaw0=0.0, speed0=20.0, internal_step=0.001, steer=0.0, speed_target=20.0) -> None:
        from pathfollow.params.tyres import TIRE_A
        from pathfollow.params.vehicle import C_CLASS
        from pathfollow.sim import integrators

        self.p = dual_track.pack(C_CLASS, TIRE_A)
        self.internal_step = internal_step
        self._step = integrators.make_rk4_into(dual_track.derivative_into, label="fmu_plant_dual_track")
        self.state = dual_track.initial_state(x0, y0, yaw0, speed0, self.p).astype(float)
        self.buffers = tuple(np.empty(dual_track.N_STATES) for _ in range(5))
        self.u = np.array([steer, speed_target], dtype=float)

    def outputs(self) -> list[float]:
        out = dual_track.outputs(0.0, self.state, self.u, self.p)
        return [float(self.state[0]), float(self.state[1]), float(self.state[2]), *(float(v) for v in out)]

    def step(self, t: float, h: float, steer: float, speed_target: float) -> list[float]:
        n = max(1, int(round(h / self.internal_step)))
        self.u[0], self.u[1] = steer, speed_target
        for _ in range(n):
            self._step(t, self.state, self.u, self.p, h / n, *self.buffers)
        return self.outputs()


def inputs_at(t: float) -> tuple[float, float]:
    """Steer (rad) and speed target (m/s): a weave, a held step into the tyres' nonlinear range, hard drive and hard braking."""
    steer = 0.04 * math.sin(1.3 * t) + (0.06 if 3.0 <= t < 5.0 else 0.0)
    speed = 20.0 if t < 2.0 else (28.0 if t < 5.0 else (6.0 if t < 8.0 else 20.0))
    return steer, speed


def drive(a, b, n: int, h: float) -> tuple[np.ndarray, np.ndarray]:
    rows_a, rows_b = [a.outputs()], [b.outputs()]
    for k in range(n):
        steer, speed = inputs_at(k * h)
        rows_a.append(a.step(k * h, h, steer, speed))
        rows_b.append(b.step(k * h, h, steer, speed))
    return np.array(rows_a), np.array(rows_b)


def relative_difference(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    """Per output: max |got - want| over the run, relative to the output's range (max |want|, at least 1e-3)."""
    return np.max(np.abs(got - want), axis=0) / np.maximum(np.max(np.abs(want), axis=0), 1e-3)


@pytest.mark.parametrize("h", [0.01, 0.001], ids=["10-rk4-steps-per-doStep", "one-per-doStep"])
def test_c_plant_fmu_follows_the_native_plant(plant, h):
    """10 s of weave, step steer, drive and ABS braking: every output within 1e-9 relative (measured <= 1e-13)."""
    start = {"x0": 1.0, "y0": -2.0, "yaw0": 0.3, "speed0": 20.0}
    got, want = drive(Plant(plant, start), NativePlant(**start), int(round(10.0 / h)), h)
    rel = relative_difference(got, want)
    assert np.all(rel <= 1e-9), dict(zip(OUTPUTS, rel))
    assert np.max(rel) <= 1e-12  # what it measures (to rounding: 1e-14), with margin
    ay, ax, vx = want[:, 7], want[:, 8], want[:, 3]
    assert np.max(np.abs(ay)) > 4.0 and np.min(ax) < -4.0 and np.max(ax) > 1.5 and np.min(vx) < 8.0  # nonlinear tyres, braking, driving


def test_c_and_python_hosted_plant_fmus_agree_and_swap(plant, tmp_path):
    """Both FMUs through fmpy: the same variables and the same outputs (1e-9 relative; measured ~1e-15)."""
    pytest.importorskip("pythonfmu")
    py = tmp_path / "dual_track_py.fmu"
    assert main(["plant-fmu", "--runtime", "python", "--out", str(py)]) == 0
    c_md, py_md = read_model_description(str(plant)), read_model_description(str(py))

    def table(md):
        return [(v.name, v.valueReference, v.causality, v.variability, v.initial, v.unit, v.description, v.start) for v in md.modelVariables]

    assert [row[0] for row in table(c_md)] == list(PLANT_VARS)
    assert [tuple(r[:7]) for r in table(c_md)] == [tuple(r[:7]) for r in table(py_md)]
    assert [None if r[7] is None else float(r[7]) for r in table(c_md)] == [None if r[7] is None else float(r[7]) for r in table(py_md)]
    assert float(c_md.defaultExperiment.stepSize) == float(py_md.defaultExperiment.stepSize) == 0.001
    start = {"speed0": 18.0, "yaw0": -0.2}
    got, want = drive(Plant(plant, start), Plant(py, start), 300, 0.01)
    assert np.all(relative_difference(got, want) <= 1e-9)
    assert got[0].tolist() == want[0].tolist()  # the outputs after initialisation: the start, bit for bit


def test_c_plant_fmu_as_the_plant_of_a_run(plant):
    """``--plant fmu:`` on the C FMU (stanley, curving path, 4 s): every trace column within 1e-9 of the native run (measured 2.6e-14)."""
    from pathfollow.controllers.registry import make_controller
    from pathfollow.paths.reference_path import ReferencePath
    from pathfollow.sim.config import SimConfig
    from pathfollow.sim.simulator import PlantSetup, simulate

    s = np.linspace(0.0, 300.0, 12)
    path = ReferencePath.from_curvature(s, 0.012 * np.sin(np.arange(12)), 20.0)
    config = SimConfig(duration=4.0, integrator="rk4")  # an external plant's actuator: stepped per plant step
    native = simulate(path, make_controller("stanley"), PlantSetup(), config)
    fmu = simulate(path, make_controller("stanley"), PlantSetup(model=f"fmu:{plant}"), config)
    assert native.status == fmu.status == "completed" and native.n_samples == fmu.n_samples
    for name in native.columns:
        if name != "step_time_us":
            np.testing.assert_allclose(fmu[name], native[name], rtol=0, atol=1e-9, err_msg=name)
    assert np.max(np.abs(native["lateral_error"])) > 0.1


def test_car_options_reach_the_c_plant(tmp_path):
    """--mass, --mu and --tire B are baked into the C FMU as into the native plant (against the native plant on that car)."""
    import dataclasses

    from pathfollow.params.tyres import tire_preset
    from pathfollow.params.vehicle import C_CLASS

    out = tmp_path / "heavy.fmu"
    assert main(["plant-fmu", "--runtime", "c", "--mass", "1500", "--mu", "0.6", "--tire", "B", "--out", str(out)]) == 0
    native = NativePlant()
    native.p = dual_track.pack(dataclasses.replace(C_CLASS, mass=1500.0, friction=0.6), tire_preset("B"))
    got, want = drive(Plant(out), native, 400, 0.01)
    assert np.all(relative_difference(got, want) <= 1e-9)
    c_class, _ = drive(NativePlant(), NativePlant(), 400, 0.01)
    assert np.max(np.abs(c_class[:, 5] - want[:, 5])) > 1e-3  # another car indeed


def test_c_plant_fmu_passes_validation_and_needs_no_python(plant):
    assert validate_fmu(str(plant)) == []
    md = read_model_description(str(plant), validate=True)
    by = {v.name: v for v in md.modelVariables}
    assert all(by[n].causality == "output" and by[n].initial == "calculated" and by[n].start is None for n in OUTPUTS)
    assert by["steer"].unit == "rad" and by["yaw_rate"].unit == "rad/s" and by["internal_step"].causality == "parameter"
    with zipfile.ZipFile(plant) as z:
        so = z.read(f"binaries/linux64/{md.coSimulation.modelIdentifier}.so")
        header = z.read("sources/plant_model.h").decode()
    assert b"libpython" not in so and b"Py_" not in so and b"pythonfmu" not in so
    p = dual_track.pack(__import__("pathfollow.params.vehicle", fromlist=["C_CLASS"]).C_CLASS)
    assert all(float(v).hex() in header for v in p)  # the packed vector, baked exactly


def test_bad_parameter_and_bad_runtime(plant, tmp_path, capsys, monkeypatch):
    slave = Plant(plant)
    with pytest.raises(Exception, match="fmi2SetReal failed"):
        slave.fmu.setReal([slave.vr["internal_step"]], [-1.0])  # refused, logged naming it
    with pytest.raises(Exception, match="fmi2SetReal failed"):
        slave.fmu.setReal([slave.vr["vx"]], [1.0])  # an output
    slave.close()
    monkeypatch.setenv("CC", "no-such-cc")
    assert main(["plant-fmu", "--runtime", "c", "--out", str(tmp_path / "a.fmu")]) == 2
    assert "C compiler='no-such-cc'" in capsys.readouterr().err and not (tmp_path / "a.fmu").exists()
    assert main(["plant-fmu", "--runtime", "c", "--internal-step", "1e-9", "--out", str(tmp_path / "b.fmu")]) == 2
    assert "--internal-step" in capsys.readouterr().err


def test_sources_in_the_plant_fmu_rebuild_the_binary(plant, tmp_path):
    folder = Path(extract(str(plant), str(tmp_path / "unpacked")))
    cc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-o", str(tmp_path / "again.so"),
                    "plant_fmu.c", "-lm"], cwd=folder / "sources", check=True)
    assert (tmp_path / "again.so").stat().st_size > 1000


# ------------------------------------------------------------------------------------ the C master: controller FMU + plant FMU


@pytest.fixture(scope="module")
def circle(tmp_path_factory):
    """A counter-clockwise circle of radius RADIUS from the origin (centre (0, RADIUS)), half a turn, as a path file."""
    theta = np.linspace(0.0, math.pi, 400)
    f = tmp_path_factory.mktemp("circle") / "circle.csv"
    f.write_text("x,y\n" + "".join(f"{RADIUS * math.sin(a)!r},{RADIUS * (1.0 - math.cos(a))!r}\n" for a in theta))
    return f


def export_controller(tmp: Path, name: str, observer: bool, circle: Path) -> Path:
    out = tmp / f"{name}{'_sto' if observer else ''}.fmu"
    args = ["fmu", "export", "--controller", name, "--runtime", "c", "--out", str(out), "--path", str(circle), "--speed-kmh", repr(SPEED * 3.6),
            "--reading", "no-rate-limit"]
    args += [a for gain, value in GAINS[name].items() for a in ("--gain", f"{gain}={value}")]
    assert main(args + (["--observer", "sto"] if observer else [])) == 0
    return out


def vr_file(tmp: Path, controller: Path, plant: Path) -> tuple[str, str, str, str, Path]:
    def so(md, folder):
        return str(Path(folder) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so")

    c_md, p_md = read_model_description(str(controller)), read_model_description(str(plant))
    c_vr = {v.name: v.valueReference for v in c_md.modelVariables}
    p_vr = {v.name: v.valueReference for v in p_md.modelVariables}
    f = tmp / "vr.txt"
    f.write_text("".join(f"{n} {c_vr[n]}\n" for n in (*INPUTS, "steer_cmd")) + "".join(f"{n} {p_vr[n]}\n" for n in PLANT_VARS))
    return (so(c_md, extract(str(controller), str(tmp / "ctrl"))), c_md.guid, so(p_md, extract(str(plant), str(tmp / "plant"))), p_md.guid, f)


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def python_loop(name: str, observer: bool, circle: Path, n: int) -> np.ndarray:
    """c_master.c's "plant" loop with the native controller (built as the export builds it) and the native plant."""
    from pathfollow.api import make_case
    from pathfollow.experiments.case import resolve
    from pathfollow.observers.registry import make_observer

    case = make_case(path=str(circle), speed_kmh=SPEED * 3.6, controller=name, gains=GAINS[name], reading="no-rate-limit")
    r = resolve(case)
    context = ControlContext(path=r.path, vehicle=case.nominal_vehicle, control_dt=case.sim.control_dt)
    assert case.sim.control_dt == DT
    ctrl = r.controller
    ctrl.reset(context)
    obs = make_observer("sto") if observer else None
    if obs is not None:
        obs.reset(context)
    lf = case.nominal_vehicle.cg_to_front_axle
    plant = NativePlant(0.0, 0.5, 0.05, SPEED, 0.001, 0.0, SPEED)
    delta, out = 0.0, []
    for k in range(n):
        t = k * DT
        x, y, yaw, vx, vy, r_, beta, ay, _ = plant.outputs()
        dxc, dyc = x, y - RADIUS
        phi = math.atan2(dxc, -dyc)
        he = wrap(yaw - phi)
        xf, yf = x + lf * math.cos(yaw), y + lf * math.sin(yaw)
        phif = math.atan2(xf, RADIUS - yf)
        m = Measurement(t, x, y, yaw, vx, vy, r_, ay, beta, delta, RADIUS * phi, RADIUS - math.sqrt(dxc * dxc + dyc * dyc), he,
                        vx * math.sin(he) + vy * math.cos(he), 1.0 / RADIUS, SPEED, RADIUS - math.sqrt(xf * xf + (yf - RADIUS) * (yf - RADIUS)),
                        wrap(yaw - phif), RADIUS * phif)
        if obs is not None:
            m = m._replace(beta=obs.update(m))
        cmd = float(ctrl.compute(m))
        out.append((t, cmd, x, y, yaw, vx, vy, r_))
        delta = cmd
        plant.step(t, DT, delta, SPEED)
    return np.array(out)


@pytest.mark.parametrize("name,observer", [("sta-rate", False), ("stanley", False), ("sta", True)])
def test_c_master_cosimulates_controller_and_plant_fmus_as_the_native_loop(plant, master, circle, tmp_path, name, observer):
    """Standalone controller FMU + standalone plant FMU in a C process: the native loop's steer commands within 1e-9 rad."""
    ctrl_so, ctrl_guid, plant_so, plant_guid, vrs = vr_file(tmp_path, export_controller(tmp_path, name, observer, circle), plant)
    v = __import__("pathfollow.params.vehicle", fromlist=["C_CLASS"]).C_CLASS
    n = 800  # 8 s, 120 m of the circle
    env = {**os.environ, "PF_CIRCLE": " ".join(repr(float(x)) for x in (RADIUS, SPEED, v.cg_to_front_axle, DT))}
    done = subprocess.run([str(master), ctrl_so, ctrl_guid, str(vrs), "plant", str(n), str(tmp_path / "out.csv"), plant_so, plant_guid],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    got = np.loadtxt(tmp_path / "out.csv", delimiter=",")
    want = python_loop(name, observer, circle, n)
    assert got.shape == want.shape == (n, 8)
    assert np.array_equal(got[:, 0], want[:, 0])
    error = np.max(np.abs(got[:, 1] - want[:, 1]))
    print(f"{name}{'+sto' if observer else ''}: max |steer_cmd C master - native| = {error:.3g} rad")
    assert error <= 1e-9
    assert np.max(np.abs(got[:, 2:] - want[:, 2:])) <= 1e-9 * 200.0  # the states too (positions up to ~110 m)
    lateral = RADIUS - np.hypot(want[:, 2], want[:, 3] - RADIUS)
    assert abs(lateral[0] - 0.5) < 1e-12 and np.max(np.abs(lateral[-100:])) < 0.2  # it steers onto the circle (stanley: 0.13 m short of it)
    assert np.mean(want[-100:, 1]) > 0.02  # and holds the curve's steer


def test_twenty_c_master_load_unload_cycles_of_the_plant_exit_0(plant, master, circle, tmp_path):
    ctrl_so, ctrl_guid, plant_so, plant_guid, vrs = vr_file(tmp_path, export_controller(tmp_path, "stanley", False, circle), plant)
    cmd = [str(master), ctrl_so, ctrl_guid, str(vrs), "plant-cycles", "20", "-", plant_so, plant_guid]
    if shutil.which("valgrind"):
        cmd = ["valgrind", "-q", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite", *cmd]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "20 cycles ok" in done.stdout


def test_twenty_fmpy_load_unload_cycles_of_the_plant_exit_0_without_pathfollow(plant):
    fmpy_load_unload_cycles(plant, ramp="steer", rising="yaw_rate")
