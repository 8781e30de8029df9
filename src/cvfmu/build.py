"""Build the FMUs: pythonfmu packs each entry script with the cvfmu package in resources/,
then the model description is completed with what pythonfmu leaves out (units and
InitialUnknowns), so that ``fmpy validate`` finds no problems.
"""
from __future__ import annotations

import importlib.util
import inspect
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from pythonfmu import FmuBuilder

from .slave import Fmi2Binding, MechanismSlave, PartnerSlave

PACKAGE_DIR = Path(__file__).resolve().parent
CAPABILITIES = dict(canHandleVariableCommunicationStepSize=True, canGetAndSetFMUstate=True,
                    canSerializeFMUstate=True)


def slave_class(script: Path) -> type:
    """The slave class (a mechanism or a partner) defined in an entry script."""
    spec = importlib.util.spec_from_file_location(f"_cvfmu_entry_{script.stem}", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    found = [obj for obj in vars(module).values() if inspect.isclass(obj)
             and issubclass(obj, Fmi2Binding)
             and obj not in (Fmi2Binding, MechanismSlave, PartnerSlave)]
    if len(found) != 1:
        raise ValueError(f"{script}: expected one MechanismSlave or PartnerSlave subclass, found "
                         f"{[c.__name__ for c in found]}")
    return found[0]


def build_fmu(script: Path, dest: Path) -> Path:
    """Build one FMU from ``script`` into the folder ``dest``; returns the FMU's path."""
    script, dest = Path(script).resolve(), Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    units = slave_class(script)(instance_name="probe").units
    with tempfile.TemporaryDirectory(prefix="cvfmu_build_") as tmp:
        # a clean copy of the package: no caches or stray files in the FMU
        package = Path(tmp) / "cvfmu"
        shutil.copytree(PACKAGE_DIR, package, ignore=shutil.ignore_patterns("__pycache__"))
        fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=[package],
                                        **CAPABILITIES))
    complete_model_description(fmu, units)
    return fmu


def build_all(source: Path = Path("fmus"), dest: Path | None = None) -> list[Path]:
    """Build every entry script ``source/*.py`` into ``dest`` (default: ``source``)."""
    scripts = sorted(Path(source).glob("*.py"))
    if not scripts:
        raise FileNotFoundError(f"no FMU entry scripts (*.py) in {source}")
    sys.path.insert(0, str(Path(source).resolve()))
    try:
        return [build_fmu(s, dest or source) for s in scripts]
    finally:
        sys.path.pop(0)


def complete_model_description(fmu: Path, units: dict[str, str]) -> None:
    """Add UnitDefinitions, unit attributes and InitialUnknowns to the FMU's XML."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    root = ElementTree.fromstring(entries["modelDescription.xml"])
    used = sorted({u for u in units.values() if u})
    definitions = ElementTree.Element("UnitDefinitions")
    for unit in used:
        ElementTree.SubElement(definitions, "Unit", name=unit)
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)
    outputs = []
    for index, variable in enumerate(root.find("ModelVariables"), start=1):
        real = variable.find("Real")
        unit = units.get(variable.get("name"), "")
        if real is not None and unit:
            real.set("unit", unit)
        if variable.get("causality") == "output":
            outputs.append(index)
    structure = root.find("ModelStructure")
    initial = ElementTree.SubElement(structure, "InitialUnknowns")
    for index in outputs:
        ElementTree.SubElement(initial, "Unknown", index=str(index))
    ElementTree.indent(root)
    entries["modelDescription.xml"] = ElementTree.tostring(root, encoding="utf-8",
                                                           xml_declaration=True)
    tmp = fmu.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    tmp.replace(fmu)
