"""Build a native FMU: the model's equations as C, the runtime in C, no Python inside.

``cvfmu build --native MODEL.py`` writes ``<dest>/<Name>.fmu`` with the FMI 2.0
co-simulation interface in C (``runtime/cvfmu_fmi2.c``, a binding over the version-neutral
instance of ``runtime/cvfmu_fmi_*.c``; ``--fmi 3``: ``runtime/cvfmu_fmi3*.c``), the
integrators, the methods and the simulation's life cycle (the other rooms of ``runtime/``)
and the model's functions printed by :mod:`.ccode`. The variables are those of the Python FMU of the same model, names, value references, units and annotation alike (both
are printed from the same interface table, :mod:`cvfmu.fmi.interface`, by the same writer,
:mod:`cvfmu.fmi.description`), so the native FMU is a drop-in replacement; no Python FMU is
made on the way. ``sources/`` and the source-file list in the model description let fmpy
(``fmpy.build.build_platform_binary``) or any FMI tool compile it elsewhere; the linux64
binary is compiled here through fmpy's CMake project. ``documentation/index.html``
is written from the native model description, which names the native runtime's choices.
"""
from __future__ import annotations

import contextlib
import dataclasses
import datetime
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from ..errors import CvfmuError
from ..fmi import description, interface
from ..fmi.documentation import add_documentation
from . import fmi3

RUNTIME = Path(__file__).resolve().parent / "runtime"
#: the runtime's files, every one in runtime/ (the FMI headers come from fmpy's copy of the
#: standard's)
RUNTIME_SOURCES = tuple(sorted(path.name for path in RUNTIME.glob("*.c")))
RUNTIME_HEADERS = tuple(sorted(path.name for path in RUNTIME.glob("*.h")))
MODEL_SOURCE = "model.c"
FMU_TABLE = "fmu_table.c"
#: generated per FMU: the enums of the variable table (fmu_enums)
ENUMS_HEADER = "cvfmu_fmu_enums.h"
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")


@dataclasses.dataclass(frozen=True)
class FmiVersion:
    """What a native FMU of one FMI version ships: the standard's headers, the runtime rooms
    (C files and headers) only it compiles, the files generated for it."""

    headers: tuple
    own_rooms: tuple = ()
    generated: tuple = (MODEL_SOURCE, FMU_TABLE)


#: each version's binding over the version-neutral instance (runtime/cvfmu_fmi_*.c, which
#: both compile); FMI 3.0 adds its variable table
FMI_VERSIONS = {2: FmiVersion(FMI2_HEADERS, ("cvfmu_fmi2.c",)),
                3: FmiVersion(FMI3_HEADERS, ("cvfmu_fmi3.c", "cvfmu_fmi3_refused.c",
                                             "cvfmu_fmi3.h"),
                              (MODEL_SOURCE, FMU_TABLE, fmi3.TABLE_SOURCE))}


def _rooms(names, fmi_version: int) -> tuple:
    """``names`` less the rooms of the other FMI versions."""
    others = {room for v, spec in FMI_VERSIONS.items() if v != fmi_version
              for room in spec.own_rooms}
    return tuple(s for s in names if s not in others)


def fmi_sources(fmi_version: int) -> tuple:
    """The C files a native FMU of ``fmi_version`` compiles, runtime and generated."""
    return _rooms(RUNTIME_SOURCES, fmi_version) + FMI_VERSIONS[fmi_version].generated


@dataclasses.dataclass(frozen=True)
class Platform:
    """Where a platform's binary goes (binaries/<folder>, by FMI version) and how it is made:
    ``compiler`` None is the host's C compiler through fmpy's CMake project, a name is a
    cross compiler run on sources/*.c with ``flags``."""

    folders: dict
    suffix: str
    compiler: str | None = None
    flags: tuple = ()
    install: str = ""   # what to install where the compiler is missing


