"""modelDescription.xml of both FMUs (issue 26): units defined by their SI exponents, a description on every
variable, a default experiment, and outputs after initialisation that are what the XML declares; and
``fmu export`` taking run's path options. Truth: hand-written exponents, a 100 m straight at 10 m/s, the
start parameters themselves, and the path ``run`` resolves for the same options."""

from __future__ import annotations

import io
import zipfile
from fractions import Fraction
from xml.etree import ElementTree

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from pathfollow.cli import main  # noqa: E402
from pathfollow.fmi.si_units import base_unit, fmi_exponents  # noqa: E402

# every unit either FMU declares, by hand: SI base-unit exponents (None: not integers, no BaseUnit)
EXPONENTS = {
    "1": {}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "m/s": {"m": 1, "s": -1}, "m/s^2": {"m": 1, "s": -2},
    "m/s^3": {"m": 1, "s": -3}, "m/s^4": {"m": 1, "s": -4}, "rad/s": {"rad": 1, "s": -1}, "1/m": {"m": -1}, "1/s": {"s": -1},
    "1/m^2": {"m": -2}, "1/rad^2": {"rad": -2}, "s^2/m^2": {"s": 2, "m": -2}, "s^2/rad^2": {"s": 2, "rad": -2},
    "s^4/m^2": {"s": 4, "m": -2}, "rad*s^2/m": {"rad": 1, "s": 2, "m": -1}, "us": {"s": 1},
    "m^0.5/s^1.5": None, "m^0.5/s^2": None,
}
ROAD = "tests/data/commonroad_lanelets.xml"


def test_unit_texts_read_as_their_si_exponents():
    for text, expected in EXPONENTS.items():
        exponents, factor = base_unit(text)
        if expected is None:
            assert fmi_exponents(text) is None and any(v.denominator != 1 for v in exponents.values()), text
        else:
            assert exponents == {k: Fraction(v) for k, v in expected.items()}, text
            assert factor == (1e-6 if text == "us" else 1.0)
            assert fmi_exponents(text) == {**{k: str(v) for k, v in expected.items()}, **({"factor": "1e-06"} if text == "us" else {})}
    assert base_unit("-") == ({}, 1.0) and base_unit("m/s2")[0] == {"m": 1, "s": -2}
    with pytest.raises(ValueError, match="furlong"):
        base_unit("furlong/s")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("md")
    straight = root / "straight.csv"
    straight.write_text("x,y\n" + "".join(f"{x},0\n" for x in range(101)))
    controller = root / "sta_rate.fmu"
    # the Python-hosted FMUs (pythonfmu's description completed by ours); the standalone C FMUs write their own
    # (tests/fmi/test_c_controller_fmu.py, test_c_plant_fmu.py)
    assert main(["fmu", "export", "--controller", "sta-rate", "--runtime", "python", "--out", str(controller), "--path", str(straight),
                 "--speed-kmh", "36", "--control-dt", "0.02"]) == 0
    plant = root / "plant.fmu"
    assert main(["plant-fmu", "--runtime", "python", "--out", str(plant)]) == 0
    return {"controller": controller, "plant": plant}


def _xml(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("which", ["controller", "plant"])
def test_every_variable_has_a_description_and_a_defined_unit(fmus, which):
    root = _xml(fmus[which])
    defined = {}
    for unit in root.find("UnitDefinitions"):
        base = unit.find("BaseUnit")
        defined[unit.get("name")] = None if base is None else {k: int(v) for k, v in base.attrib.items() if k != "factor"}
    assert [c.tag for c in root][:4] == ["CoSimulation", "UnitDefinitions", "LogCategories", "DefaultExperiment"]  # the schema's order
    reals = 0
    for var in root.find("ModelVariables"):
        assert var.get("description"), var.get("name")
        real = var.find("Real")
        if real is not None:
            reals += 1
            unit = real.get("unit")
            assert unit in defined, (var.get("name"), unit)
            assert defined[unit] == EXPONENTS[unit], (var.get("name"), unit)
    assert reals >= 16
    assert validate_fmu(str(fmus[which])) == []


def test_fmpy_reads_the_units_and_the_default_experiment(fmus):
    md = read_model_description(str(fmus["controller"]), validate=True)
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["vx"].unit == "m/s" and (units["m/s"].m, units["m/s"].s) == (1, -1)
    assert by_name["curvature"].unit == "1/m" and units["1/m"].m == -1
    assert by_name["steer_cmd"].unit == "rad" and units["rad"].rad == 1
    assert by_name["sigma"].unit == "m/s^2" and by_name["c"].unit == "1/s"
    assert by_name["k1"].unit == "m^0.5/s^2" and units["m^0.5/s^2"] is None and "m^0.5/s^2" in by_name["k1"].description
    experiment = md.defaultExperiment
    assert float(experiment.startTime) == 0.0 and float(experiment.stepSize) == 0.02
    assert float(experiment.stopTime) == pytest.approx(10.0, rel=1e-6)  # 100 m at 36 km/h
    plant = read_model_description(str(fmus["plant"]), validate=True)
    assert float(plant.defaultExperiment.stepSize) == 0.001 and plant.defaultExperiment.stopTime is None
    assert {v.name: v.unit for v in plant.modelVariables}["yaw_rate"] == "rad/s"


def _initialised(fmu_file, parameters=None, inputs=None):
    md = read_model_description(str(fmu_file))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_file)), modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for name, value in {**(parameters or {}), **(inputs or {})}.items():
        fmu.setReal([vr[name]], [value])
    fmu.exitInitializationMode()
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    values = dict(zip((v.name for v in outputs), fmu.getReal([v.valueReference for v in outputs])))
    fmu.terminate()
    fmu.freeInstance()
    return outputs, values


