"""``pathfollow plant-fmu --runtime c``: our ``dual-track`` plant as a standalone FMI 2.0 co-simulation FMU (C, no Python at run time).

The right-hand side, the default tyre model (simplified MF 5.2 pure slip, normalised-slip
combination), load transfer, wheel spin, the PI speed loop with traction control and ABS,
and the RK4 step the Python-hosted plant FMU takes are ported 1:1 in
``pathfollow/fmi/c/dual_track.c`` (equations: :mod:`pathfollow.models.dual_track`,
:mod:`pathfollow.models.tyres`, :mod:`pathfollow.params.magic_formula`,
:mod:`pathfollow.models.elementary`, :func:`pathfollow.sim.integrators.make_rk4_into`); the FMI
functions are ``pathfollow/fmi/c/plant_fmu.c``. The export writes one header,
``plant_model.h``: the packed parameter vector (:func:`pathfollow.models.dual_track.pack` of the
car and tyre), the index layout, the plant's and the elementary functions' constants and the
start values, every float an exact hexadecimal literal (:func:`pathfollow.fmi.c_laws.c_literal`),
so the C reads the doubles the native plant reads. It compiles with the system C compiler
(:func:`pathfollow.fmi.c_fmu.find_compiler`, ``-O2 -ffp-contract=off``) into
``binaries/linux64/<model>.so`` and zips that with ``sources/`` and ``modelDescription.xml``.

The interface is the Python-hosted plant FMU's (:mod:`pathfollow.fmi.plant_slave`, built by
:func:`pathfollow.fmi.plant_fmu.build_dual_track_fmu`): the same variable names, value
references, causalities, units and descriptions (:data:`pathfollow.fmi.plant_fmu.VARIABLES`),
initial "calculated" outputs listed under ``InitialUnknowns``, a ``DefaultExperiment`` with
step ``internal_step`` and no stop time (completed by :func:`pathfollow.fmi.model_description.complete`).
The steering actuator is not inside: ``steer`` is the applied angle, as in the Python FMU
(``--plant fmu:FILE.fmu`` puts our actuator in front of it).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from pathfollow.errors import ValidationError
from pathfollow.fmi.c_fmu import PLATFORM, TEMPLATES, _check_platform, _compile, find_compiler
from pathfollow.fmi.c_laws import c_literal
from pathfollow.fmi.model_description import complete, standalone_root
from pathfollow.fmi.plant_fmu import VARIABLES, check_internal_step

MODEL_IDENTIFIER = "pathfollow_dual_track"
SOURCES = ("plant_fmu.c", "fmi2_skeleton.h", "dual_track.c", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "LICENSE-FMI.txt")
PARAMETERS = ("x0", "y0", "yaw0", "speed0", "internal_step")
INPUTS = ("steer", "speed_target")
OUTPUTS = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "beta", "ay", "ax")
# the plant's scalar constants the C reads (dual_track.py, magic_formula.py), by their Python names
PLANT_CONSTANTS = ("SLIP_SPEED_FLOOR", "SPIN_SMOOTHING", "SPEED_INTEGRAL_BAND", "SLIP_RATIO_LIMIT", "SLIP_RATIO_BAND", "MIN_BETA_SPEED")


def constants(p, internal_step: float) -> dict[str, float | int]:
    """Every ``#define`` of plant_model.h but the identifier and GUID: layouts, constants, start values."""
    from pathfollow.models import dual_track, elementary, tyres
    from pathfollow.params import magic_formula
    from pathfollow.units import GRAVITY

    out: dict[str, float | int] = {}
    for name, value in vars(dual_track).items():
        if name.startswith("P_") and isinstance(value, int):
            out[name] = value
    for name, value in vars(tyres).items():
        if name.startswith("T_") and isinstance(value, int):
            out[name] = value
    out.update({name: float(getattr(dual_track, name)) for name in PLANT_CONSTANTS})
    out["PF_TINY_SLIP"] = float(magic_formula.TINY_SLIP)
    out["PF_GRAVITY"] = float(GRAVITY)
    for name in ("T3P8", "MOREBITS", "PI", "HALF_PI", "QUARTER_PI", "SIN_DIRECT"):
        out["PF_" + name] = float(getattr(elementary, "_" + name))
    for group in ("P", "Q"):
        for k, value in enumerate(getattr(elementary, "_" + group)):
            out[f"PF_{group}{k}"] = float(value)
    for k in range(1, 12):
        out[f"PF_S{k}"] = float(getattr(elementary, f"_S{k}"))
    out.update({"PF_START_X0": 0.0, "PF_START_Y0": 0.0, "PF_START_YAW0": 0.0, "PF_START_SPEED0": 20.0,
                "PF_START_INTERNAL_STEP": float(internal_step), "PF_START_SPEED_TARGET": 20.0, "PF_N_PARAMS": len(p)})
    return out