#: the platforms ``cvfmu build --native --platforms`` knows. win64: MinGW-w64's GCC, its C
#: runtime (msvcrt) and libgcc linked statically, so the DLL imports the C runtime and
#: KERNEL32 only
PLATFORMS = {
    "linux64": Platform({2: "linux64", 3: "x86_64-linux"}, ".so"),
    "win64": Platform({2: "win64", 3: "x86_64-windows"}, ".dll", "x86_64-w64-mingw32-gcc",
                      ("-static-libgcc", "-s"),
                      "MinGW-w64 (Debian: apt-get install gcc-mingw-w64-x86-64)"),
}
#: what the native runtime implements (the Python FMU offers more), in the order of the
#: engine's declaration (cvfmu.engine.simulation's `method` option)
NATIVE_METHODS = ("none", "baumgarte", "reimpose")
#: the native integrators, declared here only: tests/native_harness/print_tableaux.py prints
#: cvfmu_tableaux.h (a tableau each, from cvfmu.engine.integrators.INTEGRATORS[name]), whose
#: table is all the C side knows of them. An integrator is its index here (FMU states save
#: it): a new one goes at the end
NATIVE_INTEGRATORS = ("kutta_merson", "RK45", "DOP853", "RK23")


class NativeBuildError(CvfmuError):
    """A native FMU cannot be built here (no C compiler, a failed compilation)."""


