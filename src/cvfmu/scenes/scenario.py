"""Scenario files: the schema of a TOML scene, loaded and validated (:mod:`.runner` runs it).

A scenario names an FMU, a stop time, a communication step, parameters, inputs, the
outputs to record, variants (one run each) and checks (bounds the runner evaluates)::

    fmu = "FourBar"              # fmus/FourBar.fmu, or a path to a .fmu from this file
    stop_time = 1000.0           # s
    step = 1.0                   # communication step, s
    outputs = ["f1", "KE", "V2", "V3"]   # an input too: the value held over each step
    [parameters]                 # FMU parameters for every variant
    rtol = 1e-8
    [inputs]                     # constant, {time = [...], values = [...]}, or "file.csv"
    torque = 0.0
    [sweep]                      # optional: one variant per combination
    method = ["none", "reimpose"]
    [[variants]]                 # optional: named variants with their own parameters
    name = "baumgarte"
    parameters = {method = "baumgarte", alpha2 = 0.2}
    checks = [{output = "max_abs_V", max = 1e-5}]
    [[checks]]                   # for every variant
    output = "f1"                # over = "all" (default) or "final"
    target = 0.6                 # |x - target| <= tolerance; target = "initial": x(0)
    tolerance = 1e-6             # relative = true: |x / target - 1| <= tolerance
    [invariants]                 # plotted as error against time
    f1 = 0.6
    KE = "initial"
    [paper]                      # the paper's printed values per variant, for the report
    none = {f1 = 0.5827}

Every problem in a file is found in one pass before anything runs (:func:`examine`): each
key is checked on its own, an unusable value is left out of only the checks that need it,
and each variant's start goes through the FMU's own checks. Each problem is of the scene as
a whole or of one variant; :func:`load` raises :class:`ScenarioError` listing them all, one
line each, naming the file, the key (or the variant), the value and what is expected.
"""
from __future__ import annotations

import contextlib
import dataclasses
import difflib
import os
import itertools
import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..fmi import annotation
from ..engine import input_signals
from ..errors import ScenarioError
from ..fmi.fmpy_logging import default_logger_restored
from ..engine.simulation import COUNTERS as SIMULATION_COUNTERS

COUNTERS = list(SIMULATION_COUNTERS)  # every cvfmu FMU outputs them
#: what a study measures of a run's accuracy (:mod:`.study`), beside each invariant's error
ACCURACY_MEASURES = ("max_abs_V", "max_residual", "reference_error", "mescd")
TOP_KEYS = {"description": str, "fmu": str, "stop_time": (int, float), "step": (int, float),
            "outputs": list, "parameters": dict, "inputs": dict, "sweep": dict,
            "variants": list, "checks": list, "invariants": dict, "paper": dict,
            "plots": list, "effects": list, "study": dict, "tune": dict,
            "expect_failure": str}
#: a [[plots]] entry: outputs against time, or (x, y) a path: y[i] against x[i]
PLOT_KEYS = {"name": str, "outputs": list, "log": bool, "title": str, "x": list, "y": list}
EVENT_OUTPUTS = ["stopped", "t_event"]  # recorded where an FMU has them
REQUIRED = ("fmu", "stop_time", "step", "outputs")
VARIANT_KEYS = {"name": str, "parameters": dict, "checks": list, "effects": list,
                "expect_failure": str}
CHECK_KEYS = {"output": str, "over": str, "min": (int, float), "max": (int, float),
              "target": (int, float, str), "tolerance": (int, float), "relative": bool}


@dataclasses.dataclass
class Check:
    output: str
    over: str = "all"
    min: float | None = None
    max: float | None = None
    target: float | str | None = None
    tolerance: float | None = None
    relative: bool = False

    def describe(self) -> str:
        where = "final " if self.over == "final" else ""
        if self.target is not None:
            form = f"|{self.output}/{self.target} - 1|" if self.relative else \
                f"|{self.output} - {self.target}|"
            return f"{where}{form} <= {self.tolerance:g}"
        bounds = [f"{self.min:g} <=" if self.min is not None else "", self.output,
                  f"<= {self.max:g}" if self.max is not None else ""]
        return where + " ".join(b for b in bounds if b)

    def evaluate(self, result: np.ndarray) -> tuple[bool, float]:
        """(passed, worst value of the checked quantity)."""
        x = result[self.output]
        x = x[-1:] if self.over == "final" else x
        if self.target is not None:
            target = result[self.output][0] if self.target == "initial" else float(self.target)
            with np.errstate(divide="ignore", invalid="ignore"):
                err = np.abs(x / target - 1) if self.relative else np.abs(x - target)
            worst = float(np.max(err))
            return bool(np.all(np.isfinite(err)) and worst <= self.tolerance), worst
        ok = np.all(np.isfinite(x))
        if self.min is not None:
            ok &= np.all(x >= self.min)
        if self.max is not None:
            ok &= np.all(x <= self.max)
        worst = float(np.max(x) if self.max is not None else np.min(x))
        return bool(ok), worst


