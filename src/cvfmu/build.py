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

from .annotation import annotate
from .slave import Fmi2Binding, MechanismSlave, PartnerSlave

PACKAGE_DIR = Path(__file__).resolve().parent
CAPABILITIES = dict(canHandleVariableCommunicationStepSize=True, canGetAndSetFMUstate=True,
                    canSerializeFMUstate=True)
CAPABILITIES3 = dict(canHandleVariableCommunicationStepSize=True, canGetAndSetFMUState=True,
                     canSerializeFMUState=True)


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


def clean_package(folder) -> Path:
    """A copy of the cvfmu package in ``folder``: no caches or stray files in the FMU."""
    package = Path(folder) / "cvfmu"
    shutil.copytree(PACKAGE_DIR, package, ignore=shutil.ignore_patterns("__pycache__"))
    return package


def build_fmu(script: Path, dest: Path, extra_files=()) -> Path:
    """Build one FMU from ``script`` into the folder ``dest``; returns the FMU's path.
    ``extra_files`` go into resources/ beside the script and the package."""
    script, dest = Path(script).resolve(), Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    probe = slave_class(script)(instance_name="probe")
    with tempfile.TemporaryDirectory(prefix="cvfmu_build_") as tmp:
        fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=[clean_package(tmp),
                                                                          *extra_files],
                                        **CAPABILITIES))
    core = probe.core
    complete_model_description(fmu, core.units, core.effects, core.violations)
    return fmu


FMI3_ENTRY = '''"""FMI 3.0 entry script written by cvfmu from {script}."""
from pythonfmu3 import DefaultExperiment, Fmi3Slave

from cvfmu.slave3 import {base}


# pythonfmu3's builder finds the slave class by the name Fmi3Slave among its bases
class {name}({base}, Fmi3Slave):
    {kind} = {target!r}
    default_experiment = DefaultExperiment(start_time={start!r}, stop_time={stop!r},
                                           step_size={step!r})
'''


def build_fmu3(script: Path, dest: Path) -> Path:
    """Build the FMI 3.0 FMU of an FMI 2.0 entry script: the same FMU logic behind
    pythonfmu3, from an entry script written for it (same class name and experiment)."""
    from pythonfmu3 import FmuBuilder as Fmu3Builder

    script, dest = Path(script).resolve(), Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    cls = slave_class(script)
    kind, base = (("mechanism", "MechanismSlave3") if issubclass(cls, MechanismSlave)
                  else ("partner", "PartnerSlave3"))
    exp = cls.default_experiment
    with tempfile.TemporaryDirectory(prefix="cvfmu_build3_") as tmp:
        # a module name of its own: the FMI 2.0 and 3.0 FMUs can then load in one process
        entry = Path(tmp) / f"{script.stem}_fmi3.py"
        entry.write_text(FMI3_ENTRY.format(script=script.name, base=base, name=cls.__name__,
                                           kind=kind, target=getattr(cls, kind),
                                           start=exp.start_time, stop=exp.stop_time,
                                           step=exp.step_size))
        return Path(Fmu3Builder.build_FMU(entry, dest=dest, project_files=[clean_package(tmp)],
                                          **CAPABILITIES3))


MODEL_ENTRY = '''"""FMU entry script written by cvfmu for the symbolic model {name} ({origin})."""
from pathlib import Path

from pythonfmu.default_experiment import DefaultExperiment

from cvfmu.mechanisms.generated import load_generated
from cvfmu.slave import MechanismSlave


class {name}(MechanismSlave):
    # the generated code travels beside this script in the FMU's resources/
    mechanism = load_generated(Path(__file__).with_name({module!r}))
    default_experiment = DefaultExperiment(start_time={start!r}, stop_time={stop!r},
                                           step_size={step!r})
'''


