"""An FMU's ``documentation/index.html``, written from its final model description.

FMI 2.0 and 3.0 both name ``documentation/index.html`` the entry point of an FMU's
documentation. Every cvfmu build (Python FMI 2.0 and 3.0, symbolic models, native) writes
it with :func:`add_documentation` once the model description is final, so the page says
what the FMU declares, no more: name, description, FMI version and tool, the default
experiment, every variable with its start value, unit and range, grouped by causality, the
choices of ``method`` and ``integrator``, the method and the violation measures and effects
of the cvfmu annotation, and where the FMU's source is. One plain HTML5 file, with no
external assets; every text is escaped.
"""
from __future__ import annotations

import os
import zipfile
from html import escape
from pathlib import Path
from xml.etree import ElementTree

from ..version import __version__
from .annotation import read_root

ENTRY = "documentation/index.html"
COLUMNS = ("name", "causality", "variability", "type", "start", "unit", "min", "max",
           "description")
#: causality -> heading, in the order the page lists them
CAUSALITIES = {"parameter": "Parameters", "calculatedParameter": "Calculated parameters",
               "structuralParameter": "Structural parameters", "input": "Inputs",
               "output": "Outputs", "independent": "Independent variable",
               "local": "Local variables"}
FMI2_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
#: the method in the project's words (README, first section)
METHOD = (
    "This FMU implements the constraint-violation suppression method of <i>New Method for "
    "Constraints Violation Suppression</i>: after every accepted integration step the "
    "violated &ldquo;old&rdquo; constraints are removed and the exact &ldquo;new&rdquo; ones "
    "imposed impulsively, so the generalized speeds jump back onto the constraint manifold "
    "in the kinetic-energy metric,")
FORMULA = "u+ = u - M^-1 G^T (G M^-1 G^T)^+ (G u - g)"
FORMULA_NOTE = ("(Eqs. 23-24 in G form; Eq. 30 when G = [-C I]). Each communication step "
                "integrates with the chosen integrator's own adaptive steps and re-imposes "
                "the constraints after every internal step (method reimpose); the other "
                "methods are there to compare with.")
VIOLATIONS_NOTE = ("V_k measures how far the speeds are off the constraint row whose dependent "
                   "speed is u_k (the paper's Eq. 13, V = G_D^-1 (G u - g)): zero on the "
                   "constraint manifold. The outputs max_abs_V and max_residual hold the "
                   "largest |V_k| and |G u - g| after any accepted step.")
EFFECTS_NOTE = ("Each effect is switched by its parameter: false (or 0 for a number that "
                "sizes the effect) leaves its forces out of the equations.")
RANGES_NOTE = ("min and max are inclusive, as FMI defines them; a parameter that must be "
               "positive has min 0 and refuses 0 itself. A value out of range is refused, "
               "with an error in the log.")
STYLE = ("body{font-family:sans-serif;max-width:75em;margin:1em auto;padding:0 1em}"
         "table{border-collapse:collapse;margin:.5em 0}"
         "th,td{border:1px solid #bbb;padding:.2em .5em;text-align:left;vertical-align:top}"
         "th{background:#eee}code,pre{background:#f6f6f6}")


def index_html(model_description, model_file: str | None = None) -> str:
    """The documentation page of the FMU whose model description is ``model_description``:
    an XML root element, or the path of a modelDescription.xml or of an FMU.
    ``model_file`` names the symbolic model file the FMU was built from, if any."""
    root = _root(model_description)
    name = root.get("modelName", "")
    variables = _variables(root)
    body = [f"<h1>{escape(name)}</h1>"]
    if root.get("description"):
        body.append(f"<p>{escape(root.get('description'))}</p>")
    body += _facts(root)
    body += _default_experiment(root)
    if any(v["name"] == "method" for v in variables):
        body += _method(root, variables)
    body += _variable_tables(variables)
    body += _units(root)
    body += _source(root, model_file)
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        f"<title>{escape(name)}: FMU documentation</title>", f"<style>{STYLE}</style>",
        "</head>", "<body>", *body, "</body>", "</html>", ""])