def compiler() -> str | None:
    """The C compiler CMake will use, if there is one."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def trsm_fused() -> bool:
    """Whether the BLAS behind scipy's dpotrs (the Python reference's solves with M) fuses
    the triangular solves' updates b - x r into one rounding. OpenBLAS does on some x86-64
    kernels and not on others; the native runtime rounds as the build machine's does
    (``-DCVFMU_FUSED_TRSM``), so native and Python FMUs built together agree to rounding.
    Probed on 2 x 2 systems, where dpotrs has a single order of operations."""
    from fractions import Fraction

    import numpy as np
    from scipy.linalg.lapack import dpotrf, dpotrs

    rng = np.random.default_rng(7)
    for _ in range(64):
        a = rng.standard_normal((2, 2))
        r = dpotrf(a @ a.T + 2 * np.eye(2), lower=0, clean=1)[0]
        b = rng.standard_normal(2)
        y0 = b[0] * (1.0 / r[0, 0])
        unfused = float(b[1]) - y0 * r[0, 1]
        fused = float(Fraction(float(b[1])) - Fraction(float(y0)) * Fraction(float(r[0, 1])))
        if unfused != fused:  # a case that tells them apart
            y1 = unfused * (1.0 / r[1, 1])
            x1 = y1 * (1.0 / r[1, 1])
            x0 = (y0 - x1 * r[0, 1]) * (1.0 / r[0, 0])
            return not np.array_equal(dpotrs(r, b, lower=0)[0], [x0, x1])
    return True


def native_c_flags(visibility: bool = True) -> str:
    """The C flags of every native build: C99, no contraction into fused multiply-adds (the
    reference rounds every product and sum on its own), the BLAS's trsm rounding; on ELF
    platforms (``visibility``) only the FMI functions exported."""
    return (f"{'-fvisibility=hidden ' if visibility else ''}-O2 -std=c99 -ffp-contract=off "
            f"-DCVFMU_FUSED_TRSM={int(trsm_fused())}")


def require_toolchain() -> None:
    missing = [tool for tool, found in (("a C compiler (cc, gcc or clang)", compiler()),
                                        ("cmake", shutil.which("cmake"))) if not found]
    if missing:
        raise NativeBuildError(f"cvfmu build --native needs {' and '.join(missing)}; "
                               f"install it or build the Python FMU (without --native)")


# -- the variable table -------------------------------------------------------------------------
#: the options the native runtime reads (cvfmu_slots of runtime/cvfmu_fmu.h names a field for
#: each, where its value is found). Every other declared option is in the native FMU too:
#: settable, read back and saved with the FMU state like these, read by nothing in C
NATIVE_OPTIONS = ("method", "project_positions", "integrator", "rtol", "atol", "outputs",
                  "max_steps", "max_steps_per_second",
                  "consistent_start", "alpha", "beta")
#: the arrays of settable values the runtime reads (cvfmu_slots' first fields): a variable's
#: meaning -> its array
VALUE_ARRAYS = {"parameter": "p", "effect": "on", "alpha": "alpha", "beta": "beta",
                "q": "q0", "u": "u0", "input": "w"}
#: a choice option's values as the runtime numbers them: the method is enum cvfmu_method
#: (runtime/cvfmu_sim.h), the integrator an index into the tableaux (NATIVE_INTEGRATORS)
C_CHOICES = {"method": ("none", "reimpose", "baumgarte"), "integrator": NATIVE_INTEGRATORS}
#: the enums of the variable table (cvfmu_fmu_enums.h, printed by fmu_enums() for every
#: FMU): where a variable's value lives (a slot of the settable values, a text, the run's
#: q, u, V or outputs, a field of cvfmu_counters, the refusals), its type, when it is set
C_PLACES = ("value", "text", "coordinate", "speed", "violation", "output", "counter",
            "refusals")
C_TYPES = {float: "real", int: "integer", bool: "boolean", str: "string"}
C_SETTINGS = {"output": "never", "parameter": "before_run", "input": "any_time"}


def c_name(enum: str, member: str) -> str:
    """The C name of a member of one of the table's enums: c_name("place", "value") is
    CVFMU_PLACE_VALUE."""
    return f"CVFMU_{enum.upper()}_{member.upper()}"


#: a Python kind -> its C type (the FMI 3.0 table's too)
TYPES = {kind: c_name("type", name) for kind, name in C_TYPES.items()}


def fmu_enums() -> str:
    """``cvfmu_fmu_enums.h``: the enums the generated tables and the runtime share."""
    def enum(name, members):
        return f"enum cvfmu_{name} {{ {', '.join(c_name(name, m) for m in members)} }};"

    return "\n".join([
        "/* Generated by cvfmu (cvfmu.native.build.fmu_enums): the enums of the variable "
        "table. */", "#ifndef CVFMU_FMU_ENUMS_H", "#define CVFMU_FMU_ENUMS_H",
        enum("place", C_PLACES), enum("type", C_TYPES.values()),
        enum("setting", dict.fromkeys(C_SETTINGS.values())), "#endif", ""])


def native_interface(table: interface.Interface) -> interface.Interface:
    """The interface of the native FMU: the Python FMU's, with the native runtime's choices."""
    native_choices = {"method": NATIVE_METHODS, "integrator": NATIVE_INTEGRATORS}
    rows = []
    for v in table.variables:
        if v.name in native_choices and v.choices:
            v = interface.with_choices(v, native_choices[v.name])
        rows.append(v)
    return dataclasses.replace(table, variables=tuple(rows))


def _value_group(v):
    """(the array of settable values ``v`` is an element of, its index), or (None, None) for a
    scalar option; a text (a string without choices) is not a value."""
    what, *rest = v.meaning
    if what in ("parameter", "effect", "input"):
        return VALUE_ARRAYS[what], rest[0]
    if what == "gain":
        return VALUE_ARRAYS.get(rest[0], rest[0]), rest[1]
    if what == "start":
        return VALUE_ARRAYS[rest[0]], rest[1]
    return None, None


def _is_text(v) -> bool:
    return v.kind is str and not v.choices


def _choices(v) -> tuple:
    return C_CHOICES.get(v.name, v.choices) if v.choices else ()


def _as_value(v, value) -> float:
    """A settable value as the runtime keeps it: a number, a choice as its index."""
    return float(_choices(v).index(value)) if v.choices else float(value)


def value_slots(table: interface.Interface):
    """Where the settable values live: ({variable name: slot}, {array or option name: its
    first slot}, the default of every slot). The slots are one array of doubles
    (the instance's values), each array the runtime reads contiguous, then the scalar
    options, then the options the runtime reads that the model has no variable of (their
    declared defaults)."""
    from ..engine.simulation import all_options

    settable = [v for v in table.variables if v.causality in C_SETTINGS and
                C_SETTINGS[v.causality] != "never" and not _is_text(v)]
    groups = {}
    for v in settable:
        group, index = _value_group(v)
        groups.setdefault(group, []).append((index, v))
    order = list(VALUE_ARRAYS.values()) + [g for g in groups if g not in VALUE_ARRAYS.values()
                                           and g is not None]
    slot_of, first, defaults = {}, {}, []
    for group in order:
        first[group] = len(defaults)
        for _, v in sorted(groups.get(group, []), key=lambda pair: pair[0]):
            slot_of[v.name] = len(defaults)
            defaults.append(_as_value(v, v.default))
    for _, v in groups.get(None, []):
        first[v.name] = slot_of[v.name] = len(defaults)
        defaults.append(_as_value(v, v.default))
    declared = {o.name: o for o in all_options()}
    for name in NATIVE_OPTIONS:
        if name not in first and name in declared and declared[name].kind is not str \
                and not declared[name].per_constraint:
            first[name] = len(defaults)
            defaults.append(float(declared[name].default))
    return slot_of, first, defaults


def fmu_table(model, table: interface.Interface, guid: str) -> str:
    """The C table of the FMU's variables, in value-reference order: each row where its
    value lives (cvfmu_fmu.h), its type, when it may be set and what it must be; the
    defaults of the settable values; where the runtime finds what it reads."""
    slot_of, first, defaults = value_slots(table)
    texts = [v for v in table.variables if _is_text(v)]
    rows, choice_arrays = [], []
    for v in table.variables:
        place, index = _place(v, slot_of, texts)
        setting = C_SETTINGS[v.causality]
        settable = setting != "never"
        # a positive one's minimum 0 is the model description's way to say it; C checks > 0
        low = _c_bound(v.minimum if settable and not v.positive else None, "-HUGE_VAL")
        high = _c_bound(v.maximum if settable else None, "HUGE_VAL")
        words = _c_string(v.requirement) if settable and v.requirement else "NULL"
        choices = "NULL"
        if v.choices:
            choices = f"{v.name}_choices"
            choice_arrays.append(f"static const char *const {choices}[] = "
                                 f"{{{', '.join(map(_c_string, _choices(v)))}}};")
        rows.append(f'    {{"{v.name}", {c_name("place", place)}, {index}, {TYPES[v.kind]}, '
                    f'{c_name("setting", setting)}, {int(settable and v.positive)}, {low}, '
                    f'{high}, "{v.causality if settable else ""}", {words}, {choices}, '
                    f'{len(_choices(v))}}},')
    read = [name for name in NATIVE_OPTIONS if name not in VALUE_ARRAYS.values()
            and name not in {t.name for t in texts}]
    if any(name not in first for name in read):
        raise NativeBuildError(f"the native runtime reads options {model.name} has no value "
                               f"of: {', '.join(n for n in read if n not in first)}")
    slots = [f".{name} = {first[name]}" for name in (*VALUE_ARRAYS.values(), *read)]
    layout = model.layout()

    def array(ctype, name, values, fmt=repr):
        values = list(values) or [0]
        return f"static const {ctype} {name}[] = {{{', '.join(fmt(v) for v in values)}}};"

    return "\n".join([
        "/* Generated by cvfmu: the native FMU's variables (value reference = row). */",
        "#include <math.h>", "#include <stddef.h>", '#include "cvfmu_fmu.h"',
        '#include "cvfmu_sim.h"', "",
        "extern const cvfmu_model CVFMU_MODEL;", "", *choice_arrays,
        "static const cvfmu_variable variables[] = {", *rows, "};",
        array("double", "defaults", defaults),
        array("char *const", "coordinate_names", (s["name"] for s in layout["coordinates"]),
              _c_string),
        array("char *const", "speed_names", (s["name"] for s in layout["speeds"]), _c_string),
        "", "const cvfmu_fmu CVFMU_FMU = {",
        f'    &CVFMU_MODEL, "{guid}", {len(rows)}, variables, {len(defaults)}, defaults, '
        f"{len(texts)},", f"    {{{', '.join(slots)}}},",
        "    coordinate_names, speed_names", "};", ""])


def _place(v, slot_of, texts) -> tuple[str, object]:
    """(where a variable's value lives, its index there), from its declared meaning."""
    what, *rest = v.meaning
    if v.name in slot_of:
        return "value", slot_of[v.name]
    if v in texts:
        return "text", texts.index(v)
    places = {"coordinate": "coordinate", "speed": "speed", "violation": "violation",
              "output": "output"}
    if what in places:
        return places[what], rest[0]
    if what == "counter":
        if v.name == interface.REFUSALS.name:
            return "refusals", 0
        return "counter", f"offsetof(cvfmu_counters, {rest[0]})"
    raise NativeBuildError(f"variable {v.name!r} ({what}) has no native meaning")


def _c_bound(value, open_end: str) -> str:
    """A range's end as C: the value, or ``open_end`` (-HUGE_VAL, HUGE_VAL) where there is none."""
    return open_end if value is None else repr(float(value))


def _c_string(text) -> str:
    """``text`` as a C string literal."""
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


# -- the model description ----------------------------------------------------------------------
#: the log categories of every cvfmu FMU (as pythonfmu declares them for the Python ones)
LOG_CATEGORIES = (("logStatusWarning", "Log messages with fmi2Warning status."),
                  ("logStatusDiscard", "Log messages with fmi2Discard status."),
                  ("logStatusError", "Log messages with fmi2Error status."),
                  ("logStatusFatal", "Log messages with fmi2Fatal status."),
                  ("logAll", "Log all messages."))


def native_description(model, table: interface.Interface, guid: str):
    """The native FMU's FMI 2.0 model description, printed from its interface table: no
    execution tool, the sources listed for other tools' builds."""
    categories = ElementTree.Element("LogCategories")
    for name, text in LOG_CATEGORIES:
        ElementTree.SubElement(categories, "Category", name=name, description=text)
    return description.fmi2_description(
        table, attributes={
            "modelName": model.name, "guid": guid, "generationTool": "cvfmu (native)",
            "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(
                timespec="seconds"),
            "variableNamingConvention": "structured", "description": table.description,
            "author": "cvfmu", "license": "BSD-3-Clause"},
        cosimulation={"canHandleVariableCommunicationStepSize": "true",
                      "canInterpolateInputs": "false",
                      "canBeInstantiatedOnlyOncePerProcess": "false",
                      "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
                      "modelIdentifier": model.name,
                      "canNotUseMemoryManagementFunctions": "true"},
        experiment=model.default_experiment, log_categories=categories,
        source_files=fmi_sources(2))


@contextlib.contextmanager
def compiler_log(verbose: bool):
    """Around a compilation: with ``verbose`` the compiler's and CMake's output goes where
    ours does; without, it goes to a file, whose text the yielded list holds afterwards (for
    the message of a failed build). The child processes write to our file descriptors, so
    those are redirected, not sys.stdout."""
    text: list[str] = []
    if verbose:
        yield text
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile("w+") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield text
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            log.seek(0)
            text.append(log.read())


def build_native_fmu(model, dest: Path, name: str | None = None, verbose: bool = False,
                     fmi_version: int = 2, platforms=("linux64",)) -> Path:
    """Build ``dest/<Name>.fmu`` with no Python inside from a symbolic model or model file;
    ``name`` renames the model (the four-bar's re-derivation as ``FourBar``: its variables
    are the built-in FourBar's, so the native FMU stands in for that one). ``fmi_version`` 2
    or 3; ``platforms`` the binaries it carries (names of :data:`PLATFORMS`). The compiler's
    log is shown with ``verbose``, and in full in the error of a failed compilation."""
    from ..symbolic import compile_model, load_model_file
    from .ccode import generated_c_path

    if fmi_version not in FMI_VERSIONS:
        raise NativeBuildError(f"native FMUs are FMI 2.0 or 3.0: got --fmi {fmi_version}")
    unknown = [p for p in platforms if p not in PLATFORMS]
    if unknown or not platforms:
        raise NativeBuildError(f"unknown platform {', '.join(unknown) or '(none)'}: the "
                               f"native platforms are {', '.join(PLATFORMS)}")
    require_toolchain()
    for platform in platforms:
        cross = PLATFORMS[platform].compiler
        if cross and not shutil.which(cross):
            raise NativeBuildError(f"the {platform} binary needs {cross}: install "
                                   f"{PLATFORMS[platform].install}, or leave {platform} out "
                                   f"of --platforms")
    model_file = None if hasattr(model, "derive") else Path(model).name
    if model_file is not None:
        model = load_model_file(model)
    if name is not None:
        model.name = name
        model._check_declarations()
    dest = Path(dest).resolve()
    dest.mkdir(parents=True, exist_ok=True)
    guid = "{" + str(uuid.uuid4()) + "}"
    cls, _ = compile_model(model)  # the variables come from the mechanism, as in Python
    table = native_interface(interface.of_mechanism(cls))
    c_model = generated_c_path(model)
    spec = FMI_VERSIONS[fmi_version]
    with tempfile.TemporaryDirectory(prefix="cvfmu_native_") as tmp:
        tmp = Path(tmp)
        unzipped = tmp / "fmu"
        sources = unzipped / "sources"
        sources.mkdir(parents=True)
        if fmi_version == 2:
            root = native_description(model, table, guid)
        else:
            root = fmi3.description(model, table, guid)
            (sources / "buildDescription.xml").write_bytes(description.to_bytes(
                fmi3.build_description(model.name, fmi_sources(3),
                                       {"CVFMU_FUSED_TRSM": int(trsm_fused())})))
            (sources / fmi3.TABLE_SOURCE).write_text(fmi3.c_table(table, TYPES))
        (unzipped / "modelDescription.xml").write_bytes(description.to_bytes(root))
        for source in fmi_sources(fmi_version):
            if (RUNTIME / source).exists():
                shutil.copyfile(RUNTIME / source, sources / source)
        for header in _rooms(RUNTIME_HEADERS, fmi_version):
            shutil.copyfile(RUNTIME / header, sources / header)
        fmpy_headers = Path(fmpy_c_code())
        for header in spec.headers:
            shutil.copyfile(fmpy_headers / header, sources / header)
        (sources / ENUMS_HEADER).write_text(fmu_enums())
        shutil.copyfile(c_model, sources / MODEL_SOURCE)
        (sources / FMU_TABLE).write_text(fmu_table(model, table, guid))
        for platform in platforms:
            compile_binary(unzipped, model, PLATFORMS[platform], fmi_version, tmp, verbose,
                           model_file)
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


def fmpy_c_code() -> Path:
    """fmpy's copy of the FMI standard's headers (and its CMake project)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


@contextlib.contextmanager
def parallel_cmake_build():
    """``cmake --build`` on every core (CMAKE_BUILD_PARALLEL_LEVEL, which fmpy's build reads
    from the environment): the runtime's sources and a large model's compile side by side.
    A level the user set is kept."""
    if "CMAKE_BUILD_PARALLEL_LEVEL" in os.environ:
        yield
        return
    os.environ["CMAKE_BUILD_PARALLEL_LEVEL"] = str(os.cpu_count() or 1)
    try:
        yield
    finally:
        os.environ.pop("CMAKE_BUILD_PARALLEL_LEVEL", None)


def compile_binary(unzipped: Path, model, platform: Platform, fmi_version: int, tmp: Path,
                   verbose: bool, model_file) -> None:
    """The platform's binary of the FMU unzipped at ``unzipped``, into its binaries folder."""
    from fmpy.build import build_platform_binary

    failure = None
    with compiler_log(verbose) as log:
        try:
            if platform.compiler is None:
                (tmp / "cmake").mkdir(exist_ok=True)
                with parallel_cmake_build():
                    build_platform_binary(unzipped, build_dir=tmp / "cmake", cmake_options={
                        # libm last on the link line; the runtime's own symbols stay inside
                        "CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm",
                        "CMAKE_C_FLAGS:STRING": native_c_flags(),
                        "CMAKE_C_STANDARD:STRING": "99"})
            else:
                folder = unzipped / "binaries" / platform.folders[fmi_version]
                folder.mkdir(parents=True, exist_ok=True)
                sources = unzipped / "sources"
                subprocess.run([shutil.which(platform.compiler), "-shared",
                                *native_c_flags(visibility=False).split(), *platform.flags,
                                f"-I{sources}", *sorted(str(p) for p in sources.glob("*.c")),
                                "-o", str(folder / f"{model.name}{platform.suffix}"), "-lm"],
                               check=True)
        except Exception as exc:  # noqa: BLE001 - the compiler's failure is the message
            failure = exc
    if failure is not None:
        where = f" ({model_file})" if model_file else ""
        shown = f"; the compiler's log:\n{log[0]}" if log and log[0].strip() else ""
        raise NativeBuildError(f"compiling the native {model.name}{where} failed: "
                               f"{failure}{shown}") from None


def add_native_licences(fmu: Path) -> None:
    """cvfmu's licence; the FMI headers carry theirs in their text."""
    from ..fmi.build import PACKAGE_DIR

    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("documentation/licenses/cvfmu.txt",
                         (PACKAGE_DIR / "LICENSE").read_text())
