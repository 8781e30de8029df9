"""A scene checked against its FMU: the names and types it uses against the model
description (:func:`description_problems`), and each variant's start through the FMU's own
checks, instantiated and initialized (:func:`start_problems`).

Each problem is a pair (owner, line): ``None`` for the scene as a whole, else the name of
the one variant that has it.
"""
from __future__ import annotations

import contextlib
import difflib
import os

from ..fmi.fmpy_logging import default_logger_restored
from .effects import effect_values, fmu_effects
from .inputs import signal_table
from .paths import shorten, too_long
from .schema import COUNTERS, Key

PYTHON_TYPES = {"Real": (int, float), "Integer": int, "Boolean": bool, "String": str}


def description_problems(s, common=None, own_checks=None) -> list[tuple[str | None, str]]:
    """Names and types of the scene ``s``'s parameters, inputs, outputs, checks, invariants,
    plots and effects against its model description. ``common`` are the scene's checks,
    ``own_checks`` each variant's own (by default every check is taken as the variant's)."""
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(s.fmu)).modelVariables}
    names = _Names(s, variables)
    problems = [(None, line) for line in names.output_problems()]
    scene_checks = [c.output for c in common or []]
    problems += [(None, line) for line in names.unrecorded("check", scene_checks)]
    for v in s.variants:
        own = v.checks if own_checks is None else own_checks.get(v.name, [])
        problems += [(v.name, line) for line in names.unrecorded("check",
                                                                  [c.output for c in own])]
    problems += [(None, line) for line in names.unrecorded("invariants", s.invariants)]
    for plot in s.plots:
        drawn = plot.get("outputs", []) + plot.get("x", []) + plot.get("y", [])
        problems += [(None, line) for line in names.unrecorded(f"plots '{plot['name']}'",
                                                               drawn)]
    tables = [(None, "parameters", s.parameters)] + [
        (v.name, f"variants '{v.name}' parameters", v.parameters) for v in s.variants]
    for owner, label, table in tables:
        problems += [(owner, line) for line in names.parameter_problems(label, table)]
    available = fmu_effects(s.fmu, variables)
    for v in s.variants:
        if v.effects is not None:
            try:
                effect_values(v.effects, available)
            except ValueError as exc:
                problems.append((v.name, f"{s.path}: variant '{v.name}': {exc} "
                                         f"({s.fmu.name})"))
    return problems + [(None, line) for line in names.input_problems()]


def held_names(fmu) -> dict[str, set[str]]:
    """The names the scene's tables hold that its FMU gives (:data:`.schema.HELD_NAMES`):
    its parameters, its inputs, what can be recorded; none without a readable FMU."""
    if fmu is None or not fmu.is_file():
        return {}
    from fmpy import read_model_description

    variables = read_model_description(str(fmu)).modelVariables
    of = lambda *causalities: {v.name for v in variables  # noqa: E731
                               if v.causality in causalities}
    return {"parameter": of("parameter"), "input": of("input"),
            "recorded": of("output", "input") | set(COUNTERS)}


