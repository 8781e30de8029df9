"""Build a native FMU: the model's equations as C, the runtime in C, no Python inside.

``cvfmu build --native MODEL.py`` writes ``<dest>/<Name>.fmu`` with the FMI 2.0
co-simulation interface in C (``runtime/cvfmu_fmi2.c``), the integrators and the imposition
(``runtime/cvfmu_sim.c``, ``runtime/cvfmu_linalg.c``) and the model's functions printed by
:mod:`.ccode`. The variables are those of the Python FMU of the same model, names, value
references, units and annotation alike (its model description is the template), so the native
FMU is a drop-in replacement. ``sources/`` and the source-file list in the model description
let fmpy (``fmpy.build.build_platform_binary``) or any FMI tool compile it elsewhere; the
linux64 binary is compiled here through fmpy's CMake project. ``documentation/index.html``
is written from the native model description, which names the native runtime's choices.
"""
from __future__ import annotations

import shutil
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from ..errors import CvfmuError
from ..fmu_core import choices_description
from ..fmu_documentation import add_documentation

RUNTIME = Path(__file__).resolve().parent / "runtime"
#: the runtime's files, every one in runtime/ (the FMI headers come from fmpy's copy of the
#: standard's)
RUNTIME_SOURCES = tuple(sorted(path.name for path in RUNTIME.glob("*.c")))
RUNTIME_HEADERS = tuple(sorted(path.name for path in RUNTIME.glob("*.h")))
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
MODEL_SOURCE = "model.c"
FMU_TABLE = "fmu_table.c"
#: what the native runtime implements (the Python FMU offers more)
NATIVE_METHODS = ("none", "reimpose", "baumgarte")
NATIVE_INTEGRATORS = ("kutta_merson", "RK45", "DOP853")


class NativeBuildError(CvfmuError):
    """A native FMU cannot be built here (no C compiler, a failed compilation)."""


def compiler() -> str | None:
    """The C compiler CMake will use, if there is one."""
    import os

    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def require_toolchain() -> None:
    missing = [tool for tool, found in (("a C compiler (cc, gcc or clang)", compiler()),
                                        ("cmake", shutil.which("cmake"))) if not found]
    if missing:
        raise NativeBuildError(f"cvfmu build --native needs {' and '.join(missing)}; "
                               f"install it or build the Python FMU (without --native)")


# -- the variable table -------------------------------------------------------------------------
def _kinds(model, layout) -> dict[str, tuple[str, int]]:
    """FMU variable name -> (C kind, index) for a symbolic model's variables."""
    kinds = {p["name"]: ("CVFMU_KIND_PARAMETER", i)
             for i, p in enumerate(layout["parameters"])}
    kinds.update({e["name"]: ("CVFMU_KIND_EFFECT", i) for i, e in enumerate(layout["effects"])})
    kinds.update(method=("CVFMU_KIND_METHOD", 0),
                 project_positions=("CVFMU_KIND_PROJECT_POSITIONS", 0),
                 integrator=("CVFMU_KIND_INTEGRATOR", 0), rtol=("CVFMU_KIND_RTOL", 0),
                 atol=("CVFMU_KIND_ATOL", 0), outputs=("CVFMU_KIND_OUTPUTS", 0),
                 consistent_start=("CVFMU_KIND_CONSISTENT_START", 0),
                 n_steps=("CVFMU_KIND_N_STEPS", 0), n_rhs=("CVFMU_KIND_N_RHS", 0),
                 max_abs_V=("CVFMU_KIND_MAX_ABS_V", 0),
                 max_residual=("CVFMU_KIND_MAX_RESIDUAL", 0),
                 projection_energy=("CVFMU_KIND_PROJECTION_ENERGY", 0),
                 n_refused=("CVFMU_KIND_N_REFUSED", 0))
    for k, v in enumerate(layout["violations"]):
        kinds[v["name"]] = ("CVFMU_KIND_V", k)
        kinds[f"alpha{v['number']}"] = ("CVFMU_KIND_ALPHA", k)
        kinds[f"beta{v['number']}"] = ("CVFMU_KIND_BETA", k)
    for i, s in enumerate(layout["coordinates"]):
        kinds[s["name"]] = ("CVFMU_KIND_Q", i)
        kinds[f"{s['name']}_0"] = ("CVFMU_KIND_Q0", i)
    for i, s in enumerate(layout["speeds"]):
        kinds[s["name"]] = ("CVFMU_KIND_U", i)
        kinds[f"{s['name']}_0"] = ("CVFMU_KIND_U0", i)
    kinds.update({s["name"]: ("CVFMU_KIND_INPUT", i) for i, s in enumerate(layout["inputs"])})
    kinds.update({o["name"]: ("CVFMU_KIND_OUTPUT", i) for i, o in enumerate(layout["outputs"])})
    return kinds


