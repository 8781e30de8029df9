"""What a cvfmu FMU says about itself beyond FMI: its effects, violation measures and the
choices of its string options.

Written at build time into the model description as a vendor annotation::

    <VendorAnnotations><Tool name="cvfmu"><Mechanism>
      <Effect name="gravity" parameter="gravity"/> ...
      <Violation name="V2" number="2"/> ...
      <Choices variable="method"><Choice value="none"/> ...</Choices> ...
    </Mechanism></Tool></VendorAnnotations>

(FMI 2.0 lets a Tool hold one element of its own, hence the one Mechanism element; an FMI
3.0 model description holds the same Mechanism element in ``<Annotations><Annotation
type="cvfmu">`` at its end)

and read back by the scenario runner, the studies and the documentation page, so a scene
finds an FMU's effects, a study its methods and integrators and the plots its violation
measures by declared keys, not by reading descriptions or matching names. (FMI 2.0 has no
Enumeration a host sets by name, so the string options stay strings; their choices are data
here.)
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

TOOL = "cvfmu"


def annotate(root: ElementTree.Element, effects: dict[str, str], violations,
             choices: dict[str, tuple] | None = None) -> None:
    """Add the cvfmu annotation to a model description's root: FMI 2.0 before
    ModelVariables, FMI 3.0 at the end."""
    fmi3 = root.get("fmiVersion", "").startswith("3")
    annotations = ElementTree.Element("Annotations" if fmi3 else "VendorAnnotations")
    holder = ElementTree.SubElement(annotations, *(("Annotation", {"type": TOOL}) if fmi3
                                                   else ("Tool", {"name": TOOL})))
    mechanism = ElementTree.SubElement(holder, "Mechanism")
    for effect, parameter in effects.items():
        ElementTree.SubElement(mechanism, "Effect", name=effect, parameter=parameter)
    for v in violations:
        ElementTree.SubElement(mechanism, "Violation", name=v.name, number=str(v.number))
    for variable, values in (choices or {}).items():
        holder_of = ElementTree.SubElement(mechanism, "Choices", variable=variable)
        for value in values:
            ElementTree.SubElement(holder_of, "Choice", value=value)
    if fmi3:
        root.append(annotations)
    else:
        root.insert(list(root).index(root.find("ModelVariables")), annotations)


def read(fmu: Path | str) -> dict:
    """:func:`read_root` of an FMU's model description."""
    with zipfile.ZipFile(fmu) as archive:
        return read_root(ElementTree.fromstring(archive.read("modelDescription.xml")))


def read_root(root: ElementTree.Element) -> dict:
    """{"cvfmu": built by cvfmu, "effects": {effect: parameter}, "violations": [names],
    "numbers": {violation: its constraint number}, "choices": {variable: [values]}} of a
    model description's root (empty for an FMU that cvfmu did not build)."""
    found = {"cvfmu": False, "effects": {}, "violations": [], "numbers": {}, "choices": {}}
    holders = [t for t in root.iterfind("VendorAnnotations/Tool") if t.get("name") == TOOL]
    holders += [a for a in root.iterfind("Annotations/Annotation") if a.get("type") == TOOL]
    for tool in holders:
        found["cvfmu"] = True
        found["effects"].update({e.get("name"): e.get("parameter")
                                 for e in tool.iterfind("Mechanism/Effect")})
        for v in tool.iterfind("Mechanism/Violation"):
            found["violations"].append(v.get("name"))
            found["numbers"][v.get("name")] = v.get("number")
        for c in tool.iterfind("Mechanism/Choices"):
            found["choices"][c.get("variable")] = [x.get("value") for x in c.iterfind("Choice")]
    return found