#: the [tune] table (:mod:`.tune`): targets as "measure <= bound", the search space
TUNE_KEYS = {"targets": list, "methods": list, "integrators": list, "rtols": list,
             "resolution": (int, float)}
TUNE_DEFAULTS = {"targets": [], "methods": None, "integrators": None, "rtols": [1e-4, 1e-13],
                 "resolution": 0.1}
TARGET_FORM = re.compile(r"^\s*([A-Za-z_]\w*)\s*(<=|>=)\s*(\S+)\s*$")
MARGIN_CAP = 30.0  # digits: a measure of 0 (or a failed run) is this far inside (outside)


@dataclasses.dataclass(frozen=True)
class Target:
    """A bound on one measure of a study's run: ``measure <= bound`` (an error), or
    ``mescd >= bound`` (correct digits)."""
    measure: str
    op: str
    bound: float

    def describe(self) -> str:
        return f"{self.measure} {self.op} {self.bound:g}"

    def margin(self, value: float) -> float:
        """By how many digits ``value`` misses the bound (> 0) or meets it (<= 0); a NaN (a
        failed run) misses by the cap."""
        if value is None or math.isnan(value):
            return MARGIN_CAP
        if self.op == ">=":
            digits = self.bound - value
        else:
            digits = math.log10(value / self.bound) if value > 0 else -MARGIN_CAP
        return min(max(digits, -MARGIN_CAP), MARGIN_CAP)

    def met(self, value: float) -> bool:
        return value is not None and not math.isnan(value) and (
            value >= self.bound if self.op == ">=" else value <= self.bound)


def parse_target(text) -> Target:
    """A target from its text, ``"err_KE <= 1e-8"``; a ValueError says what is wrong."""
    match = TARGET_FORM.match(text) if isinstance(text, str) else None
    try:
        bound = float(match.group(3)) if match else math.nan
    except ValueError:
        bound = math.nan
    if not match or not math.isfinite(bound):
        raise ValueError(f"target {text!r} must read NAME<=VALUE (an error's bound) or "
                         f"mescd>=VALUE (correct digits), VALUE a number")
    return Target(match.group(1), match.group(2), bound)


def measure_names(s: "Scenario") -> list[str]:
    """The measures a study computes of each run of the scene (the columns of study.csv a
    target may name): the accuracy measures and each invariant's error."""
    names = list(ACCURACY_MEASURES) + [f"err_{name}" for name in s.invariants]
    if isinstance(s.study, dict) and s.study.get("energy_balance"):
        names.append("err_energy_balance")
    return names


