"""The one writer of cvfmu's model descriptions, printed from the interface table.

For each FMI version one function writes the whole ``modelDescription.xml`` — the variables
with their units, ranges and starts, the unit definitions with base units, the model
structure, the default experiment and the cvfmu annotation (:mod:`.annotation`) — from an
:class:`~.interface.Interface`: :func:`fmi2_description`, and :func:`fmi3_description` over
the FMI 3.0 layout of the same table (:mod:`.fmi3_layout`: ``time``, the arrays and their
dimensions). The caller gives only the header: the root's attributes, the CoSimulation
element's capabilities, the log categories. The native build writes its own header; the
Python FMU's build keeps pythonfmu's (pythonfmu3's) and replaces the rest
(:func:`python_fmi2_description`, :func:`python_fmi3_description`).
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

from .annotation import annotate
from .fmi3_layout import variables as fmi3_variables
from .interface import BASE_UNITS, INPUT, OUTPUT, PARAMETER

FMI2_TYPES = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
FMI3_TYPES = {float: "Float64", int: "Int32", bool: "Boolean", str: "String"}


def _variability(v) -> str:
    if v.causality == PARAMETER:
        return "fixed"
    return "continuous" if v.kind is float else "discrete"


def _text(kind, value) -> str:
    """A start value as the model description writes it."""
    if kind is bool:
        return "true" if value else "false"
    if kind is float:
        return repr(float(value))
    return str(value)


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
    _unit_definitions(root, variables)
    if log_categories is not None:
        root.append(log_categories)
    _default_experiment(root, experiment)
    model_variables = ElementTree.Element("ModelVariables")
    outputs = []
    for index, v in enumerate(variables):
        element = ElementTree.SubElement(model_variables, "ScalarVariable", {
            "name": v.name, "valueReference": str(index), "description": v.description,
            "causality": v.causality, "variability": _variability(v)})
        number = ElementTree.SubElement(element, FMI2_TYPES[v.kind])
        if v.causality in (PARAMETER, INPUT):
            number.set("start", _text(v.kind, v.default))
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


def _unit_definitions(root, variables) -> None:
    """The units of the Float variables, with their base units (none: unitless)."""
    used = sorted({v.unit for v in variables if v.unit and v.kind is float})
    if used:
        definitions = ElementTree.SubElement(root, "UnitDefinitions")
        for unit in used:
            element = ElementTree.SubElement(definitions, "Unit", name=unit)
            if unit in BASE_UNITS:
                ElementTree.SubElement(element, "BaseUnit",
                                       {k: str(x) for k, x in BASE_UNITS[unit].items()})


def _default_experiment(root, experiment) -> None:
    start, stop, step = experiment
    ElementTree.SubElement(root, "DefaultExperiment", startTime=repr(float(start)),
                           stopTime=repr(float(stop)), stepSize=repr(float(step)))


def _header(root) -> dict:
    """What a Python FMU's build keeps of the exporter's description: the root's attributes
    (the guid or instantiation token, the generation tool...), the CoSimulation element's
    (the capabilities, the model identifier its binary is named by), the default experiment
    of the entry script and the log categories the binding declares."""
    experiment = root.find("DefaultExperiment")
    return dict(attributes={k: x for k, x in root.attrib.items() if k != "fmiVersion"},
                cosimulation=dict(root.find("CoSimulation").attrib),
                experiment=(experiment.get("startTime"), experiment.get("stopTime"),
                            experiment.get("stepSize")),
                log_categories=root.find("LogCategories"))


def python_fmi2_description(root, interface) -> ElementTree.Element:
    """The Python FMU's model description: pythonfmu's header (the guid, the capabilities,
    the log categories) around the variables printed from the table, whose value
    references are pythonfmu's (the order in which the binding registered them)."""
    names = [v.get("name") for v in root.find("ModelVariables")]
    if names != [v.name for v in interface.variables]:
        raise RuntimeError("pythonfmu registered the variables in another order than the "
                           "interface table")
    return fmi2_description(interface, **_header(root))


def fmi3_description(interface, *, attributes: dict, cosimulation: dict, experiment,
                     log_categories) -> ElementTree.Element:
    """The FMI 3.0 model description of ``interface``, its variables those of
    :func:`~.fmi3_layout.variables` (value reference = place in that list): ``attributes``
    of the root (instantiationToken, modelName, generationTool...), ``cosimulation`` the
    CoSimulation element's (the capabilities, modelIdentifier), ``experiment`` (start,
    stop, step), ``log_categories`` an element to copy."""
    found = fmi3_variables(interface)
    root = ElementTree.Element("fmiModelDescription", {"fmiVersion": "3.0", **attributes})
    ElementTree.SubElement(root, "CoSimulation", cosimulation)
    _unit_definitions(root, found)
    root.append(log_categories)
    _default_experiment(root, experiment)
    model_variables = ElementTree.SubElement(root, "ModelVariables")
    outputs = []
    for vr, v in enumerate(found):
        element = ElementTree.SubElement(model_variables, FMI3_TYPES[v.kind], {
            "name": v.name, "valueReference": str(vr), "description": v.description,
            "causality": v.causality, "variability": _variability(v)})
        if v.start is not None and v.kind is str:
            ElementTree.SubElement(element, "Start", value=str(v.start))
        elif v.start is not None:
            element.set("start", " ".join(_text(v.kind, x) for x in v.start) if v.array
                        else _text(v.kind, v.start))
        if v.kind is float and v.unit:
            element.set("unit", v.unit)
        if v.kind in (float, int):
            _set_range(element, v, v.kind)
        if v.array:
            ElementTree.SubElement(element, "Dimension", start=str(len(v.rows)))
        if v.causality == OUTPUT:
            outputs.append(vr)
    structure = ElementTree.SubElement(root, "ModelStructure")
    for tag in ("Output", "InitialUnknown"):
        for vr in outputs:
            ElementTree.SubElement(structure, tag, valueReference=str(vr))
    annotate(root, interface.effects, interface.violations, interface.choices())
    return root


def python_fmi3_description(root, interface) -> ElementTree.Element:
    """The Python FMI 3.0 FMU's model description: pythonfmu3's header (the instantiation
    token, the model identifier, the capabilities, needsExecutionTool, the log categories)
    around the variables printed from the table, whose value references are pythonfmu3's
    (the order in which the binding registered them, :mod:`.fmi3`)."""
    registered = [(v.get("name"), v.get("valueReference")) for v in root.find("ModelVariables")]
    if registered != [(v.name, str(vr)) for vr, v in enumerate(fmi3_variables(interface))]:
        raise RuntimeError("pythonfmu3 registered the variables in another order than the "
                           "FMI 3.0 layout of the interface table")
    return fmi3_description(interface, **_header(root))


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
