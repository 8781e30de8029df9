"""Build the FMUs: the built-in ones (:data:`BUILT_IN`) and those of symbolic model files.

Each FMU is sealed: it carries its own copy of cvfmu under a package name unique to that
copy's contents and to the FMU (``cvfmu_<digest>``) and an entry script written for it under
a module name unique to the script, so FMUs never share code in one host process, whatever
it loaded before. pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) packs them; the model
description is then rewritten by cvfmu's one writer (:mod:`cvfmu.fmi.description`) around
the exporter's header, with what the exporter leaves out (units, ranges, InitialUnknowns,
the cvfmu annotation), so that ``fmpy validate`` finds no problems. Last,
``documentation/index.html`` is written from the final model description
(:mod:`cvfmu.fmi.documentation`).
"""
from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

from pythonfmu import FmuBuilder

from ..errors import CvfmuError
from ..mechanisms import mechanism_class
from ..partners import partner_class
from . import description, interface
from .documentation import add_documentation

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # the cvfmu package, copied into each FMU
NOT_PACKED = ("native",)  # the native FMUs' builder and C runtime: no Python FMU runs them
CAPABILITIES = dict(canHandleVariableCommunicationStepSize=True, canGetAndSetFMUstate=True,
                    canSerializeFMUstate=True)
CAPABILITIES3 = dict(canHandleVariableCommunicationStepSize=True, canGetAndSetFMUState=True,
                     canSerializeFMUState=True)

#: the built-in FMUs: name -> (kind, registry name, default experiment (start, stop, step))
BUILT_IN = {
    "FourBar": ("mechanism", "fourbar", (0.0, 100.0, 0.1)),
    "Tricycle": ("mechanism", "tricycle", (0.0, 120.0, 1.0)),
    "Beam": ("mechanism", "beam", (0.0, 0.2, 0.001)),
    "SpeedController": ("partner", "speed_controller", (0.0, 10.0, 0.01)),
    "PathDriver": ("partner", "path_driver", (0.0, 10.0, 0.01)),
}

ENTRY = '''"""FMU entry script written by cvfmu."""
# {what}
{imports}

from {package}.{binding} import {base}


class {name}({bases}):
    {kind} = {target}
    default_experiment = DefaultExperiment(start_time={start!r}, stop_time={stop!r},
                                           step_size={step!r})
'''
BINDINGS = {  # FMI version -> (imports, binding module, base class by kind, extra bases)
    2: ("from pythonfmu.default_experiment import DefaultExperiment", "fmi.fmi2",
        {"mechanism": "MechanismSlave", "partner": "PartnerSlave"}, ""),
    # pythonfmu3's builder finds the slave class by the name Fmi3Slave among its bases
    3: ("from pythonfmu3 import DefaultExperiment, Fmi3Slave", "fmi.fmi3",
        {"mechanism": "MechanismSlave3", "partner": "PartnerSlave3"}, ", Fmi3Slave"),
}
GENERATED_TARGET = "load_generated(Path(__file__).with_name({module!r}))"  # beside the script
GENERATED_IMPORTS = ("from pathlib import Path\n\n"
                     "from {package}.symbolic.generated import load_generated\n")


def package_digest(fmi_version: int, fmu_name: str) -> str:
    """A digest of the cvfmu package's files, the FMI version and the FMU it is packed for.

    The FMU's name is part of it so that no two kinds of FMU share a package in a process:
    a package is imported from the folder of the first FMU that loads it, which the host may
    delete, and a module that FMU never needed could then not be imported for another.
    """
    digest = hashlib.sha256(f"fmi{fmi_version}:{fmu_name}".encode())
    for path in sorted(PACKAGE_DIR.rglob("*")):
        if path.is_file() and not {"__pycache__", *NOT_PACKED} & set(path.parts):
            digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def clean_package(folder, name: str) -> Path:
    """A copy of the cvfmu package named ``name`` in ``folder``: no caches or stray files.
    cvfmu imports itself relatively throughout, so the copy runs under any name."""
    package = Path(folder) / name
    shutil.copytree(PACKAGE_DIR, package, ignore=shutil.ignore_patterns("__pycache__",
                                                                       *NOT_PACKED))
    return package


def require_exporter_binaries(builder, exporter: str) -> None:
    """Refuse to build from a copy of the exporter without its binaries.

    pythonfmu (pythonfmu3) copies the binaries beside its own module into every FMU it builds.
    A Python FMU run in this process puts its copy of the exporter, which carries no binaries,
    first on sys.path: an FMU built from that copy would load in no host.
    """
    home = Path(sys.modules[builder.__module__].__file__).parent
    if not any((home / "resources" / "binaries").rglob("*export*")):
        raise CvfmuError(
            f"cannot build an FMU in this process: {exporter} was imported from {home}, a copy "
            f"without its binaries (a Python FMU that ran in this process carries it); build "
            f"in a fresh process (cvfmu build)")