def tune_problems(s: "Scenario", table: dict) -> list[str]:
    """Every problem of a [tune] table (and of targets given on the command line, merged in
    it), one line each: unknown keys, wrong types, targets that do not parse or name no
    measure (with the likely spelling), a method or integrator the FMU lacks, a tolerance
    range that is not two positive numbers, loosest first."""
    where = f"{s.path}: tune"
    problems = _check_keys(where, table, TUNE_KEYS)
    good = _usable(table, TUNE_KEYS)
    known = measure_names(s)
    for text in good.get("targets", []):
        try:
            target = parse_target(text)
        except ValueError as exc:
            problems.append(f"{where}: key `targets`: {exc}")
            continue
        if target.measure not in known:
            close = difflib.get_close_matches(target.measure, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"the measures are {', '.join(known)}"
            problems.append(f"{where}: key `targets`: {text!r} names no measure of a study of "
                            f"this scene; {hint}")
        elif (target.op == ">=") != (target.measure == "mescd"):
            form = "mescd >= digits" if target.measure == "mescd" else \
                f"{target.measure} <= bound"
            problems.append(f"{where}: key `targets`: {text!r} must read {form}")
        elif target.op == "<=" and target.bound <= 0:
            problems.append(f"{where}: key `targets`: {text!r}: the bound must be positive "
                            f"(an error's largest allowed value)")
    if "targets" in good and not good["targets"]:
        problems.append(f"{where}: key `targets` is empty: name at least one, such as "
                        f"'{known[0]} <= 1e-10'")
    choices = annotation.read(s.fmu)["choices"]
    for key, option in (("methods", "method"), ("integrators", "integrator")):
        values = good.get(key)
        if values is None:
            continue
        allowed = choices.get(option, [])
        unknown = [x for x in values if allowed and x not in allowed]
        if not values or unknown:
            problems.append(f"{where}: key `{key}` = {values!r}: {s.fmu.name}'s {option} "
                            f"choices are {', '.join(allowed)}")
    rtols = good.get("rtols")
    if rtols is not None and not (
            len(rtols) == 2 and all(isinstance(r, (int, float)) and not isinstance(r, bool)
                                    and r > 0 for r in rtols) and rtols[0] > rtols[1]):
        problems.append(f"{where}: key `rtols` = {rtols!r} must be [loosest, tightest], two "
                        f"positive tolerances, the loosest first")
    resolution = good.get("resolution")
    if resolution is not None and not 0 < resolution <= 1:
        problems.append(f"{where}: key `resolution` = {resolution!r} must be in (0, 1] "
                        f"decades (how close the search brackets the boundary)")
    return problems


@dataclasses.dataclass
class Variant:
    name: str
    parameters: dict[str, Any]
    checks: list[Check]
    effects: list[str] | None = None  # None: the scenario's (or the FMU's defaults)
    # a run that ends by design with a failure whose message contains this text
    expect_failure: str | None = None


@dataclasses.dataclass
class Scenario:
    path: Path
    name: str
    description: str
    fmu: Path  # None (unusable) only in what :func:`examine` found
    stop_time: float
    step: float
    outputs: list[str]
    parameters: dict[str, Any]
    inputs: dict[str, Any]
    variants: list[Variant]
    invariants: dict[str, float | str]
    paper: dict[str, dict[str, float]]
    plots: list[dict] = dataclasses.field(default_factory=list)
    study: dict = dataclasses.field(default_factory=dict)  # see cvfmu.scenes.study
    tune: dict = dataclasses.field(default_factory=dict)  # see cvfmu.scenes.tune


def _type_problem(where: str, key: str, value, expected) -> str | None:
    types = expected if isinstance(expected, tuple) else (expected,)
    if isinstance(value, bool) and bool not in types:
        return f"{where}: key `{key}` = {value!r} must be {_type_names(types)}"
    if not isinstance(value, types):
        return f"{where}: key `{key}` = {value!r} must be {_type_names(types)}"
    return None


def _type_names(types) -> str:
    words = {str: "a string", int: "a number", float: "a number", list: "a list",
             dict: "a table", bool: "true or false"}
    return " or ".join(dict.fromkeys(words[t] for t in types))


def _check_keys(where: str, table: dict, allowed: dict) -> list[str]:
    problems = []
    for key, value in table.items():
        if key not in allowed:
            problems.append(f"{where}: unknown key `{key}`; expected one of "
                            f"{', '.join(allowed)}")
        else:
            problem = _type_problem(where, key, value, allowed[key])
            if problem:
                problems.append(problem)
    return problems


def _tables(where: str, raw: list, allowed: dict, example: str, problems: list[str],
            required: tuple[str, ...] = ()):
    """(place, table) for each table of a list, with its usable keys only; problems for the
    others (a table without a usable required key is not yielded: what needs it is
    skipped)."""
    for i, entry in enumerate(raw):
        here = f"{where}[{i}]"
        if not isinstance(entry, dict):
            problems.append(f"{here}: {entry!r} must be a table like {example}")
            continue
        problems.extend(_check_keys(here, entry, allowed))
        missing = [f"{here}: key `{k}` is missing" for k in required if k not in entry]
        problems.extend(missing)
        usable = _usable(entry, allowed)
        if not missing and all(k in usable for k in required):
            yield here, usable


def _usable(table: dict, allowed: dict) -> dict:
    """The entries of a table that are known keys of the right type."""
    return {k: v for k, v in table.items()
            if k in allowed and _type_problem("", k, v, allowed[k]) is None}


def _plot_problem(here: str, entry: dict, problems: list[str]) -> str | None:
    """What keeps a [[plots]] entry from drawing (added to ``problems``), or None: it needs
    `outputs`, or `x` and `y` naming as many outputs each."""
    problem = None
    if "x" in entry or "y" in entry:
        x, y = entry.get("x"), entry.get("y")
        if x is None or y is None or len(x) != len(y) or not x:
            problem = (f"{here}: a path needs `x` and `y` naming as many outputs each, like "
                       f'{{name = "path", x = ["x"], y = ["y"]}}; got x = {x!r}, y = {y!r}')
    elif "outputs" not in entry:
        problem = (f"{here}: key `outputs` is missing (or `x` and `y` for a path, like "
                   f'{{name = "path", x = ["x"], y = ["y"]}})')
    if problem:
        problems.append(problem)
    return problem


def _parse_checks(where: str, raw: list, problems: list[str]) -> list[Check]:
    checks = []
    for here, entry in _tables(where, raw, CHECK_KEYS, '{output = "f1", max = 1.0}', problems,
                               required=("output",)):
        check = Check(**entry)
        if check.over not in ("all", "final"):
            problems.append(f"{here}: key `over` = {check.over!r} must be 'all' or 'final'")
            check.over = "all"
        if check.target is None and check.min is None and check.max is None:
            problems.append(f"{here}: needs `min`, `max` or `target` with `tolerance`")
        if check.target is not None and check.tolerance is None:
            problems.append(f"{here}: key `tolerance` is missing (needed with `target`)")
        if isinstance(check.target, str) and check.target != "initial":
            problems.append(f"{here}: key `target` = {check.target!r} must be a number "
                            f"or 'initial'")
        checks.append(check)
    return checks


@dataclasses.dataclass
class Examined:
    """What :func:`examine` found in a scene: the scene as far as it could be read, and every
    problem, each of the scene as a whole (``None``) or of one variant (its name)."""
    scenario: Scenario | None  # None: no file, not TOML, or no usable `fmu`/times/outputs
    found: list[tuple[str | None, str]]

    @property
    def problems(self) -> list[str]:
        """Every problem, one line each, in the order found."""
        return [line for _, line in self.found]

    @property
    def scene_problems(self) -> list[str]:
        """The problems of the scene as a whole: with one of them nothing of it runs."""
        return [line for variant, line in self.found if variant is None]

    @property
    def variant_problems(self) -> dict[str, list[str]]:
        """The problems of single variants, by variant: those variants are not run."""
        by_variant: dict[str, list[str]] = {}
        for variant, line in self.found:
            if variant is not None:
                by_variant.setdefault(variant, []).append(line)
        return by_variant


def load(path: Path | str, fmu_dir: Path | str = "fmus") -> Scenario:
    """Read and validate a scenario file; raise :class:`ScenarioError` with every problem."""
    examined = examine(path, fmu_dir)
    if examined.found:
        raise ScenarioError(examined.problems)
    return examined.scenario


def examine(path: Path | str, fmu_dir: Path | str = "fmus") -> Examined:
    """Read a scenario file and find every problem of it in one pass: each key is checked
    on its own, a key whose value is unusable is left out of the checks that need it (and
    only of those), and every variant's start goes through the FMU's own checks."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        return Examined(None, [(None, f"{where}: no such scenario file")])
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        return Examined(None, [(None, f"{where}: not valid TOML: {exc}")])
    found: list[tuple[str | None, str]] = []
    scene = lambda lines: found.extend((None, line) for line in lines)  # noqa: E731
    scene(_check_keys(where, raw, TOP_KEYS))
    scene(f"{where}: key `{k}` is missing" for k in REQUIRED if k not in raw)
    good = _usable(raw, TOP_KEYS)  # what the checks below may use

    fmu = None
    if "fmu" in good:
        candidates = fmu_candidates(good["fmu"], path, Path(fmu_dir))
        fmu = next((c for c in candidates if c.is_file()), candidates[0])
        if not fmu.is_file():
            scene([f"{where}: key `fmu` = {good['fmu']!r}: no FMU at "
                   f"{' or '.join(map(str, candidates))} (build it with `cvfmu build`, "
                   f"or name the folder of built FMUs with --fmus DIR)"])
    stop_time = float(good["stop_time"]) if "stop_time" in good else None
    step = float(good["step"]) if "step" in good else None
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > 0):
        scene([f"{where}: key `stop_time` = {raw['stop_time']!r} must be a positive time "
               f"in s"])
        stop_time = None
    if step is not None and not (math.isfinite(step) and step > 0):
        scene([f"{where}: key `step` = {raw['step']!r} must be a positive time in s"])
        step = None
    elif step is not None and stop_time is not None and step > stop_time:
        scene([f"{where}: key `step` = {step!r} must not exceed stop_time = {stop_time!r}"])
    outputs = []
    for name in good.get("outputs", []):
        if isinstance(name, str):
            outputs.append(name)
        else:
            scene([f"{where}: outputs: {name!r} must be the name of an output (a string)"])

    bases = []  # (variant, the problems of its own table)
    for i, entry in enumerate(good.get("variants", [])):
        here = f"{where}: variants[{i}]"
        if not isinstance(entry, dict):
            scene([f"{here}: {entry!r} must be a table with `name` and `parameters`"])
            continue
        own = _check_keys(here, entry, VARIANT_KEYS)
        entry = _usable(entry, VARIANT_KEYS)
        checks = _parse_checks(f"{here}.checks", entry.get("checks", []), own)
        bases.append((Variant(entry.get("name", f"variant{i}"),
                              dict(entry.get("parameters", {})), checks,
                              entry.get("effects"), entry.get("expect_failure")), own))
    sweep = {}
    for key, values in good.get("sweep", {}).items():
        if not isinstance(values, list) or not values:
            scene([f"{where}: sweep.{key} = {values!r} must be a non-empty list"])
        else:
            sweep[key] = values
    if sweep:
        keys = list(sweep)
        bases = [(Variant("-".join(filter(None, [v.name] + [str(x) for x in combo])),
                          {**v.parameters, **dict(zip(keys, combo))}, v.checks, v.effects,
                          v.expect_failure), own)
                 for v, own in (bases or [(Variant("", {}, []), [])])
                 for combo in itertools.product(*sweep.values())]
    if not bases:
        bases = [(Variant("default", {}, []), [])]
    names = [v.name for v, _ in bases]
    repeated = {n for n in names if names.count(n) > 1}
    scene(f"{where}: variant name {name!r} is used more than once" for name in repeated)
    for v, own in bases:  # a repeated name cannot tell its variants apart: the scene's
        found.extend((None if v.name in repeated else v.name, line) for line in own)
    variants = [v for v, _ in bases]
    plot_problems = []
    plots = [entry for here, entry in _tables(f"{where}: plots", good.get("plots", []),
                                              PLOT_KEYS, '{name = "ends", outputs = ["z0"]}',
                                              plot_problems, required=("name",))
             if _plot_problem(here, entry, plot_problems) is None]
    scene(plot_problems)
    common_problems = []
    common = _parse_checks(f"{where}: checks", good.get("checks", []), common_problems)
    scene(common_problems)
    own_checks = {v.name: v.checks for v in variants}
    for v in variants:
        v.checks = common + v.checks
        if v.effects is None:
            v.effects = good.get("effects")
        if v.expect_failure is None:
            v.expect_failure = good.get("expect_failure")

    scenario = Scenario(path=path, name=path.stem, description=good.get("description", ""),
                        fmu=fmu, stop_time=stop_time, step=step, outputs=outputs,
                        parameters=dict(good.get("parameters", {})),
                        inputs=dict(good.get("inputs", {})), variants=variants,
                        invariants=dict(good.get("invariants", {})),
                        paper=dict(good.get("paper", {})), plots=plots,
                        study=dict(good.get("study", {})), tune=dict(good.get("tune", {})))
    if fmu is not None and fmu.is_file():
        found += _check_against_fmu(scenario, common, own_checks)
        if "tune" in good:
            scene(tune_problems(scenario, scenario.tune))
        if annotation.read(fmu)["cvfmu"]:
            found += _start_problems(scenario)
    usable = fmu is not None and fmu.is_file() and None not in (stop_time, step) \
        and "outputs" in good
    return Examined(scenario if usable else None, found)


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


def _start_problems(s: Scenario) -> list[tuple[str | None, str]]:
    """Each variant's parameters and start through the FMU's own checks (ranges, choices,
    the four-bar's loop closure, the beam's static equilibrium): instantiated and
    initialized, every Error it logs is a problem, one line each, of the scene (``None``:
    every variant has it) or of its variant. A value whose name or type is wrong (reported
    by :func:`_check_against_fmu`) is left out, the rest still checked."""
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


PYTHON_TYPES = {"Real": (int, float), "Integer": int, "Boolean": bool, "String": str}


def _settable(md, start: dict) -> bool:
    """Whether every start value names a parameter of the FMU and has its type."""
    variables = {v.name: v for v in md.modelVariables}
    for name, value in start.items():
        var = variables.get(name)
        if var is None or var.causality != "parameter" or isinstance(value, bool) != (
                var.type == "Boolean") or not isinstance(value, PYTHON_TYPES[var.type]):
            return False
    return True


def fmu_candidates(name: str, scenario: Path, fmu_dir: Path) -> list[Path]:
    """Where a scene's `fmu` may be, in the order looked: a name (FourBar) in the folder of
    built FMUs, then beside the scene; a file name (FourBar.fmu) beside the scene, then in
    that folder; an absolute path as it is."""
    fmu = Path(name)
    if fmu.is_absolute():
        return [fmu]
    if fmu.suffix != ".fmu":
        return [fmu_dir / f"{name}.fmu", scenario.parent / f"{name}.fmu"]
    return [scenario.parent / fmu, fmu_dir / fmu.name]


def _check_against_fmu(s: Scenario, common: list[Check] | None = None,
                       own_checks: dict[str, list[Check]] | None = None
                       ) -> list[tuple[str | None, str]]:
    """Names and types of parameters, inputs and outputs against the model description:
    each problem of the scene (``None``) or of one variant (its name). ``common`` are the
    scene's checks, ``own_checks`` each variant's own (by default every check is taken as
    the variant's)."""
    from fmpy import read_model_description

    where = str(s.path)
    variables = {v.name: v for v in read_model_description(str(s.fmu)).modelVariables}
    by_causality = lambda c: sorted(n for n, v in variables.items() if v.causality == c)
    problems = []
    scene = lambda lines: problems.extend((None, line) for line in lines)  # noqa: E731
    for name in s.outputs:  # an input is recorded too: the value the FMU was given
        if name not in variables or variables[name].causality not in ("output", "input"):
            inputs = by_causality("input")
            scene([f"{where}: outputs: {name!r} is not an output or input of "
                            f"{s.fmu.name}; outputs are {', '.join(by_causality('output'))}"
                            + (f"; inputs {', '.join(inputs)}" if inputs else "")])
    checked = set(s.outputs) | set(COUNTERS)
    recordable = sorted(n for n, v in variables.items() if v.causality in ("output", "input"))

    def unrecorded(what: str, name: str) -> str | None:
        """Why ``name`` cannot be read from the runs, with what to do about it."""
        if name in checked:
            return None
        if name in recordable:
            return f"{where}: {what}: {name!r} needs it among `outputs` (add it there)"
        close = difflib.get_close_matches(name, recordable + COUNTERS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else \
            f"; outputs and inputs are {', '.join(recordable)}"
        return f"{where}: {what}: {name!r} is not an output or input of {s.fmu.name}{hint}"

    scene(filter(None, (unrecorded("check", c.output) for c in common or [])))
    for v in s.variants:
        own = v.checks if own_checks is None else own_checks.get(v.name, [])
        problems += ((v.name, line) for line in
                     filter(None, (unrecorded("check", c.output) for c in own)))
    scene(filter(None, (unrecorded("invariants", key) for key in s.invariants)))
    for plot in s.plots:
        scene(filter(None, (unrecorded(f"plots '{plot['name']}'", key)
                            for key in plot.get("outputs", []) + plot.get("x", [])
                            + plot.get("y", []))))
    tables = [(None, "parameters", s.parameters)] + [
        (v.name, f"variants '{v.name}' parameters", v.parameters) for v in s.variants]
    for owner, label, table in tables:
        for name, value in table.items():
            var = variables.get(name)
            if var is None or var.causality != "parameter":
                problems.append((owner, f"{where}: {label}: {name!r} is not a parameter of "
                                        f"{s.fmu.name}; parameters are "
                                        f"{', '.join(by_causality('parameter'))}"))
                continue
            expected = PYTHON_TYPES[var.type]
            problem = _type_problem(f"{where}: {label}", name, value, expected)
            if problem:
                problems.append((owner, f"{problem} ({var.type} parameter)"))
    available = fmu_effects(s.fmu, variables)
    for v in s.variants:
        if v.effects is not None:
            try:
                effect_values(v.effects, available)
            except ValueError as exc:
                problems.append((v.name, f"{where}: variant '{v.name}': {exc} "
                                         f"({s.fmu.name})"))
    for name, spec in s.inputs.items():
        var = variables.get(name)
        if var is None or var.causality != "input":
            scene([f"{where}: inputs: {name!r} is not an input of {s.fmu.name}; "
                   f"inputs are {', '.join(by_causality('input')) or 'none'}"])
            continue
        try:  # a constant is held to the stop time: any will do where it is unusable
            signal_table(name, spec, s.stop_time or 1.0, s.path.parent)
        except ValueError as exc:
            scene([f"{where}: inputs: {exc}"])  # the message names the input
    return problems


def fmu_effects(fmu: Path, variables: dict) -> dict[str, Any]:
    """The physical effects an FMU declares (its cvfmu annotation): effect name -> the
    model variable of its parameter."""
    return {effect: variables[parameter]
            for effect, parameter in annotation.read(fmu)["effects"].items()}


def effect_values(spec: list, available: dict) -> dict[str, Any]:
    """Start values that switch on the named effects and every other one off.

    ``"gravity"`` turns a Boolean effect on; ``"elasticity:2"`` sets an integer effect to 2
    (named without a count it keeps its default; unnamed it is 0).
    """
    chosen = {}
    for item in spec:
        name, _, count = str(item).partition(":") if isinstance(item, str) else (item, "", "")
        if not isinstance(item, str) or name not in available:
            raise ValueError(f"effect {item!r} is not an effect of this FMU; effects are "
                             f"{', '.join(sorted(available)) or 'none'}")
        var = available[name]
        if count:
            if var.type != "Integer" or not count.isdigit():
                form = f"'{name}:<number>'" if var.type == "Integer" else f"'{name}'"
                raise ValueError(f"effect {item!r} is malformed; write it as {form}")
            chosen[name] = int(count)
        else:
            chosen[name] = True if var.type == "Boolean" else int(var.start)
        if name in chosen and list(spec).count(item) > 1:
            raise ValueError(f"effect {item!r} is named twice")
    values = {}
    for name, var in available.items():
        on = chosen.get(name, False if var.type == "Boolean" else 0)
        values[var.name] = bool(on) if var.type == "Boolean" else int(on)
    return values


def invariant_error(x: np.ndarray, target) -> np.ndarray:
    """The error of an `[invariants]` entry over a run's history ``x``: x / x(0) - 1 for the
    target "initial", else x - target (NaN where x(0) = 0: a relative error of nothing)."""
    x = np.asarray(x, dtype=float)
    if target == "initial":
        with np.errstate(divide="ignore", invalid="ignore"):
            return x / x[0] - 1.0
    return x - float(target)


def input_table(s: Scenario, name: str, spec) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) of one input of a scene: :func:`signal_table` from its file's folder."""
    return signal_table(name, spec, s.stop_time, s.path.parent)


def signal_table(name: str, spec, stop_time: float, folder: Path
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) of one input from a constant (held to ``stop_time``), an inline table
    or a CSV file (a path from ``folder``); a ValueError names the input where it is
    refused."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return input_signals.checked_table(name, [0.0, stop_time], [float(spec)] * 2)
    if isinstance(spec, dict) and set(spec) == {"time", "values"}:
        return input_signals.checked_table(name, spec["time"], spec["values"])
    if isinstance(spec, str):
        return input_signals.csv_columns(name, Path(folder) / spec)
    raise ValueError(f"input `{name}` = {spec!r} must be a number, {{time = [...], values = "
                     f"[...]}} or a CSV file name")