def header_body(p, internal_step: float) -> str:
    """plant_model.h without its first three lines (the identifier and the GUID, a hash of this text)."""
    lines = [f"#define {name} {c_literal(value)}" for name, value in constants(p, internal_step).items()]
    lines.append("static const double pf_p[] = {" + ", ".join(c_literal(float(v)) for v in p) + "};")
    return "\n".join(lines) + "\n"


def model_description(guid: str, internal_step: float, description: str) -> bytes:
    """modelDescription.xml: plant_slave.py's variables in its order (value references 0..15), completed as the Python FMU's is."""
    root, cs = standalone_root(MODEL_IDENTIFIER, guid, description)
    ElementTree.SubElement(ElementTree.SubElement(cs, "SourceFiles"), "File", {"name": SOURCES[0]})
    categories = ElementTree.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "Log messages with fmi2Error status."), ("logAll", "Log all messages.")):
        ElementTree.SubElement(categories, "Category", {"name": name, "description": text})
    variables = ElementTree.SubElement(root, "ModelVariables")
    starts = {"x0": 0.0, "y0": 0.0, "yaw0": 0.0, "speed0": 20.0, "internal_step": float(internal_step), "steer": 0.0, "speed_target": 20.0}
    for vr, name in enumerate((*PARAMETERS, *INPUTS, *OUTPUTS)):
        attrs = {"name": name, "valueReference": str(vr)}
        if name in PARAMETERS:
            attrs.update(causality="parameter", variability="tunable")
        elif name in INPUTS:
            attrs.update(causality="input")
        else:
            attrs.update(causality="output", initial="calculated")
        var = ElementTree.SubElement(variables, "ScalarVariable", attrs)
        ElementTree.SubElement(var, "Real", {"start": repr(starts[name])} if name in starts else {})
    outputs = ElementTree.SubElement(ElementTree.SubElement(root, "ModelStructure"), "Outputs")
    for index in range(len(PARAMETERS) + len(INPUTS) + 1, len(PARAMETERS) + len(INPUTS) + len(OUTPUTS) + 1):
        ElementTree.SubElement(outputs, "Unknown", {"index": str(index)})
    complete(root, {name: unit for name, (unit, _) in VARIABLES.items()}, {name: text for name, (_, text) in VARIABLES.items()},
             {"startTime": 0.0, "stepSize": float(internal_step)})
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)


def build_dual_track_c_fmu(out: str | os.PathLike, vehicle=None, tire=None, *, internal_step: float = 0.001) -> Path:
    """Build the standalone (C) FMU of our ``dual-track`` plant at ``out``; returns its path.

    The arguments are :func:`pathfollow.fmi.plant_fmu.build_dual_track_fmu`'s: the car (default
    the c-class preset) on ``tire`` (default tyre A), the RK4 step ``internal_step`` (s).
    """
    from pathfollow.models import dual_track
    from pathfollow.params.tyres import TIRE_A
    from pathfollow.params.vehicle import C_CLASS

    check_internal_step(internal_step)
    out = Path(out)
    if out.suffix != ".fmu":
        raise ValidationError("out", str(out), "must end in .fmu")
    _check_platform()
    compiler = find_compiler()
    p = dual_track.pack(vehicle or C_CLASS, tire or TIRE_A)
    if not (len(p) == dual_track.N_PARAMS and all(math.isfinite(float(v)) for v in p)):
        raise ValidationError("vehicle", "packed parameters", f"must be {dual_track.N_PARAMS} finite numbers (the default tyre model's layout)")
    body = header_body(p, internal_step)
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pathfollow-plant-fmu:" + MODEL_IDENTIFIER + "\n" + body)) + "}"
    header = (f"/* generated by pathfollow plant-fmu --runtime c: {MODEL_IDENTIFIER} */\n#define PF_MODEL_IDENTIFIER \"{MODEL_IDENTIFIER}\"\n"
              f"#define PF_GUID \"{guid}\"\n" + body)
    description = "pathfollow dual-track plant (four-wheel planar, combined-slip Magic Formula, PI speed loop), standalone C (no Python at run time)"
    xml = model_description(guid, internal_step, description)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="pathfollow_cplant_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for f in SOURCES:
            shutil.copyfile(TEMPLATES / f, src / f)
        (src / "plant_model.h").write_text(header)
        binary = Path(tmp) / f"{MODEL_IDENTIFIER}.so"
        _compile(compiler, src, binary, SOURCES[0])
        part = out.with_name(out.name + ".part")
        try:
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", xml)
                z.write(binary, f"binaries/{PLATFORM}/{MODEL_IDENTIFIER}.so")
                for source in sorted(src.iterdir()):
                    z.write(source, f"sources/{source.name}")
        except BaseException:  # disk full, interrupt: no half-written FMU left beside the old one
            part.unlink(missing_ok=True)
            raise
        part.replace(out)
    return out