MODEL_ENTRY3 = '''"""FMI 3.0 entry script written by cvfmu for the symbolic model {name} ({origin})."""
from pathlib import Path

from pythonfmu3 import DefaultExperiment, Fmi3Slave

from cvfmu.mechanisms.generated import load_generated
from cvfmu.slave3 import MechanismSlave3


# pythonfmu3's builder finds the slave class by the name Fmi3Slave among its bases
class {name}(MechanismSlave3, Fmi3Slave):
    # the generated code travels beside this script in the FMU's resources/
    mechanism = load_generated(Path(__file__).with_name({module!r}))
    default_experiment = DefaultExperiment(start_time={start!r}, stop_time={stop!r},
                                           step_size={step!r})
'''


def build_model_fmu(model, dest: Path, fmi_version: int = 2) -> Path:
    """Build ``<ModelName>.fmu`` (FMI 2.0, or 3.0 with ``fmi_version=3``) into ``dest`` from a
    symbolic model or a model file.

    The model is derived and generated (or taken from the cache), checked at its start,
    and packed as the generated module plus a written entry script: no sympy in the FMU.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"--fmi must be 2 or 3, got {fmi_version!r}")
    from .symbolic import compile_model, load_model_file

    origin = str(model) if not hasattr(model, "derive") else "a Model object"
    if not hasattr(model, "derive"):
        model = load_model_file(model)
    cls, generated = compile_model(model)
    start, stop, step = model.default_experiment
    del cls
    with tempfile.TemporaryDirectory(prefix="cvfmu_model_") as tmp:
        # a module name of its own for FMI 3.0: both builds can load in one process
        script = Path(tmp) / (f"{model.name}.py" if fmi_version == 2 else
                              f"{model.name}_fmi3.py")
        module = Path(tmp) / generated.name
        shutil.copyfile(generated, module)
        entry = MODEL_ENTRY if fmi_version == 2 else MODEL_ENTRY3
        script.write_text(entry.format(name=model.name, origin=origin, module=generated.name,
                                       start=start, stop=stop, step=step))
        if fmi_version == 2:
            return build_fmu(script, Path(dest), extra_files=[module])
        from pythonfmu3 import FmuBuilder as Fmu3Builder

        dest = Path(dest).resolve()
        dest.mkdir(parents=True, exist_ok=True)
        return Path(Fmu3Builder.build_FMU(script, dest=dest,
                                          project_files=[clean_package(tmp), module],
                                          **CAPABILITIES3))


def build_all(source: Path = Path("fmus"), dest: Path | None = None,
              fmi_version: int = 2) -> list[Path]:
    """Build every entry script ``source/*.py`` into ``dest``: FMI 2.0 FMUs by default
    into ``source``, FMI 3.0 ones (``fmi_version=3``) into ``source/fmi3``."""
    if fmi_version not in (2, 3):
        raise ValueError(f"--fmi must be 2 or 3, got {fmi_version!r}")
    scripts = sorted(Path(source).glob("*.py"))
    if not scripts:
        raise FileNotFoundError(f"no FMU entry scripts (*.py) in {source}")
    builder = build_fmu if fmi_version == 2 else build_fmu3
    dest = Path(dest) if dest else (Path(source) if fmi_version == 2 else Path(source) / "fmi3")
    sys.path.insert(0, str(Path(source).resolve()))
    try:
        return [builder(s, dest) for s in scripts]
    finally:
        sys.path.pop(0)


def complete_model_description(fmu: Path, units: dict[str, str], effects_of=None,
                               violations=()) -> None:
    """Add UnitDefinitions, unit attributes, InitialUnknowns and the cvfmu annotation
    (:mod:`cvfmu.annotation`) to the FMU's XML."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info) for info in archive.infolist()}
    root = ElementTree.fromstring(entries["modelDescription.xml"])
    used = sorted({u for u in units.values() if u})
    definitions = ElementTree.Element("UnitDefinitions")
    for unit in used:
        ElementTree.SubElement(definitions, "Unit", name=unit)
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)
    annotate(root, effects_of or {}, violations)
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
