"""An FMI 2.0 co-simulation FMU as the plant (``--plant fmu:FILE.fmu``), driven with fmpy.

The FMU is stepped by the simulator's external-plant kernel
(:mod:`pathfollow.sim.external`) at the communication step ``plant_dt``: per
step our steering actuator (eq. 14) gives the applied road-wheel angle, which
is set as the FMU's steer input and held over ``doStep(plant_dt)``; its drive
input is our speed target (an FMU with its own speed controller) or our PI
speed loop's acceleration command. The FMU integrates itself; a vehicle FMU
whose internal step is the communication step and whose method is the one its
native model uses gives that model's trace (see the round-trip test).

Variable mapping: a TOML or JSON file beside the FMU with its stem
(``car.fmu`` -> ``car.toml`` or ``car.json``), else the defaults below by name.
Keys (every value an FMU variable name; docs/fmu-plant.md has an example)::

    drive = "speed_target"          # or "acceleration": which drive input the FMU takes
    [inputs]   steer, drive         # road-wheel angle (rad) and speed (m/s) or acceleration (m/s^2)
    [outputs]  x, y, yaw, vx, vy, yaw_rate  (required), beta, ay, ax  (optional)
    [start]    x, y, yaw, speed     # parameters set before initialisation (optional each)
    [parameters] NAME = value       # further FMU parameters to set

All values SI, ISO 8855 signs. A missing optional output is computed: beta from
vx, vy; ax, ay from the velocity change over the step.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from pathfollow.errors import ValidationError
from pathfollow.models.external import DRIVE_INPUTS, ExternalModel, ExternalPlant

REQUIRED_OUTPUTS = ("x", "y", "yaw", "vx", "vy", "yaw_rate")
OPTIONAL_OUTPUTS = ("beta", "ay", "ax")
START_KEYS = {"x": "x0", "y": "y0", "yaw": "yaw0", "speed": "speed0"}
_MODELS: dict[tuple[str, float], ExternalModel] = {}


def _read_mapping_file(fmu: Path) -> dict[str, Any]:
    for suffix in (".toml", ".json"):
        path = fmu.with_suffix(suffix)
        if path.is_file():
            try:
                if suffix == ".toml":
                    import tomllib

                    return tomllib.loads(path.read_text(encoding="utf-8-sig"))
                return json.loads(path.read_text(encoding="utf-8-sig"))
            except (ValueError, RecursionError) as exc:
                raise ValidationError("fmu mapping", str(path), f"cannot be read: {exc}") from None
    return {}


def resolve_mapping(fmu: Path, variables: dict[str, Any]) -> dict[str, Any]:
    """The mapping of ``fmu`` (its file or the defaults), checked against the FMU's variables."""
    data = _read_mapping_file(fmu)
    unknown = set(data) - {"drive", "inputs", "outputs", "start", "parameters"}
    if unknown:
        raise ValidationError("fmu mapping", sorted(unknown)[0], "unknown key; known: drive, inputs, outputs, start, parameters")
    by_causality = {c: {n for n, v in variables.items() if v.causality == c} for c in ("input", "output", "parameter")}
    drive = data.get("drive") or ("speed_target" if "speed_target" in by_causality["input"] else "acceleration")
    if drive not in DRIVE_INPUTS:
        raise ValidationError("fmu mapping drive", drive, f"must be one of {', '.join(DRIVE_INPUTS)}")
    inputs = {"steer": "steer", "drive": drive, **data.get("inputs", {})}
    outputs = {name: name for name in REQUIRED_OUTPUTS + OPTIONAL_OUTPUTS if name in by_causality["output"]}
    outputs.update(data.get("outputs", {}))
    start = {key: name for key, name in START_KEYS.items() if name in by_causality["parameter"]}
    start.update(data.get("start", {}))
    for role, table, kinds in (("inputs", inputs, ("input",)), ("outputs", outputs, ("output",)), ("start", start, ("parameter", "input"))):
        for key, name in table.items():
            if name not in variables or variables[name].causality not in kinds:
                raise ValidationError(f"fmu mapping {role}.{key}", name, f"is not an {' or '.join(kinds)} variable of {fmu.name}")
    missing = [name for name in REQUIRED_OUTPUTS if name not in outputs]
    if missing:
        raise ValidationError("fmu mapping outputs", missing[0], f"{fmu.name} has no output for it; map it in {fmu.with_suffix('.toml').name}")
    parameters = dict(data.get("parameters", {}))
    for name, value in parameters.items():
        if name not in variables:
            raise ValidationError("fmu mapping parameters", name, f"is not a variable of {fmu.name}")
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValidationError(f"fmu mapping parameters.{name}", value, "must be a finite number")
    return {"drive": drive, "inputs": inputs, "outputs": outputs, "start": start, "parameters": parameters}


