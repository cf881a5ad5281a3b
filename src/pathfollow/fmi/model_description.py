"""Complete a pythonfmu ``modelDescription.xml``: units, descriptions, the default experiment, initial unknowns.

Source: FMI 2.0.4 standard, sections 2.2.1 (the element order of ``fmiModelDescription``:
CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment, VendorAnnotations,
ModelVariables, ModelStructure), 2.2.2 (UnitDefinitions), 2.2.5 (DefaultExperiment), 2.2.7
(``initial``: an output with initial "exact" has a start value and is not an initial unknown; one
with "calculated" or "approx" is listed under ``ModelStructure/InitialUnknowns``) and 2.2.8.

pythonfmu 0.7 writes no units, no ``InitialUnknowns`` and no description it was not given;
:func:`finish_fmu` rewrites the FMU's XML with them (the rest of the archive copied unchanged):
every Real variable gets the ``unit`` of its name in ``units`` and a ``<Unit>`` of that name in
``UnitDefinitions`` (its SI base-unit exponents; see :mod:`pathfollow.fmi.si_units`).
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Mapping
from xml.etree import ElementTree

from pathfollow.fmi.si_units import fmi_exponents, unit_name

_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories", "DefaultExperiment",
          "VendorAnnotations", "ModelVariables", "ModelStructure")


def _place(root: ElementTree.Element, tag: str) -> ElementTree.Element:
    """``root``'s child ``tag``, new (empty) and at its place in the standard's order."""
    old = root.find(tag)
    if old is not None:
        root.remove(old)
    element = ElementTree.Element(tag)
    rank = _ORDER.index(tag)
    index = sum(1 for child in root if child.tag in _ORDER and _ORDER.index(child.tag) < rank)
    root.insert(index, element)
    return element


def complete(root: ElementTree.Element, units: Mapping[str, str], descriptions: Mapping[str, str],
             experiment: Mapping[str, float | None]) -> None:
    """Add units, descriptions, the default experiment and the initial unknowns to a parsed ``fmiModelDescription``."""
    variables = root.find("ModelVariables")
    if variables is None:
        raise ValueError("modelDescription.xml has no ModelVariables")
    declared: dict[str, str] = {}
    initial_unknowns: list[int] = []
    for index, var in enumerate(variables.findall("ScalarVariable"), start=1):
        name = var.get("name", "")
        if name in descriptions:
            var.set("description", descriptions[name])
        real = var.find("Real")
        if real is not None and name in units:
            declared[unit_name(units[name])] = units[name]
            real.set("unit", unit_name(units[name]))
        if var.get("causality") == "output" and var.get("initial", "calculated") in ("calculated", "approx"):
            initial_unknowns.append(index)
    unit_definitions = _place(root, "UnitDefinitions")
    for name in sorted(declared):
        unit = ElementTree.SubElement(unit_definitions, "Unit", attrib={"name": name})
        exponents = fmi_exponents(declared[name])
        if exponents is not None:
            ElementTree.SubElement(unit, "BaseUnit", attrib=exponents)
    if not declared:
        root.remove(unit_definitions)
    default = _place(root, "DefaultExperiment")
    for key in ("startTime", "stopTime", "tolerance", "stepSize"):
        if experiment.get(key) is not None:
            default.set(key, repr(float(experiment[key])))  # type: ignore[arg-type]
    structure = root.find("ModelStructure")
    if structure is None:
        structure = _place(root, "ModelStructure")
    old = structure.find("InitialUnknowns")
    if old is not None:
        structure.remove(old)
    if initial_unknowns:
        initial = ElementTree.SubElement(structure, "InitialUnknowns")
        for index in initial_unknowns:
            ElementTree.SubElement(initial, "Unknown", attrib={"index": str(index)})


def finish_fmu(src: Path, dest: Path, units: Mapping[str, str], descriptions: Mapping[str, str],
               experiment: Mapping[str, float | None]) -> Path:
    """Copy the FMU ``src`` to ``dest`` (written whole, then renamed) with its model description completed (:func:`complete`)."""
    with zipfile.ZipFile(src) as zin:
        root = ElementTree.fromstring(zin.read("modelDescription.xml"))
        complete(root, units, descriptions, experiment)
        ElementTree.indent(root, space="\t")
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
    return dest


def standalone_root(model_identifier: str, guid: str, description: str) -> tuple[ElementTree.Element, ElementTree.Element]:
    """The fmiModelDescription and CoSimulation elements of a standalone C FMU (controller or plant): the same
    capabilities for both (variable communication steps, many instances per process, no FMU state, no
    directional derivatives; fmi/c/fmi2_skeleton.h answers the functions they declare false)."""
    from pathfollow import __version__

    root = ElementTree.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model_identifier, "guid": guid, "description": description, "author": "pathfollow",
        "generationTool": f"pathfollow {__version__}", "variableNamingConvention": "flat", "numberOfEventIndicators": "0"})
    cs = ElementTree.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    return root, cs