class _Names:
    """The names a scene uses, each looked up in its FMU's variables."""

    def __init__(self, s, variables: dict):
        self.s, self.variables, self.where = s, variables, str(s.path)
        self.checked = set(s.outputs) | set(COUNTERS)
        self.recordable = sorted(n for n, v in variables.items()
                                 if v.causality in ("output", "input"))

    def of(self, causality: str) -> list[str]:
        return sorted(n for n, v in self.variables.items() if v.causality == causality)

    def output_problems(self) -> list[str]:
        """Outputs that are no output or input (an input is recorded too: the value the FMU
        was given)."""
        inputs = self.of("input")
        return [f"{self.where}: outputs: {name!r} is not an output or input of "
                f"{self.s.fmu.name}; outputs are {', '.join(self.of('output'))}"
                + (f"; inputs {', '.join(inputs)}" if inputs else "")
                for name in self.s.outputs
                if name not in self.variables
                or self.variables[name].causality not in ("output", "input")]

    def unrecorded(self, what: str, names) -> list[str]:
        """Why each of ``names`` cannot be read from the runs, with what to do about it."""
        problems = []
        for name in names:
            if name in self.checked:
                continue
            if name in self.recordable:
                problems.append(f"{self.where}: {what}: {name!r} needs it among `outputs` "
                                f"(add it there)")
                continue
            close = difflib.get_close_matches(name, self.recordable + COUNTERS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else \
                f"; outputs and inputs are {', '.join(self.recordable)}"
            problems.append(f"{self.where}: {what}: {name!r} is not an output or input of "
                            f"{self.s.fmu.name}{hint}")
        return problems

    def not_a(self, causality: str, label: str, name: str) -> str | None:
        """Why ``name`` is no variable of this causality (naming those there are), or None."""
        var = self.variables.get(name)
        if var is not None and var.causality == causality:
            return None
        article = "an" if causality[0] in "aeiou" else "a"
        return (f"{self.where}: {label}: {name!r} is not {article} {causality} of "
                f"{self.s.fmu.name}; {causality}s are {', '.join(self.of(causality)) or 'none'}")

    def parameter_problems(self, label: str, table: dict) -> list[str]:
        problems = []
        for name, value in table.items():
            problem = self.not_a("parameter", label, name)
            if problem is None:
                var = self.variables[name]
                problem = Key(name, PYTHON_TYPES[var.type], "").type_problem(
                    f"{self.where}: {label}", value)
                problem = problem and f"{problem} ({var.type} parameter)"
            if problem:
                problems.append(problem)
        return problems

    def input_problems(self) -> list[str]:
        problems = []
        for name, spec in self.s.inputs.items():
            problem = self.not_a("input", "inputs", name)
            if problem:
                problems.append(problem)
                continue
            long_path = isinstance(spec, str) and too_long(self.s.path.parent / spec)
            if long_path:
                problems.append(f"{self.where}: inputs: input `{name}` = {shorten(spec)}: no "
                                f"CSV file can be named so: {long_path}")
                continue
            try:  # a constant is held to the stop time: any will do where it is unusable
                signal_table(name, spec, self.s.stop_time or 1.0, self.s.path.parent)
            except ValueError as exc:
                problems.append(f"{self.where}: inputs: {exc}")  # the message names it
        return problems


@contextlib.contextmanager
def log_read_here():
    """cvfmu FMUs also print their errors on standard error for hosts that show no log;
    where the caller reads the log itself, that copy is switched off."""
    before = os.environ.get("CVFMU_FMU_STDERR")
    os.environ["CVFMU_FMU_STDERR"] = "0"
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("CVFMU_FMU_STDERR", None)
        else:
            os.environ["CVFMU_FMU_STDERR"] = before


def start_problems(s) -> list[tuple[str | None, str]]:
    """Each variant's parameters and start through the FMU's own checks (ranges, choices,
    the four-bar's loop closure, the beam's static equilibrium): instantiated and
    initialized, every Error it logs is a problem, one line each, of the scene (``None``:
    every variant has it) or of its variant. A value whose name or type is wrong (reported
    by :func:`description_problems`) is left out, the rest still checked."""
    import shutil

    import fmpy

    md = fmpy.read_model_description(str(s.fmu))
    if md.fmiVersion != "2.0":
        return []
    effects = fmu_effects(s.fmu, {v.name: v for v in md.modelVariables})
    unzipped = fmpy.extract(str(s.fmu))
    found = []  # (variant, the FMU's Error messages), in order (names may repeat)
    try:
        with log_read_here():
            for variant in s.variants:
                try:
                    chosen = ({} if variant.effects is None
                              else effect_values(variant.effects, effects))
                except ValueError:
                    continue  # reported by the check of the scene against the FMU
                start = {name: value for name, value in
                         {**chosen, **s.parameters, **variant.parameters}.items()
                         if _settable(md, {name: value})}  # else reported already
                found.append((variant, _initialization_errors(unzipped, md, start)))
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    # a problem every variant has comes from the common parameters: said once (a lone
    # variant with parameters of its own is named, its values may be the cause)
    lone_variant_own = len(s.variants) == 1 and bool(s.variants[0].parameters)
    every_variant_checked = len(found) == len(s.variants)  # else none can be said common
    common = [] if lone_variant_own or not every_variant_checked else [
        m for m in (found[0][1] if found else []) if all(m in f for _, f in found)]
    problems = [(None, f"{s.path}: parameters: {m}") for m in common]
    for variant, messages in found:
        problems += [(variant.name, f"{s.path}: variant '{variant.name}': {m}")
                     for m in messages if m not in common]
    return problems


def _initialization_errors(unzipped, md, start: dict) -> list[str]:
    """The Error messages an FMU logs when initialized with ``start`` (its name stripped)."""
    from fmpy.simulation import apply_start_values, instantiate_fmu

    fmi2_error = 3
    messages = []

    def logger(component, instance, status, category, message):
        if status == fmi2_error:
            messages.append(message.decode(errors="replace"))

    with default_logger_restored():
        unit = instantiate_fmu(unzipped, md, "CoSimulation", debug_logging=True, logger=logger)
        try:
            unit.setupExperiment(startTime=0.0)
            unit.enterInitializationMode()
            apply_start_values(unit, md, start)
            unit.exitInitializationMode()
        except Exception as exc:  # noqa: BLE001 - names and types are reported above
            messages.append(f"initialization failed ({type(exc).__name__}: {exc})")
        finally:
            unit.terminate()
            unit.freeInstance()
    prefix = f"{md.modelName}: "
    return [m.removeprefix(prefix) for m in messages
            if not m.endswith("every step will be refused")]


def _settable(md, start: dict) -> bool:
    """Whether every start value names a parameter of the FMU and has its type."""
    variables = {v.name: v for v in md.modelVariables}
    for name, value in start.items():
        var = variables.get(name)
        if var is None or var.causality != "parameter" or isinstance(value, bool) != (
                var.type == "Boolean") or not isinstance(value, PYTHON_TYPES[var.type]):
            return False
    return True