def fmu_model(file: str) -> ExternalModel:
    """The external plant of the FMU at ``file`` (checked and unpacked once per file version)."""
    from pathfollow.io import check_input_file

    name = "fmu:" + file
    path = check_input_file("plant", Path(file).expanduser() if file else file)
    key = (str(path.resolve()), path.stat().st_mtime)
    if key in _MODELS:
        return _MODELS[key]
    from fmpy import extract, read_model_description

    try:
        description = read_model_description(str(path))
    except Exception as exc:  # fmpy raises plain exceptions for a broken archive or XML
        raise ValidationError("plant", name, f"not a readable FMU: {exc}") from None
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise ValidationError("plant", name, "must be an FMI 2.0 co-simulation FMU")
    variables = {v.name: v for v in description.modelVariables}
    mapping = resolve_mapping(path, variables)
    unzipped = extract(str(path))
    _remove_at_exit(unzipped)
    refs = {n: v.valueReference for n, v in variables.items()}

    def build(setup) -> FMUPlant:
        return FMUPlant(description, unzipped, refs, mapping)

    model = ExternalModel(name, f"FMI 2.0 co-simulation FMU {path.name} ({description.modelName})", REQUIRED_OUTPUTS + OPTIONAL_OUTPUTS, build, uses_tire=False)
    _MODELS[key] = model
    return model


def _remove_at_exit(directory: str) -> None:
    """Delete fmpy's unpacked copy when this process ends (not a forked worker's: it shares it)."""
    import atexit
    import shutil

    owner = os.getpid()

    def remove() -> None:
        if os.getpid() == owner:
            shutil.rmtree(directory, ignore_errors=True)

    atexit.register(remove)


class FMUPlant(ExternalPlant):
    """One run's FMU instance. ``state`` mirrors the outputs (x, y, yaw, vx, vy, yaw_rate, beta, ay, ax)."""

    def __init__(self, description, unzipped: str, refs: dict[str, int], mapping: dict[str, Any]) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.drive_input = mapping["drive"]
        self.mapping = mapping
        self.refs = refs
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped, modelIdentifier=description.coSimulation.modelIdentifier, instanceName="pathfollow_plant")
        self._in = [refs[mapping["inputs"]["steer"]], refs[mapping["inputs"]["drive"]]]
        outs = mapping["outputs"]
        self._names = [n for n in REQUIRED_OUTPUTS + OPTIONAL_OUTPUTS if n in outs]
        self._out = [refs[outs[n]] for n in self._names]
        self._full = self._names == list(REQUIRED_OUTPUTS + OPTIONAL_OUTPUTS)
        self._live = False

    def start(self, x, y, yaw, speed):
        fmu = self.fmu
        fmu.instantiate()
        self._live = True
        fmu.setupExperiment(startTime=0.0)
        values = {"x": x, "y": y, "yaw": yaw, "speed": speed}
        names = [self.mapping["start"][k] for k in values if k in self.mapping["start"]]
        vals = [float(values[k]) for k in values if k in self.mapping["start"]]
        names += list(self.mapping["parameters"])
        vals += [float(v) for v in self.mapping["parameters"].values()]
        if names:
            fmu.setReal([self.refs[n] for n in names], vals)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        state = np.zeros(9)
        self._read(state, 0.0)
        return state

    def _read(self, state: np.ndarray, dt: float) -> None:
        values = self.fmu.getReal(self._out)
        if self._full:
            state[:] = values
            return
        got = dict(zip(self._names, values))
        vx_old, vy_old = state[3], state[4]
        for i, n in enumerate(REQUIRED_OUTPUTS):
            state[i] = got[n]
        vx, vy, r = state[3], state[4], state[5]
        state[6] = got.get("beta", math.atan2(vy, max(vx, 0.1)))
        state[7] = got.get("ay", (vy - vy_old) / dt + vx * r if dt > 0 else vx * r)
        state[8] = got.get("ax", (vx - vx_old) / dt - vy * r if dt > 0 else 0.0)

    def do_step(self, t, dt, steer, drive, state) -> None:
        self.fmu.setReal(self._in, [steer, drive])
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        self._read(state, dt)

    def forward_speed(self, state) -> float:
        return float(state[3])

    def outputs(self, t, state, steer, drive):
        return tuple(state.tolist())

    def close(self) -> None:
        if self._live:
            self._live = False
            try:
                self.fmu.terminate()
            finally:
                self.fmu.freeInstance()