def test_controller_outputs_after_initialisation_are_their_declared_starts(fmus):
    inputs = {"vx": 10.0, "lateral_error": 0.3, "heading_error": 0.05, "speed_ref": 10.0, "steer": 0.01}
    outputs, values = _initialised(fmus["controller"], inputs=inputs)
    assert all(v.initial == "exact" and v.start is not None for v in outputs)
    assert values == {v.name: float(v.start) for v in outputs}
    first = simulate_fmu(str(fmus["controller"]), stop_time=0.04)  # fmpy records the outputs after initialisation first
    assert first["time"][0] == 0.0 and all(first[v.name][0] == float(v.start) for v in outputs)


def test_plant_outputs_after_initialisation_are_its_start(fmus):
    start = {"x0": 3.0, "y0": -2.0, "yaw0": 0.4, "speed0": 15.0}
    outputs, values = _initialised(fmus["plant"], parameters=start, inputs={"speed_target": 15.0})
    assert all(v.initial == "calculated" and v.start is None for v in outputs)  # they depend on the start: no start value
    assert (values["x"], values["y"], values["yaw"], values["vx"]) == (3.0, -2.0, 0.4, 15.0)
    assert (values["vy"], values["yaw_rate"], values["beta"]) == (0.0, 0.0, 0.0)
    first = simulate_fmu(str(fmus["plant"]), stop_time=0.002)
    assert (first["x"][0], first["vx"][0], first["vy"][0]) == (0.0, 20.0, 0.0)  # the default start: speed0 = 20 m/s


def _carried_path(fmu):
    with zipfile.ZipFile(fmu) as z, np.load(io.BytesIO(z.read("resources/path.npz"))) as d:
        return {k: d[k].copy() for k in ("x", "y", "speed")}


def test_fmu_export_takes_runs_path_options(tmp_path):
    from pathfollow.api import make_case
    from pathfollow.experiments.case import resolve

    out = tmp_path / "lanes.fmu"
    assert main(["fmu", "export", "--controller", "stanley", "--runtime", "python", "--out", str(out), "--path", ROAD, "--lanelet", "100,101,102",
                 "--speed-profile", "auto", "--profile-lat-accel", "2.5", "--smooth-path", "0.2"]) == 0
    carried = _carried_path(out)
    native = resolve(make_case(path=ROAD, lanelets=[100, 101, 102], speed_profile="auto", profile_lat_accel=2.5, smooth_path=0.2,
                               controller="stanley", reading="eq14")).path
    assert np.array_equal(carried["x"], native.x) and np.array_equal(carried["speed"], native.speed)
    other = resolve(make_case(path=ROAD, lanelets=[100, 101, 102], controller="stanley", reading="eq14")).path
    assert not np.array_equal(carried["speed"], other.speed)  # the profile options took effect
    assert main(["fmu", "export", "--controller", "stanley", "--out", str(tmp_path / "bad.fmu"), "--lanelet", "100"]) == 2
    assert main(["fmu", "export", "--controller", "stanley", "--out", str(tmp_path / "bad.fmu"), "--path", ROAD, "--lanelet", "100,x"]) == 2
    assert not (tmp_path / "bad.fmu").exists()


def test_every_builtin_diagnostic_and_gain_has_a_readable_unit():
    from pathfollow.controllers.base import DIAGNOSTIC_UNITS
    from pathfollow.controllers.registry import controller_class, controller_names

    for name in controller_names():
        cls = controller_class(name)
        assert set(cls.diagnostic_units) <= set(cls.diagnostic_names), name
        units = {**DIAGNOSTIC_UNITS, **cls.diagnostic_units}
        for diagnostic in cls.diagnostic_names:
            assert diagnostic in units, (name, diagnostic)
            base_unit(units[diagnostic])
        for entry in cls.params_type.describe():
            base_unit(entry.get("unit", "-"))