def build_unit(name: str, kind: str, target, experiment, dest: Path, fmi_version: int = 2,
               what: str = "", generated: Path | None = None,
               model_file: str | None = None) -> Path:
    """Build one sealed FMU ``dest/<name>.fmu`` for a mechanism or partner (``kind``).

    ``target`` is a registry name, or with ``generated`` the mechanism class of that generated
    module, which the FMU then carries beside its entry script; ``model_file`` names the
    symbolic model's file in the FMU's documentation.
    """
    if fmi_version not in BINDINGS:
        raise ValueError(f"--fmi must be 2 or 3, got {fmi_version!r}")
    imports, binding, bases, extra_bases = BINDINGS[fmi_version]
    package = f"cvfmu_{package_digest(fmi_version, name)}"
    if generated is not None:
        imports += "\n" + GENERATED_IMPORTS.format(package=package)
    start, stop, step = experiment
    text = ENTRY.format(
        what=what or f"the {kind} {target!r}", imports=imports, package=package,
        binding=binding, base=bases[kind], name=name, bases=bases[kind] + extra_bases,
        kind=kind, start=start, stop=stop, step=step,
        target=(GENERATED_TARGET.format(module=generated.name) if generated is not None
                else repr(target)))
    entry_module = f"{name}_{hashlib.sha256(text.encode()).hexdigest()[:12]}"
    dest = Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    table = (interface.of_mechanism(mechanism_class(target)) if kind == "mechanism"
             else interface.of_partner(partner_class(target)))
    with tempfile.TemporaryDirectory(prefix="cvfmu_build_") as tmp:
        script = Path(tmp) / f"{entry_module}.py"
        script.write_text(text)
        files = [clean_package(tmp, package)]
        if generated is not None:
            files.append(Path(shutil.copyfile(generated, Path(tmp) / generated.name)))
        if fmi_version == 2:
            require_exporter_binaries(FmuBuilder, "pythonfmu")
            fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=files,
                                            **CAPABILITIES))
            description.rewrite(fmu, lambda root: description.python_fmi2_description(
                root, table))
        else:
            from ..extras import require

            Fmu3Builder = require("pythonfmu3", "fmi3", "cvfmu build --fmi 3").FmuBuilder
            require_exporter_binaries(Fmu3Builder, "pythonfmu3")
            fmu = Path(Fmu3Builder.build_FMU(script, dest=dest, project_files=files,
                                             **CAPABILITIES3))
            description.rewrite(fmu, lambda root: description.python_fmi3_description(
                root, table))
    add_licences(fmu, "pythonfmu" if fmi_version == 2 else "pythonfmu3")
    add_documentation(fmu, model_file=model_file)
    return fmu


def add_licences(fmu: Path, exporter: str) -> None:
    """documentation/licenses/: cvfmu's licence and that of the exporter the FMU carries."""
    from importlib.metadata import distribution

    found = [f for f in distribution(exporter).files or [] if "LICENSE" in f.name.upper()]
    exporter_text = found[0].read_text() if found else (f"{exporter} is distributed under "
                                                        f"the MIT License.\n")
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("documentation/licenses/cvfmu.txt",
                         (PACKAGE_DIR / "LICENSE").read_text())
        archive.writestr(f"documentation/licenses/{exporter}.txt", exporter_text)


def build_model_fmu(model, dest: Path, fmi_version: int = 2) -> Path:
    """Build ``<ModelName>.fmu`` (FMI 2.0, or 3.0 with ``fmi_version=3``) into ``dest`` from a
    symbolic model or a model file.

    The model is derived and generated (or taken from the cache), checked at its start,
    and packed as the generated module plus a written entry script: no sympy in the FMU.
    """
    from ..symbolic import compile_model, load_model_file

    model_file = None if hasattr(model, "derive") else Path(model).name
    if model_file is not None:
        model = load_model_file(model)
    cls, generated = compile_model(model)
    return build_unit(model.name, "mechanism", cls, model.default_experiment, dest,
                      fmi_version, what=f"the symbolic model {model.name} "
                                        f"({model_file or 'a Model object'!r})",
                      generated=generated, model_file=model_file)


def build_all(dest: Path | None = None, fmi_version: int = 2) -> list[Path]:
    """Build the built-in FMUs (:data:`BUILT_IN`) into ``dest``: by default ``fmus/`` for
    FMI 2.0 and ``fmus/fmi3/`` for FMI 3.0, below the current folder."""
    dest = Path(dest) if dest else (Path("fmus") if fmi_version == 2 else Path("fmus/fmi3"))
    return [build_unit(name, kind, target, experiment, dest, fmi_version)
            for name, (kind, target, experiment) in BUILT_IN.items()]