TYPES = {"Real": "CVFMU_TYPE_REAL", "Integer": "CVFMU_TYPE_INTEGER",
         "Boolean": "CVFMU_TYPE_BOOLEAN", "String": "CVFMU_TYPE_STRING"}


def _c_bound(value, open_end: str) -> str:
    """A range's end as C: the value, or ``open_end`` (-HUGE_VAL, HUGE_VAL) where there is none."""
    return open_end if value is None else repr(float(value))


def fmu_table(model, root, guid: str) -> str:
    """The C table of the FMU's variables, in the value-reference order of ``root``."""
    layout = model.layout()
    kinds = _kinds(model, layout)
    bounds = {p["name"]: p for p in layout["parameters"]}
    bounds.update({i["name"]: {**i, "positive": False} for i in layout["inputs"]})
    rows = []
    for expected, variable in enumerate(root.find("ModelVariables")):
        name = variable.get("name")
        if int(variable.get("valueReference")) != expected:
            raise NativeBuildError(f"value references of {model.name} are not 0, 1, 2, ...")
        if name not in kinds:
            raise NativeBuildError(f"variable {name!r} of {model.name} has no native meaning")
        kind, index = kinds[name]
        vtype = TYPES[next(child.tag for child in variable)]
        b = bounds.get(name, {})
        low, high = _c_bound(b.get("minimum"), "-HUGE_VAL"), _c_bound(b.get("maximum"), "HUGE_VAL")
        rows.append(f'    {{"{name}", {kind}, {index}, {vtype}, {int(bool(b.get("positive")))}'
                    f', {low}, {high}}},')

    def array(ctype, name, values, fmt=repr):
        values = list(values) or [0]
        return f"static const {ctype} {name}[] = {{{', '.join(fmt(v) for v in values)}}};"

    return "\n".join([
        "/* Generated by cvfmu: the native FMU's variables (value reference = row). */",
        "#include <math.h>", '#include "cvfmu_fmu.h"', "",
        "extern const cvfmu_model CVFMU_MODEL;", "",
        "static const cvfmu_variable variables[] = {", *rows, "};",
        array("double", "parameter_defaults", (float(p["default"]) for p in layout["parameters"])),
        array("int", "effect_defaults", (int(e["default"]) for e in layout["effects"])),
        array("double", "q_start", (float(s["start"]) for s in layout["coordinates"])),
        array("double", "u_start", (float(s["start"]) for s in layout["speeds"])),
        array("double", "input_start", (float(s["start"]) for s in layout["inputs"])),
        array("char *const", "coordinate_names", (s["name"] for s in layout["coordinates"]),
              _c_string),
        array("char *const", "speed_names", (s["name"] for s in layout["speeds"]), _c_string),
        "", "const cvfmu_fmu CVFMU_FMU = {",
        f'    &CVFMU_MODEL, "{guid}", {len(rows)}, variables, parameter_defaults,',
        f"    effect_defaults, q_start, u_start, input_start, "
        f"{int(bool(layout['consistent_start']))}, coordinate_names, speed_names", "};", ""])


def _c_string(text) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


