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

pythonfmu 0.7 writes no ``ModelStructure/InitialUnknowns``, which FMI 2.0 requires for
outputs that are calculated during initialisation; :func:`export_controller_fmu` adds
them, so fmpy's validation reports no problem.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from pathfollow.errors import ValidationError
from pathfollow.fmi.controller_runtime import INPUTS, PATH_FILE, SPEC_FILE, save_path

SCRIPT_NAME = "pathfollow_controller.py"
_TYPES = {bool: "boolean", int: "integer", float: "real"}
INPUT_UNITS = {"x": "m", "y": "m", "yaw": "rad", "vx": "m/s", "vy": "m/s", "yaw_rate": "rad/s", "ay": "m/s2", "beta": "rad", "steer": "rad",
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
        parameters.append({"name": f.name, "type": kind, "doc": f"{d.get('doc', f.name)} ({d.get('unit', '-')})"})
    case = resolved.case
    return {
        "controller": case.controller, "model_name": model_name(case.controller),
        "description": f"pathfollow {case.controller} controller: {type(controller).description}",
        "gains": params.to_dict(), "parameters": parameters, "nominal_vehicle": case.nominal_vehicle.to_dict(), "control_dt": case.sim.control_dt,
        "input_docs": {name: f"measured {name} ({INPUT_UNITS[name]}, ISO 8855)" for name in INPUTS},
        "output_docs": {"steer_cmd": "front road-wheel steer command (rad, positive left)"},
    }


def export_controller_fmu(case, out: Path) -> Path:
    """Build ``out`` (an ``.fmu``) for the case's controller, gains, reference path, nominal car and control period."""
    from pythonfmu.builder import FmuBuilder

    from pathfollow.experiments.case import resolve

    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("--out", str(out), "must name a .fmu file")
    resolved = resolve(case)
    spec = fmu_spec(resolved)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pathfollow_fmu_") as tmp:
        tmp_dir = Path(tmp)
        script = tmp_dir / SCRIPT_NAME
        shutil.copyfile(Path(__file__).with_name("controller_slave.py"), script)
        (tmp_dir / SPEC_FILE).write_text(json.dumps(spec, indent=1))
        save_path(resolved.path, tmp_dir / PATH_FILE)
        saved_path = list(sys.path)
        try:
            FmuBuilder.build_FMU(script, dest=tmp_dir / "build.fmu", project_files=[tmp_dir / SPEC_FILE, tmp_dir / PATH_FILE])
        finally:
            sys.path[:] = saved_path  # the builder inserts the script's folder
            sys.modules.pop(Path(SCRIPT_NAME).stem, None)
        _add_initial_unknowns(tmp_dir / "build.fmu", out)
    return out


def _add_initial_unknowns(src: Path, dest: Path) -> None:
    """Copy the FMU, listing its outputs under ModelStructure/InitialUnknowns as well."""
    with zipfile.ZipFile(src) as zin:
        root = ElementTree.fromstring(zin.read("modelDescription.xml"))
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs") if structure is not None else None
        if structure is not None and outputs is not None and structure.find("InitialUnknowns") is None:
            initial = ElementTree.SubElement(structure, "InitialUnknowns")
            for unknown in outputs.findall("Unknown"):
                ElementTree.SubElement(initial, "Unknown", attrib={"index": unknown.get("index", "")})
        tmp = dest.with_name(dest.name + ".part")
        try:
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    data = ElementTree.tostring(root, encoding="utf-8", xml_declaration=True) if item.filename == "modelDescription.xml" else zin.read(item.filename)
                    zout.writestr(item, data)
        except BaseException:  # disk full, interrupt: no half-written FMU left beside the old one
            tmp.unlink(missing_ok=True)
            raise
    tmp.replace(dest)