def add_documentation(fmu: Path, model_file: str | None = None) -> None:
    """Write ``documentation/index.html`` into ``fmu`` from the model description it holds."""
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(ENTRY, index_html(root, model_file))


def _root(model_description) -> ElementTree.Element:
    if isinstance(model_description, ElementTree.Element):
        return model_description
    path = Path(os.fspath(model_description))
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            return ElementTree.fromstring(archive.read("modelDescription.xml"))
    return ElementTree.parse(path).getroot()


def _variables(root) -> list[dict[str, str]]:
    """Each model variable as the table's columns, FMI 2.0's ScalarVariable (its attributes
    split between it and its type element) and FMI 3.0's typed element alike."""
    rows = []
    for element in root.find("ModelVariables"):
        if element.tag == "ScalarVariable":
            typed = next((c for c in element if c.tag in FMI2_TYPES), element)
            vtype, start = typed.tag, typed.get("start")
        else:
            typed, vtype = element, element.tag
            dimensions = [d.get("start") or d.get("valueReference") or "?"
                          for d in element.iterfind("Dimension")]
            if dimensions:
                vtype += "".join(f"[{d}]" for d in dimensions)
            start = element.get("start")
            if start is None and element.find("Start") is not None:  # FMI 3.0 String
                start = " ".join(s.get("value", "") for s in element.iterfind("Start"))
        if start == "" and vtype.startswith("String"):
            start = '""'
        rows.append({"name": element.get("name", ""),
                     "causality": element.get("causality", "local"),
                     "variability": element.get("variability", ""), "type": vtype,
                     "start": start or "", "unit": typed.get("unit", ""),
                     "min": typed.get("min", ""), "max": typed.get("max", ""),
                     "description": element.get("description", "")})
    return rows


def _table(header, rows, id_column: str | None = None) -> list[str]:
    lines = ["<table>", "<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in header)
             + "</tr></thead>", "<tbody>"]
    for row in rows:
        cells = "".join(f"<td>{escape(str(cell))}</td>" for cell in row)
        ident = f' id="var-{escape(row[0])}"' if id_column else ""
        lines.append(f"<tr{ident}>{cells}</tr>")
    return lines + ["</tbody>", "</table>"]


def _facts(root) -> list[str]:
    interface = next((e for e in root if e.tag in ("CoSimulation", "ModelExchange")), None)
    facts = [("FMI version", root.get("fmiVersion")),
             ("interface", None if interface is None else
              f"{interface.tag} (model identifier {interface.get('modelIdentifier')})"),
             ("generation tool", root.get("generationTool")),
             ("generated", root.get("generationDateAndTime")),
             ("author", root.get("author")), ("license", root.get("license")),
             ("guid" if root.get("guid") else "instantiation token",
              root.get("guid") or root.get("instantiationToken"))]
    rows = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in facts
                   if v)
    return ["<h2>The FMU</h2>", f"<table>{rows}</table>"]


def _default_experiment(root) -> list[str]:
    experiment = root.find("DefaultExperiment")
    lines = ["<h2>Default experiment</h2>"]
    if experiment is None or not experiment.attrib:
        return lines + ["<p>None declared.</p>"]
    names = {"startTime": "start time [s]", "stopTime": "stop time [s]",
             "stepSize": "communication step [s]", "tolerance": "tolerance"}
    rows = "".join(f"<tr><th>{escape(names.get(k, k))}</th><td>{escape(v)}</td></tr>"
                   for k, v in experiment.attrib.items())
    return lines + [f"<table>{rows}</table>"]