# -- the model description ----------------------------------------------------------------------
def _native_description(root, guid: str) -> None:
    """The Python FMU's model description, made the native one's: no execution tool, the
    choices the native runtime has, the sources listed for other tools' builds."""
    root.set("guid", guid)
    root.set("generationTool", "cvfmu (native)")
    cosim = root.find("CoSimulation")
    cosim.attrib.pop("needsExecutionTool", None)
    cosim.set("canNotUseMemoryManagementFunctions", "true")
    files = ElementTree.SubElement(cosim, "SourceFiles")
    for name in RUNTIME_SOURCES + (MODEL_SOURCE, FMU_TABLE):
        ElementTree.SubElement(files, "File", name=name)
    for variable in root.find("ModelVariables"):
        if variable.get("name") == "method":
            variable.set("description", choices_description("constraint method",
                                                            NATIVE_METHODS))
        elif variable.get("name") == "integrator":
            variable.set("description", choices_description("integrator", NATIVE_INTEGRATORS))


def build_native_fmu(model, dest: Path, name: str | None = None) -> Path:
    """Build ``dest/<Name>.fmu`` with no Python inside from a symbolic model or model file;
    ``name`` renames the model (the four-bar's re-derivation as ``FourBar``: its variables
    are the built-in FourBar's, so the native FMU stands in for that one)."""
    import fmpy
    from fmpy.build import build_platform_binary

    from ..build import _rewrite_model_description, build_model_fmu
    from ..symbolic import load_model_file
    from .ccode import generated_c_path

    require_toolchain()
    model_file = None if hasattr(model, "derive") else Path(model).name
    if model_file is not None:
        model = load_model_file(model)
    if name is not None:
        model.name = name
        model._check_declarations()
    dest = Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    guid = "{" + str(uuid.uuid4()) + "}"
    c_model = generated_c_path(model)
    with tempfile.TemporaryDirectory(prefix="cvfmu_native_") as tmp:
        tmp = Path(tmp)
        template = build_model_fmu(model, tmp / "python")  # the variables, units, annotation
        _rewrite_model_description(template, lambda root: _native_description(root, guid))
        with zipfile.ZipFile(template) as archive:
            description = archive.read("modelDescription.xml")
        root = ElementTree.fromstring(description)
        unzipped = tmp / "fmu"
        sources = unzipped / "sources"
        sources.mkdir(parents=True)
        (unzipped / "modelDescription.xml").write_bytes(description)
        for name in RUNTIME_SOURCES + RUNTIME_HEADERS:
            shutil.copyfile(RUNTIME / name, sources / name)
        fmpy_headers = Path(fmpy.__file__).parent / "c-code"
        for name in FMI_HEADERS:
            shutil.copyfile(fmpy_headers / name, sources / name)
        shutil.copyfile(c_model, sources / MODEL_SOURCE)
        (sources / FMU_TABLE).write_text(fmu_table(model, root, guid))
        (tmp / "cmake").mkdir()
        try:
            build_platform_binary(unzipped, build_dir=tmp / "cmake", cmake_options={
                # libm last on the link line; the runtime's own symbols stay inside
                "CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm",
                "CMAKE_C_FLAGS:STRING": "-fvisibility=hidden -O2 -std=c99 -ffp-contract=off",
                "CMAKE_C_STANDARD:STRING": "99"})
        except Exception as exc:  # noqa: BLE001 - cmake's failure is the message
            raise NativeBuildError(f"compiling the native {model.name} failed: {exc}") from None
        fmu = dest / f"{model.name}.fmu"
        tmp_fmu = fmu.with_suffix(".fmu.tmp")
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(unzipped.rglob("*")):
                if path.is_file():
                    archive.write(path, path.relative_to(unzipped).as_posix())
        tmp_fmu.replace(fmu)
    add_native_licences(fmu)
    add_documentation(fmu, model_file=model_file)
    return fmu


def add_native_licences(fmu: Path) -> None:
    """cvfmu's licence; the FMI headers carry theirs in their text."""
    from ..build import PACKAGE_DIR

    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("documentation/licenses/cvfmu.txt",
                         (PACKAGE_DIR / "LICENSE").read_text())
