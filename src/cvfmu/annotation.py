"""What a cvfmu FMU says about itself beyond FMI: its effects and violation measures.

Written at build time into the model description as a vendor annotation,

    <VendorAnnotations><Tool name="cvfmu"><Mechanism>
      <Effect name="gravity" parameter="gravity"/> ...
      <Violation name="V2" number="2"/> ...
    </Mechanism></Tool></VendorAnnotations>

(FMI 2.0 lets a Tool hold one element of its own, hence the one Mechanism element)

and read back by the scenario runner, so a scene finds an FMU's effects and the plots its
violation measures by declared keys, not by reading descriptions or matching names.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

TOOL = "cvfmu"


def annotate(root: ElementTree.Element, effects: dict[str, str], violations) -> None:
    """Add the cvfmu annotation to a model description's root (before ModelVariables)."""
    annotations = ElementTree.Element("VendorAnnotations")
    tool = ElementTree.SubElement(ElementTree.SubElement(annotations, "Tool", name=TOOL),
                                  "Mechanism")
    for effect, parameter in effects.items():
        ElementTree.SubElement(tool, "Effect", name=effect, parameter=parameter)
    for v in violations:
        ElementTree.SubElement(tool, "Violation", name=v.name, number=str(v.number))
    root.insert(list(root).index(root.find("ModelVariables")), annotations)


def read(fmu: Path | str) -> dict:
    """{"cvfmu": built by cvfmu, "effects": {effect: parameter}, "violations": [names]} of
    an FMU (empty for an FMU that cvfmu did not build)."""
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    found = {"cvfmu": False, "effects": {}, "violations": []}
    for tool in root.iterfind("VendorAnnotations/Tool"):
        if tool.get("name") != TOOL:
            continue
        found["cvfmu"] = True
        found["effects"].update({e.get("name"): e.get("parameter")
                                 for e in tool.iterfind("Mechanism/Effect")})
        found["violations"] += [v.get("name") for v in tool.iterfind("Mechanism/Violation")]
    return found
