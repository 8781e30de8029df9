"""The FMI 3.0 side of a native FMU: its model description, build description and the C
table that maps its value references onto the rows of the variable table
(runtime/cvfmu_fmi3.h).

The variables are those of the Python FMI 3.0 build of the same model, from the same
derivation (:func:`cvfmu.fmi.fmi3_layout.variables`): the independent variable ``time``, the
interface table's variables with the start values of each group as one array (``q_0``,
``u_0``), then the arrays ``q`` and ``u`` of the coordinates and speeds.
"""
from __future__ import annotations

import datetime
from xml.etree import ElementTree

from ..fmi.annotation import annotate
from ..fmi.fmi3_layout import variables
from ..fmi.interface import BASE_UNITS, OUTPUT, PARAMETER

TYPES = {float: "Float64", int: "Int32", bool: "Boolean", str: "String"}
LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi3Warning status."),
                  ("logStatusDiscard", "Log messages with fmi3Discard status."),
                  ("logStatusError", "Log messages with fmi3Error status."),
                  ("logStatusFatal", "Log messages with fmi3Fatal status."),
                  ("logAll", "Log all messages."))
TABLE_SOURCE = "fmi3_table.c"


def _text(kind, value) -> str:
    if kind is bool:
        return "true" if value else "false"
    if kind is float:
        return repr(float(value))
    return str(value)


def description(model, table, token: str):
    """The FMI 3.0 model description of a native FMU."""
    found = variables(table)
    root = ElementTree.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model.name, "instantiationToken": token,
        "description": table.description, "generationTool": "cvfmu (native)",
        "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(
            timespec="seconds"),
        "variableNamingConvention": "structured", "author": "cvfmu",
        "license": "BSD-3-Clause"})
    ElementTree.SubElement(root, "CoSimulation", {
        "modelIdentifier": model.name, "canHandleVariableCommunicationStepSize": "true",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true", "hasEventMode": "false",
        "providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep": "false"})
    units = ElementTree.SubElement(root, "UnitDefinitions")
    for unit in sorted({v.unit for v in found if v.unit and v.kind is float}):
        element = ElementTree.SubElement(units, "Unit", name=unit)
        if unit in BASE_UNITS:
            ElementTree.SubElement(element, "BaseUnit",
                                   {k: str(x) for k, x in BASE_UNITS[unit].items()})
    categories = ElementTree.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ElementTree.SubElement(categories, "Category", name=name, description=text)
    start, stop, step = model.default_experiment
    ElementTree.SubElement(root, "DefaultExperiment", startTime=repr(float(start)),
                           stopTime=repr(float(stop)), stepSize=repr(float(step)))
    model_variables = ElementTree.SubElement(root, "ModelVariables")
    outputs = []
    for vr, v in enumerate(found):
        variability = ("fixed" if v.causality == PARAMETER
                       else "continuous" if v.kind is float else "discrete")
        element = ElementTree.SubElement(model_variables, TYPES[v.kind], {
            "name": v.name, "valueReference": str(vr), "description": v.description,
            "causality": v.causality, "variability": variability})
        if v.start is not None and v.kind is str:
            ElementTree.SubElement(element, "Start", value=str(v.start))
        elif v.start is not None:
            element.set("start", " ".join(_text(v.kind, x) for x in v.start) if v.array
                        else _text(v.kind, v.start))
        if v.kind is float and v.unit:
            element.set("unit", v.unit)
        for attribute, value in (("min", v.minimum), ("max", v.maximum)):
            if value is not None and v.kind in (float, int):
                element.set(attribute, repr(v.kind(value)))
        if v.array:
            ElementTree.SubElement(element, "Dimension", start=str(len(v.rows)))
        if v.causality == OUTPUT:
            outputs.append(vr)
    structure = ElementTree.SubElement(root, "ModelStructure")
    for tag in ("Output", "InitialUnknown"):
        for vr in outputs:
            ElementTree.SubElement(structure, tag, valueReference=str(vr))
    annotate(root, table.effects, table.violations, table.choices())
    return root


def build_description(model_identifier: str, sources, definitions=None) -> ElementTree.Element:
    """``sources/buildDescription.xml``: how an importer compiles the source FMU, with the
    preprocessor ``definitions`` the shipped binaries were compiled with."""
    root = ElementTree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ElementTree.SubElement(root, "BuildConfiguration",
                                           modelIdentifier=model_identifier)
    files = ElementTree.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        ElementTree.SubElement(files, "SourceFile", name=name)
    for name, value in (definitions or {}).items():
        ElementTree.SubElement(files, "PreprocessorDefinition", name=name, value=str(value))
    return root


def c_table(table, c_types: dict) -> str:
    """``fmi3_table.c``: the FMI 3.0 variables as rows of the variable table (fmu_table.c);
    ``c_types`` the C type of each Python kind (:data:`cvfmu.native.build.TYPES`)."""
    found = variables(table)
    rows, entries = [], []
    for v in found:
        entries.append(f'    {{"{v.name}", {c_types[v.kind]}, {int(not v.rows)}, {len(rows)}, '
                       f'{len(v.rows)}}},')
        rows.extend(v.rows)
    return "\n".join([
        "/* Generated by cvfmu: the native FMU's FMI 3.0 variables (value reference = row). */",
        '#include "cvfmu_fmu.h"', '#include "cvfmu_fmi3.h"', "",
        "static const cvfmu_fmi3_variable variables[] = {", *entries, "};",
        f"static const int rows[] = {{{', '.join(map(str, rows or [0]))}}};", "",
        f"const cvfmu_fmi3_table CVFMU_FMI3 = {{{len(found)}, variables, rows}};", ""])

