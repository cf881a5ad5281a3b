"""The variables and ``modelDescription.xml`` (FMI 2.0) of a standalone controller FMU (:mod:`pathfollow.fmi.c_fmu`).

Value references count per type (Real, Integer, Boolean) in this order: the measurement
inputs (the :class:`Measurement` fields but ``t``, in order: the Python-hosted FMU's), the
outputs (``steer_cmd``, the diagnostics, ``beta_est`` with the observer), the controller's
parameters, the observer's (``sto_*``), and the constants (``nominal_*``: the design car of
Table I and its steering limit; ``control_dt``). A controller parameter the C law cannot
change at run time (:attr:`CLaw.fixed`, e.g. the LQR weights behind its gain table) is a
``local`` constant; the others are tunable parameters, checked as pathfollow checks them.

Units: each distinct unit string gets a ``UnitDefinitions/Unit`` whose ``BaseUnit`` gives the
SI exponents where they are whole numbers (``m^0.5/s^1.5`` is named, without exponents).
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any
from xml.etree import ElementTree

from pathfollow.fmi.c_laws import OBSERVER_PREFIX
from pathfollow.fmi.controller_fmu import INPUT_UNITS  # the Python-hosted FMU's units: one table for both
from pathfollow.params import base as checks

NOMINAL_FIELDS = ("mass", "yaw_inertia", "cg_to_front_axle", "cg_to_rear_axle", "cornering_stiffness_front", "cornering_stiffness_rear",
                  "friction", "max_steer_angle")
_CHECKS: dict[Any, str] = {checks.positive: "positive", checks.non_negative: "non_negative"}
_BASE = {"m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1}, "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "1": {}}


@dataclasses.dataclass
class Var:
    name: str
    type: str  # Real, Integer, Boolean
    causality: str  # input, output, parameter, local
    variability: str  # continuous, discrete, tunable, constant
    start: Any
    unit: str
    description: str
    check: str = "finite"
    vr: int = -1


def variables(cls, params, law, observer, nominal, control_dt: float) -> list[Var]:
    """Every variable of the FMU, value references assigned (module docstring)."""
    from pathfollow.controllers.base import Measurement

    out: list[Var] = []
    for name in Measurement._fields[1:]:
        doc = f"measured {name} ({INPUT_UNITS[name]}, ISO 8855)"
        if name == "beta" and observer is not None:
            doc = "not used: the built-in sto observer estimates the sideslip (rad)"
        out.append(Var(name, "Real", "input", "continuous", 0.0, INPUT_UNITS[name], doc))
    out.append(Var("steer_cmd", "Real", "output", "discrete", 0.0, "rad", "front road-wheel steer command (rad, positive left)"))
    for name, unit in zip(cls.diagnostic_names, law.diag_units):
        out.append(Var(name, "Real", "output", "discrete", 0.0, unit, f"diagnostic {name} of the {cls.name} law after the step"))
    if observer is not None:
        out.append(Var("beta_est", "Real", "output", "discrete", 0.0, "rad", "sideslip estimate of the built-in sto observer (rad)"))
    out += _params(params, "", law.fixed)
    if observer is not None:
        out += _params(observer.params, OBSERVER_PREFIX, (), "sto observer: ")
    docs = {d["name"]: d for d in type(nominal).describe()}
    for name in NOMINAL_FIELDS:
        d = docs[name]
        out.append(Var("nominal_" + name, "Real", "local", "constant", float(getattr(nominal, name)), d["unit"],
                       f"nominal (design) car: {d['doc']} (fixed at export)"))
    out.append(Var("control_dt", "Real", "local", "constant", float(control_dt), "s", "control period T the law was built for (fixed at export)"))
    counters = {"Real": 0, "Integer": 0, "Boolean": 0}
    for v in out:
        v.vr = counters[v.type]
        counters[v.type] += 1
    return out


def _params(params, prefix: str, fixed, doc_prefix: str = "") -> list[Var]:
    docs = {d["name"]: d for d in type(params).describe()}
    out = []
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        kind = "Boolean" if isinstance(value, bool) else ("Integer" if isinstance(value, int) else "Real")
        d = docs[f.name]
        if f.name in fixed or "*" in fixed:
            out.append(Var(prefix + f.name, kind, "local", "constant", value, d["unit"], f"{doc_prefix}{d['doc']} (fixed at export: built into the law's tables)"))
        else:
            out.append(Var(prefix + f.name, kind, "parameter", "tunable", value, d["unit"], f"{doc_prefix}{d['doc']}", _CHECKS.get(f.metadata.get("check"), "finite")))
    return out


def base_unit(unit: str) -> dict[str, int] | None:
    """SI exponents of a unit string such as ``m/s^2``, ``m/s2``, ``kg m^2``, ``N/rad`` (None: not whole, or unknown)."""
    total: dict[str, float] = {}
    parts = unit.split("/")
    for sign, part in [(1, parts[0])] + [(-1, p) for p in parts[1:]]:
        for factor in re.split(r"[\s*.]+", part.strip()):
            if not factor:
                continue
            m = re.fullmatch(r"([A-Za-z]+|1)\^?(-?[0-9.]*)", factor)
            if m is None or m.group(1) not in _BASE:
                return None
            exp = float(m.group(2)) if m.group(2) else 1.0
            for base, e in _BASE[m.group(1)].items():
                total[base] = total.get(base, 0.0) + sign * exp * e
    if any(e != int(e) for e in total.values()):
        return None
    return {k: int(e) for k, e in total.items() if e}


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def model_description(name: str, guid: str, description: str, vars_: list[Var], control_dt: float, sources: list[str]) -> bytes:
    """modelDescription.xml of the FMU (bytes, UTF-8)."""
    from pathfollow.fmi.model_description import standalone_root

    root, cs = standalone_root(name, guid, description)
    files = ElementTree.SubElement(cs, "SourceFiles")
    for f in sources:
        ElementTree.SubElement(files, "File", {"name": f})
    units = ElementTree.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in vars_ if v.type == "Real" and v.unit not in ("", "-")}):
        u = ElementTree.SubElement(units, "Unit", {"name": unit})
        exps = base_unit(unit)
        if exps:
            ElementTree.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
    ElementTree.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": repr(float(control_dt))})
    mv = ElementTree.SubElement(root, "ModelVariables")
    outputs = []
    for index, v in enumerate(vars_, start=1):
        attrs = {"name": v.name, "valueReference": str(v.vr), "description": v.description, "causality": v.causality, "variability": v.variability}
        if v.causality in ("output", "parameter", "local"):
            attrs["initial"] = "exact"
        sv = ElementTree.SubElement(mv, "ScalarVariable", attrs)
        type_attrs = {"start": _fmt(v.start)}
        if v.type == "Real" and v.unit not in ("", "-"):
            type_attrs["unit"] = v.unit
        ElementTree.SubElement(sv, v.type, type_attrs)
        if v.causality == "output":
            outputs.append(index)
    structure = ElementTree.SubElement(root, "ModelStructure")
    out = ElementTree.SubElement(structure, "Outputs")
    for index in outputs:
        ElementTree.SubElement(out, "Unknown", {"index": str(index)})
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)
