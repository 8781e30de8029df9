"""What a cvfmu FMU says about itself beyond FMI: its effects and violation measures.

Written at build time into the model description as a vendor annotation::

    <VendorAnnotations><Tool name="cvfmu"><Mechanism>
      <Effect name="gravity" parameter="gravity"/> ...
      <Violation name="V2" number="2"/> ...
    </Mechanism></Tool></VendorAnnotations>

(FMI 2.0 lets a Tool hold one element of its own, hence the one Mechanism element; an FMI
3.0 model description holds the same Mechanism element in ``<Annotations><Annotation
type="cvfmu">`` at its end)

and read back by the scenario runner, so a scene finds an FMU's effects and the plots its
violation measures by declared keys, not by reading descriptions or matching names.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

TOOL = "cvfmu"


def annotate(root: ElementTree.Element, effects: dict[str, str], violations) -> None:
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
    "numbers": {violation: its constraint number}} of a model description's root (empty for
    an FMU that cvfmu did not build)."""
    found = {"cvfmu": False, "effects": {}, "violations": [], "numbers": {}}
    holders = [t for t in root.iterfind("VendorAnnotations/Tool") if t.get("name") == TOOL]
    holders += [a for a in root.iterfind("Annotations/Annotation") if a.get("type") == TOOL]
    for tool in holders:
        found["cvfmu"] = True
        found["effects"].update({e.get("name"): e.get("parameter")
                                 for e in tool.iterfind("Mechanism/Effect")})
        for v in tool.iterfind("Mechanism/Violation"):
            found["violations"].append(v.get("name"))
            found["numbers"][v.get("name")] = v.get("number")
    return found