def _method(root, variables) -> list[str]:
    """The method, the choices of the string options and the cvfmu annotation."""
    by_name = {v["name"]: v for v in variables}
    lines = ["<h2>The method</h2>", f"<p>{METHOD}</p>", f"<pre>{escape(FORMULA)}</pre>",
             f"<p>{escape(FORMULA_NOTE)}</p>"]
    declared = read_root(root)
    for option, choices in declared["choices"].items():
        if option in by_name:
            lines += [f"<h3>Choices of <code>{escape(option)}</code></h3>",
                      f'<ul class="choices" id="choices-{escape(option)}">']
            for choice in choices:
                default = " (default)" if choice == by_name[option]["start"] else ""
                lines.append(f"<li><code>{escape(choice)}</code>{escape(default)}</li>")
            lines.append("</ul>")
    lines += ["<h3>Violation measures</h3>", f"<p>{escape(VIOLATIONS_NOTE)}</p>"]
    lines += _table(("name", "constraint number", "unit", "description"), [
        (name, declared["numbers"][name], by_name.get(name, {}).get("unit", ""),
         by_name.get(name, {}).get("description", "")) for name in declared["violations"]])
    lines += ["<h3>Effects</h3>"]
    if not declared["effects"]:
        return lines + ["<p>None: the mechanism's physics has no switchable effect.</p>"]
    lines += [f"<p>{escape(EFFECTS_NOTE)}</p>"]
    return lines + _table(("effect", "parameter", "default", "description"), [
        (effect, parameter, by_name.get(parameter, {}).get("start", ""),
         by_name.get(parameter, {}).get("description", ""))
        for effect, parameter in declared["effects"].items()])


def _variable_tables(variables) -> list[str]:
    lines = ["<h2>Variables</h2>", f"<p>{escape(RANGES_NOTE)}</p>"]
    groups = {c: [v for v in variables if v["causality"] == c] for c in CAUSALITIES}
    groups.update({c: [v for v in variables if v["causality"] == c]
                   for c in {v["causality"] for v in variables} - set(CAUSALITIES)})
    for causality, rows in groups.items():
        if rows:
            heading = CAUSALITIES.get(causality, causality)
            lines.append(f'<h3 id="{escape(causality)}">{escape(heading)} ({len(rows)})</h3>')
            lines += _table(COLUMNS, [[v[c] for c in COLUMNS] for v in rows], id_column="name")
    return lines


def _units(root) -> list[str]:
    units = list(root.iterfind("UnitDefinitions/Unit"))
    if not units:
        return []

    def base(unit):
        found = unit.find("BaseUnit")
        if found is None:
            return "not declared"
        return " ".join(k if v == "1" else f"{k}^{v}" for k, v in found.attrib.items()
                        if k not in ("factor", "offset")) or "1 (unitless)"
    return ["<h2>Units</h2>"] + _table(("unit", "SI base units"),
                                       [(u.get("name"), base(u)) for u in units])


def _source(root, model_file) -> list[str]:
    interface = next((e for e in root if e.tag in ("CoSimulation", "ModelExchange")), root)
    sources = [f.get("name") for f in interface.iterfind("SourceFiles/File")]
    sources += [f.get("name") for f in root.iterfind("BuildConfiguration/SourceFileSet/"
                                                      "SourceFile")]
    items = [f"built by cvfmu {__version__}"]
    if model_file:
        items.append(f"from the symbolic model file {model_file}")
    if sources:
        items.append("native: the model and cvfmu's runtime in C, no Python inside; the C "
                     "sources are in sources/ (" + ", ".join(sources) + "), to compile the "
                     "FMU for another platform")
    elif interface.get("needsExecutionTool") == "true":
        items.append("Python: the FMU runs in the host's Python interpreter, which needs "
                     "numpy and scipy; cvfmu's code travels in resources/")
    items.append("licences: documentation/licenses/")
    return ["<h2>Source</h2>", "<ul>", *(f"<li>{escape(i)}</li>" for i in items), "</ul>"]
