"""The one writer of cvfmu's model descriptions, printed from the interface table.

FMI 2.0 (:func:`fmi2_description`): the whole ``modelDescription.xml`` — the variables with
their units, ranges and starts, the unit definitions with base units, the model structure,
the default experiment and the cvfmu annotation (:mod:`.annotation`) — from an
:class:`~.interface.Interface`; the Python FMU's build keeps only pythonfmu's header (guid,
capabilities, log categories) and the native build writes its own. FMI 3.0
(:func:`complete_fmi3`): pythonfmu3 writes the variables and their arrays; the table adds
what it cannot (ranges, the annotation) and the base units it gets wrong.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

from .annotation import annotate
from .interface import BASE_UNITS, INPUT, OUTPUT, PARAMETER

FMI2_TYPES = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
FMI3_TYPES = {float: "Float64", int: "Int32"}


def _variability(v) -> str:
    if v.causality == PARAMETER:
        return "fixed"
    return "continuous" if v.kind is float else "discrete"


def _start(v) -> str:
    if v.kind is bool:
        return "true" if v.default else "false"
    if v.kind is float:
        return repr(float(v.default))
    return str(v.default)


def _set_range(number, v, kind) -> None:
    """min and max on a number's element where the variable has them (None: open end)."""
    for attribute, value in (("min", v.minimum), ("max", v.maximum)):
        if value is not None:
            number.set(attribute, repr(kind(value)))


def fmi2_description(interface, *, attributes: dict, cosimulation: dict, experiment,
                     log_categories=None, source_files=()) -> ElementTree.Element:
    """The FMI 2.0 model description of ``interface``: ``attributes`` of the root (guid,
    modelName, generationTool...), ``cosimulation`` the CoSimulation element's (the
    capabilities, modelIdentifier), ``experiment`` (start, stop, step), ``log_categories``
    an element to copy, ``source_files`` the sources of a source FMU."""
    root = ElementTree.Element("fmiModelDescription", {"fmiVersion": "2.0", **attributes})
    cosim = ElementTree.SubElement(root, "CoSimulation", cosimulation)
    if source_files:
        files = ElementTree.SubElement(cosim, "SourceFiles")
        for name in source_files:
            ElementTree.SubElement(files, "File", name=name)
    variables = interface.variables
    used = sorted({v.unit for v in variables if v.unit and v.kind is float})
    if used:
        definitions = ElementTree.SubElement(root, "UnitDefinitions")
        for unit in used:
            element = ElementTree.SubElement(definitions, "Unit", name=unit)
            if unit in BASE_UNITS:
                ElementTree.SubElement(element, "BaseUnit",
                                       {k: str(x) for k, x in BASE_UNITS[unit].items()})
    if log_categories is not None:
        root.append(log_categories)
    start, stop, step = experiment
    ElementTree.SubElement(root, "DefaultExperiment", startTime=repr(float(start)),
                           stopTime=repr(float(stop)), stepSize=repr(float(step)))
    model_variables = ElementTree.Element("ModelVariables")
    outputs = []
    for index, v in enumerate(variables):
        element = ElementTree.SubElement(model_variables, "ScalarVariable", {
            "name": v.name, "valueReference": str(index), "description": v.description,
            "causality": v.causality, "variability": _variability(v)})
        number = ElementTree.SubElement(element, FMI2_TYPES[v.kind])
        if v.causality in (PARAMETER, INPUT):
            number.set("start", _start(v))
        if v.kind is float and v.unit:
            number.set("unit", v.unit)
        if v.kind in (float, int):
            _set_range(number, v, v.kind)
        if v.causality == OUTPUT:
            outputs.append(index + 1)
    root.append(model_variables)  # after the annotation, which annotate() puts before it
    annotate(root, interface.effects, interface.violations, interface.choices())
    structure = ElementTree.SubElement(root, "ModelStructure")
    for tag in ("Outputs", "InitialUnknowns"):
        holder = ElementTree.SubElement(structure, tag)
        for index in outputs:
            ElementTree.SubElement(holder, "Unknown", index=str(index))
    return root


def python_fmi2_description(root, interface) -> ElementTree.Element:
    """The Python FMU's model description: pythonfmu's header (the guid, the capabilities,
    the log categories) around the variables printed from the table, whose value
    references are pythonfmu's (the order in which the binding registered them)."""
    names = [v.get("name") for v in root.find("ModelVariables")]
    if names != [v.name for v in interface.variables]:
        raise RuntimeError("pythonfmu registered the variables in another order than the "
                           "interface table")
    experiment = root.find("DefaultExperiment")
    attributes = {k: x for k, x in root.attrib.items() if k != "fmiVersion"}
    return fmi2_description(
        interface, attributes=attributes, cosimulation=dict(root.find("CoSimulation").attrib),
        experiment=(experiment.get("startTime"), experiment.get("stopTime"),
                    experiment.get("stepSize")),
        log_categories=root.find("LogCategories"))


def complete_fmi3(root, interface) -> None:
    """The FMI 3.0 model description's completion: the ranges (pythonfmu3 0.3.4's variables
    take no min or max) and the cvfmu annotation; pythonfmu3 writes the units, base units
    included, and the initial unknowns itself."""
    by_name = {v.name: v for v in interface.variables}
    for element in root.find("ModelVariables"):
        v = by_name.get(element.get("name"))
        if v is not None and element.tag in FMI3_TYPES.values():
            _set_range(element, v, float if element.tag == "Float64" else int)
    for unit in root.iterfind("UnitDefinitions/Unit"):
        base = unit.find("BaseUnit")
        if base is not None and unit.get("name") not in BASE_UNITS:
            unit.remove(base)  # pythonfmu3 writes an empty one, which would say unitless
    annotate(root, interface.effects, interface.violations, interface.choices())


def rewrite(fmu: Path, change) -> None:
    """Replace the FMU's modelDescription.xml by ``change(root)`` (or the root changed in
    place where it returns None)."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    root = ElementTree.fromstring(entries["modelDescription.xml"])
    root = change(root) or root
    entries["modelDescription.xml"] = to_bytes(root)
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    tmp.replace(fmu)


def to_bytes(root) -> bytes:
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)
