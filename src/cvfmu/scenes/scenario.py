"""Scenario files: a TOML scene loaded and validated (its keys are declared in :mod:`.schema`,
:mod:`.runner` runs it).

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
key is checked on its own against the schema, the names it uses against the FMU
(:mod:`.fmu_checks`), an unusable value is left out of only the checks that need it,
and each variant's start goes through the FMU's own checks. Each problem is of the scene as
a whole or of one variant; :func:`load` raises :class:`ScenarioError` listing them all, one
line each, naming the file, the key (or the variant), the value and what is expected.
"""
from __future__ import annotations

import dataclasses
import itertools
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..fmi import annotation
from .fmu_checks import description_problems, held_names, start_problems
from .paths import shorten, too_long
from .schema import CHECK, PLOT, SCENE, VARIANT, misplaced, point_count_problem
from .targets import tune_problems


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
    on its own (:data:`.schema.SCENE`), a key whose value is unusable is left out of the
    checks that need it (and only of those), and every variant's start goes through the
    FMU's own checks. A scene's own key written inside one of its tables is said to belong
    before it (:func:`.schema.misplaced`) and read nowhere else; a run of more communication
    points than :data:`.schema.MAX_POINTS` and a path too long for the file system
    (:mod:`.paths`) are refused."""
    path = Path(path)
    where = str(path)
    long_path = too_long(path)
    if long_path or not path.is_file():
        return Examined(None, [(None, f"{where}: " + (
            f"no scenario file can be named so: {long_path}" if long_path else
            "no such scenario file"))])
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        return Examined(None, [(None, f"{where}: not valid TOML: {exc}")])
    found: list[tuple[str | None, str]] = []
    scene = lambda lines: found.extend((None, line) for line in lines)  # noqa: E731
    fmu_found = []  # said after the keys' problems
    fmu = _find_fmu(where, SCENE.usable(raw), path, Path(fmu_dir), fmu_found)
    # the scene's own keys written inside a table are taken out of it, said once
    misplaced_lines, raw = misplaced(where, raw, held_names(fmu))
    scene(misplaced_lines)
    scene(SCENE.problems(where, raw))
    found += fmu_found
    good = SCENE.usable(raw)  # what the checks below may use
    stop_time, step = (float(good[k]) if k in good else None for k in ("stop_time", "step"))
    if step is not None and stop_time is not None and step > stop_time:
        scene([f"{where}: key `step` = {step!r} must not exceed stop_time = {stop_time!r}"])
    elif step is not None and stop_time is not None:
        scene(filter(None, [point_count_problem(where, "step", step, stop_time)]))
    outputs = [name for name in good.get("outputs", []) if isinstance(name, str)]
    scene(f"{where}: outputs: {name!r} must be the name of an output (a string)"
          for name in good.get("outputs", []) if not isinstance(name, str))
    variants, own_checks = _variants(where, good, found)
    if "paper" in good:  # its keys are the variants' names, known only now
        paper_lines, kept = misplaced(where, {"paper": good["paper"]},
                                      {"variant": {v.name for v in variants}})
        scene(paper_lines)
        good["paper"] = kept["paper"]
    plot_problems, plots = [], []
    for here, entry in PLOT.entries(f"{where}: plots", good.get("plots", []), plot_problems):
        entry = PLOT.usable(entry)
        if _plot_problem(here, entry, plot_problems) is None:
            plots.append(entry)
    scene(plot_problems)
    common_problems = []
    common = _parse_checks(f"{where}: checks", good.get("checks", []), common_problems)
    scene(common_problems)
    for v in variants:
        v.checks = common + v.checks
        if v.effects is None:
            v.effects = good.get("effects")
        if v.expect_failure is None:
            v.expect_failure = good.get("expect_failure")

    # the tables a scene keeps as they are ([sweep] is folded into the variants); their
    # entries are checked against the FMU below
    fields = {f.name for f in dataclasses.fields(Scenario)}
    tables = {k.name: dict(good.get(k.name, {})) for k in SCENE
              if k.types is dict and k.name in fields}
    scenario = Scenario(path=path, name=path.stem, description=good.get("description", ""),
                        fmu=fmu, stop_time=stop_time, step=step, outputs=outputs,
                        variants=variants, plots=plots, **tables)
    if fmu is not None and fmu.is_file():
        found += description_problems(scenario, common, own_checks)
        if "tune" in good:
            scene(tune_problems(scenario, scenario.tune))
        if annotation.read(fmu)["cvfmu"]:
            found += start_problems(scenario)
    usable = fmu is not None and fmu.is_file() and None not in (stop_time, step) \
        and "outputs" in good
    return Examined(scenario if usable else None, found)


def _find_fmu(where: str, good: dict, path: Path, fmu_dir: Path, found: list) -> Path | None:
    """The scene's FMU file (the first of :func:`fmu_candidates` there is, else the first
    looked at, with a problem naming every place looked); None without a usable `fmu`, or
    where it is found nowhere and a place is too long a path for the file system (said)."""
    if "fmu" not in good:
        return None
    candidates = fmu_candidates(good["fmu"], path, fmu_dir)
    long_paths = [too_long(c) for c in candidates]  # places the file system refuses
    fmu = next((c for c, long in zip(candidates, long_paths) if not long and c.is_file()),
               None)
    if fmu is None and any(long_paths):
        found.append((None, f"{where}: key `fmu` = {shorten(good['fmu'])}: no FMU can be "
                            f"named so: {next(filter(None, long_paths))}"))
        return None
    fmu = fmu or candidates[0]
    if not fmu.is_file():
        found.append((None, f"{where}: key `fmu` = {good['fmu']!r}: no FMU at "
                            f"{' or '.join(map(str, candidates))} (build it with `cvfmu "
                            f"build`, or name the folder of built FMUs with --fmus DIR)"))
    return fmu


def _variants(where: str, good: dict, found: list) -> tuple[list[Variant], dict]:
    """The runs of a scene: its [[variants]] (each problem of a variant's own table is that
    variant's), times its [sweep], or the one `default`; and each variant's own checks."""
    scene = lambda lines: found.extend((None, line) for line in lines)  # noqa: E731
    bases = []  # (variant, the problems of its own table)
    for i, entry in enumerate(good.get("variants", [])):
        here = f"{where}: variants[{i}]"
        if not isinstance(entry, dict):
            scene([f"{here}: {entry!r} must be {VARIANT.shape}"])
            continue
        own = VARIANT.problems(here, entry)
        entry = VARIANT.usable(entry)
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
    return [v for v, _ in bases], {v.name: v.checks for v, _ in bases}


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
    """The [[checks]] of a list (:data:`.schema.CHECK`), the problems of each added to
    ``problems``: a check needs bounds, or a target with a tolerance."""
    checks = []
    for here, entry in CHECK.entries(where, raw, problems):
        # the bounds a check has: given with their type (a value out of range is named
        # by the schema, not again as missing)
        given = set(CHECK.typed(entry))
        if not given & {"min", "max", "target"}:
            problems.append(f"{here}: needs `min`, `max` or `target` with `tolerance`")
        if "target" in given and "tolerance" not in given:
            problems.append(f"{here}: key `tolerance` is missing (needed with `target`)")
        checks.append(Check(**CHECK.usable(entry)))
    return checks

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


def invariant_error(x: np.ndarray, target) -> np.ndarray:
    """The error of an `[invariants]` entry over a run's history ``x``: x / x(0) - 1 for the
    target "initial", else x - target (NaN where x(0) = 0: a relative error of nothing)."""
    x = np.asarray(x, dtype=float)
    if target == "initial":
        with np.errstate(divide="ignore", invalid="ignore"):
            return x / x[0] - 1.0
    return x - float(target)
