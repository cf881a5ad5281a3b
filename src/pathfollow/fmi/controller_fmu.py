"""``pathfollow fmu export``: a registered controller as an FMI 2.0 co-simulation FMU (pythonfmu).

The FMU's inputs are the measurement signals (:class:`Measurement` fields, SI units, ISO
8855 signs; ``t`` is the communication point), its output the steer command ``steer_cmd``
(rad) and the controller's diagnostics, its tunable parameters the controller's gains.
It carries the case's reference path and nominal vehicle (path-aware controllers read
them in ``reset``) and the control period as the default experiment's step size.

pythonfmu bundles its own Python sources and a small C wrapper (linux64, win64) that
embeds the host's Python (it needs ``libpython3.x`` and ``pythonfmu``'s runtime, both
copied or found); pathfollow itself, numpy, numba and the rest are **not** bundled: the
host Python that runs the FMU must import ``pathfollow`` (``pip install pathfollow`` into
the interpreter CarSim/Simulink/OpenModelica are configured to load, or PYTHONPATH).

pythonfmu 0.7 writes no units and no ``ModelStructure/InitialUnknowns``;
:func:`export_controller_fmu` completes the model description
(:mod:`pathfollow.fmi.model_description`): every Real variable's unit (inputs and
``steer_cmd`` SI, each gain's unit as its parameter declares it, each diagnostic's from
``Controller.diagnostic_units``) defined in ``UnitDefinitions`` by its SI base-unit
exponents, a description on every variable, and a ``DefaultExperiment`` (start 0, stop the
case's ``duration`` or else the reference path's travel time at its speeds, step the control
period). The outputs are initial "exact" with start 0: the FMU outputs 0 until its first
``doStep`` computes a command (the inputs set during initialisation are read there).
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import Any

from pathfollow.controllers.base import DIAGNOSTIC_UNITS
from pathfollow.errors import ValidationError
from pathfollow.fmi.controller_runtime import INPUTS, PATH_FILE, SPEC_FILE, save_path
from pathfollow.fmi.pythonfmu_build import build_python_fmu

SCRIPT_NAME = "pathfollow_controller.py"
_TYPES = {bool: "boolean", int: "integer", float: "real"}
INPUT_UNITS = {"x": "m", "y": "m", "yaw": "rad", "vx": "m/s", "vy": "m/s", "yaw_rate": "rad/s", "ay": "m/s^2", "beta": "rad", "steer": "rad",
               "s": "m", "lateral_error": "m", "heading_error": "rad", "lateral_error_rate": "m/s", "curvature": "1/m", "speed_ref": "m/s",
               "lateral_error_front": "m", "heading_error_front": "rad", "s_front": "m"}


def model_name(controller: str) -> str:
    return "pathfollow_" + re.sub(r"[^0-9A-Za-z_]", "_", controller)


def fmu_spec(resolved) -> dict[str, Any]:
    """The JSON the FMU carries: controller, gains (every parameter), nominal vehicle, control period, variable docs."""
    controller = resolved.controller
    params = controller.params
    described = {d["name"]: d for d in type(params).describe()}
    parameters = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        kind = _TYPES.get(type(value))
        if kind is None:
            raise ValidationError(f"controller.{f.name}", value, "only real, integer and boolean gains can be FMU parameters")
        d = described.get(f.name, {})
        parameters.append({"name": f.name, "type": kind, "doc": f"{d.get('doc', f.name)} ({d.get('unit', '-')})", "unit": d.get("unit", "-")})
    case = resolved.case
    diagnostic_units = {**DIAGNOSTIC_UNITS, **type(controller).diagnostic_units}
    diagnostics = {name: diagnostic_units.get(name) for name in type(controller).diagnostic_names}
    output_docs = {"steer_cmd": "front road-wheel steer command (rad, positive left)"}
    output_docs.update({name: f"{case.controller} diagnostic {name} ({unit or 'unit not declared by the controller'})" for name, unit in diagnostics.items()})
    return {
        "controller": case.controller, "model_name": model_name(case.controller),
        "description": f"pathfollow {case.controller} controller: {type(controller).description}",
        "gains": params.to_dict(), "parameters": parameters, "nominal_vehicle": case.nominal_vehicle.to_dict(), "control_dt": case.sim.control_dt,
        "input_docs": {name: f"measured {name} ({INPUT_UNITS[name]}, ISO 8855)" for name in INPUTS},
        "output_docs": output_docs, "stop_time": stop_time(resolved),
        "units": {**INPUT_UNITS, "steer_cmd": "rad", **{n: u for n, u in diagnostics.items() if u is not None},
                  **{p["name"]: p["unit"] for p in parameters if p["type"] == "real"}},
    }


def stop_time(resolved) -> float | None:
    """The default experiment's stop time: the case's ``duration``, else the time the reference path takes at its
    speeds (a run ends at the path's end, about then); None where a speed is not positive."""
    if resolved.case.sim.duration > 0:
        return float(resolved.case.sim.duration)
    import numpy as np

    path = resolved.path
    speed = np.asarray(path.speed, dtype=float)
    if speed.size < 2 or not np.all(np.isfinite(speed)) or np.any(speed <= 0):
        return None
    segments = np.hypot(np.diff(path.x), np.diff(path.y))
    return float(np.sum(segments / (0.5 * (speed[1:] + speed[:-1]))))


def export_controller_fmu(case, out: Path) -> Path:
    """Build ``out`` (an ``.fmu``) for the case's controller, gains, reference path, nominal car and control period."""
    import io

    from pathfollow.experiments.case import resolve

    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("--out", str(out), "must name a .fmu file")
    resolved = resolve(case)
    spec = fmu_spec(resolved)
    path_npz = io.BytesIO()
    save_path(resolved.path, path_npz)
    experiment = {"startTime": 0.0, "stopTime": spec["stop_time"], "stepSize": spec["control_dt"]}
    docs = {**spec["input_docs"], **spec["output_docs"], **{p["name"]: p["doc"] for p in spec["parameters"]}}
    return build_python_fmu(Path(__file__).with_name("controller_slave.py"), SCRIPT_NAME, {SPEC_FILE: json.dumps(spec, indent=1).encode(),
                            PATH_FILE: path_npz.getvalue()}, out, spec["units"], docs, experiment)
