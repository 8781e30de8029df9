"""The keys of a scene file, declared once as data, and the check of a table against them.

Each table of a scene (the scene itself, a `[[variants]]` entry, a `[[checks]]` entry, a
`[[plots]]` entry, the `[study]` and `[tune]` tables) is a :class:`Table` of :class:`Key` rows:
the key's name, its TOML types, whether it is required, its range or choices (a test of a
value of the right type, with what it asks for in words), its default, what it means and,
for a key that is a table, what its own keys are (``holds``). The guide's
tables (docs/scenarios.md, docs/tuning.md) document the same keys; tests/test_docs.py holds
the two to each other. :func:`Table.problems` reads every check of a table from its rows, so
each message names the place, the key, the value and what is expected, in one wording;
:func:`misplaced` finds the scene's own keys written inside one of its tables (TOML puts a key
written after `[invariants]` in that table), from the same rows.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from ..engine.simulation import COUNTERS as SIMULATION_COUNTERS

COUNTERS = list(SIMULATION_COUNTERS)  # every cvfmu FMU outputs them: a check may name them
EVENT_OUTPUTS = ["stopped", "t_event"]  # recorded where an FMU has them
NUMBER = (int, float)
#: the words for a TOML type in a message ("must be a number or a string")
TYPE_WORDS = {str: "a string", int: "a number", float: "a number", list: "a list",
              dict: "a table", bool: "true or false"}


@dataclasses.dataclass(frozen=True)
class Key:
    """One key of a table: its TOML types, and (for a value of those types) the range or
    choices it must be in, ``valid``, with what that asks for in words, ``expected``."""
    name: str
    types: type | tuple[type, ...]
    meaning: str
    required: bool = False
    valid: Callable[[Any], bool] | None = None
    expected: str = ""
    default: Any = None
    #: for a key that is a table (or a list of tables): what its own keys are, a
    #: :class:`Table`, or a word for names the scene's FMU or variants give (HELD_NAMES)
    holds: Table | str | None = None

    @property
    def heading(self) -> str:
        """How the key's table is headed in a file: ``[invariants]``, ``[[variants]]``."""
        return f"[[{self.name}]]" if self.types is list else f"[{self.name}]"

    def type_problem(self, where: str, value) -> str | None:
        """Why ``value`` is not of this key's types (a boolean is no number), or None."""
        types = self.types if isinstance(self.types, tuple) else (self.types,)
        if isinstance(value, types) and (bool in types or not isinstance(value, bool)):
            return None
        words = " or ".join(dict.fromkeys(TYPE_WORDS[t] for t in types))
        return f"{where}: key `{self.name}` = {value!r} must be {words}"

    def problem(self, where: str, value) -> str | None:
        """Why ``value`` cannot be this key's: its type, or its range or choices; or None."""
        problem = self.type_problem(where, value)
        if problem is None and self.valid is not None and not self.valid(value):
            problem = f"{where}: key `{self.name}` = {value!r} must be {self.expected}"
        return problem


@dataclasses.dataclass(frozen=True)
class Table:
    """The keys of one table of a scene; ``shape`` says, for a list of such tables, what an
    entry that is no table should be."""
    keys: tuple[Key, ...]
    shape: str = ""

    def __iter__(self):
        return iter(self.keys)

    def __getitem__(self, name: str) -> Key:
        return next(k for k in self.keys if k.name == name)

    @property
    def names(self) -> list[str]:
        return [k.name for k in self.keys]

    @property
    def required(self) -> list[str]:
        return [k.name for k in self.keys if k.required]

    @property
    def defaults(self) -> dict[str, Any]:
        return {k.name: k.default for k in self.keys}

    def problems(self, where: str, table: dict) -> list[str]:
        """Every problem of ``table``, one line each: unknown keys (naming the keys allowed),
        values of a wrong type or out of their range, missing required keys."""
        by_name = {k.name: k for k in self.keys}
        problems = []
        for name, value in table.items():
            key = by_name.get(name)
            problem = (f"{where}: unknown key `{name}`; expected one of "
                       f"{', '.join(by_name)}") if key is None else key.problem(where, value)
            if problem:
                problems.append(problem)
        return problems + [f"{where}: key `{k}` is missing" for k in self.required
                           if k not in table]

    def typed(self, table: dict) -> dict:
        """The entries of ``table`` that are known keys with a value of the right type."""
        by_name = {k.name: k for k in self.keys}
        return {name: value for name, value in table.items()
                if name in by_name and by_name[name].type_problem("", value) is None}

    def usable(self, table: dict) -> dict:
        """The entries of ``table`` that the checks may use: known keys, values of the right
        type and range."""
        by_name = {k.name: k for k in self.keys}
        return {name: value for name, value in table.items()
                if name in by_name and by_name[name].problem("", value) is None}

    def entries(self, where: str, raw: list, problems: list[str]):
        """(place, entry) of each entry of a list of these tables; the problems of every
        entry added to ``problems`` (an entry missing a required key, or whose required
        value is unusable, is not yielded: what needs it is skipped)."""
        for i, entry in enumerate(raw):
            here = f"{where}[{i}]"
            if not isinstance(entry, dict):
                problems.append(f"{here}: {entry!r} must be {self.shape}")
                continue
            problems.extend(self.problems(here, entry))
            usable = self.usable(entry)
            if all(k in usable for k in self.required):
                yield here, entry


def positive_time(x) -> bool:
    return math.isfinite(x) and x > 0


def tolerance_range(rtols) -> bool:
    """[loosest, tightest]: two positive tolerances, the loosest first."""
    return len(rtols) == 2 and all(isinstance(r, NUMBER) and not isinstance(r, bool) and r > 0
                                   for r in rtols) and rtols[0] > rtols[1]


#: the most communication points (stop_time / step) one run may have: a run records a row at
#: each, and the longest scene of the repository has 2e4; past this a step is a slip (1e-9 s
#: for 1e-3 s), and fmpy would work for days or fill the memory before printing anything
MAX_POINTS = 10_000_000


def point_count_problem(where: str, key: str, step: float, stop_time: float) -> str | None:
    """Why a run of ``stop_time`` with this communication step has too many points to run
    (past :data:`MAX_POINTS`), with the step that would do; or None."""
    count = stop_time / step
    if count <= MAX_POINTS:
        return None
    # 1e308 / 1e-300 overflows: the count is then said by its decades
    said = f"{count:.3g}" if math.isfinite(count) else \
        f"1e+{math.log10(stop_time) - math.log10(step):.0f}"
    return (f"{where}: key `{key}` = {step!r} makes stop_time / step = {said} communication "
            f"points, past the limit of {MAX_POINTS:,} (one recorded row each); choose a "
            f"step of at least {stop_time / MAX_POINTS:.3g} s")


#: a [[variants]] entry
VARIANT = Table((
    Key("name", str, "the run's name (unique in the scene)"),
    Key("parameters", dict, "start values, added to the scene's"),
    Key("checks", list, "bounds of this variant, added to the scene's"),
    Key("effects", list, "the physical effects of this variant (else the scene's)"),
    Key("expect_failure", str, "this variant is expected to fail with this text"),
), shape="a table with `name` and `parameters`")

#: a [[checks]] entry: bounds (min, max) or a target with a tolerance
CHECK = Table((
    Key("output", str, "the recorded output checked", required=True),
    Key("over", str, "all rows or the final one", valid=lambda x: x in ("all", "final"),
        expected="'all' or 'final'", default="all"),
    Key("min", NUMBER, "the smallest value allowed"),
    Key("max", NUMBER, "the largest value allowed"),
    Key("target", (int, float, str), "a number, or 'initial' (the first value)",
        valid=lambda x: not isinstance(x, str) or x == "initial",
        expected="a number or 'initial'"),
    Key("tolerance", NUMBER, "how far from the target"),
    Key("relative", bool, "|x / target - 1| <= tolerance (else |x - target|)",
        default=False),
), shape='a table like {output = "f1", max = 1.0}')

#: a [[plots]] entry: outputs against time, or (x, y) a path: y[i] against x[i]
PLOT = Table((
    Key("name", str, "the figure's file name (without .png)", required=True),
    Key("outputs", list, "the outputs drawn against time"),
    Key("log", bool, "a log axis of the absolute value"),
    Key("title", str, "the figure's title"),
    Key("x", list, "a path's abscissae (outputs)"),
    Key("y", list, "a path's ordinates (outputs, as many as x)"),
), shape='a table like {name = "ends", outputs = ["z0"]}')

#: the [study] table (cvfmu.scenes.study: its defaults and checks are StudySpec's there)
STUDY = Table((
    Key("methods", list, "the methods compared"),
    Key("integrators", list, "the integrators compared"),
    Key("rtols", list, "the tolerances of every method x integrator"),
    Key("atol_per_rtol", NUMBER, "atol = rtol * this"),
    Key("compare", list, "the outputs compared with the reference"),
    Key("reference", dict, "the reference run's integrator, rtol and method"),
    Key("energy_balance", dict, "E - E0 - W + removed energy: {energy, work}"),
    Key("published", dict, "published end values of outputs, at stop_time"),
    Key("step", NUMBER, "the communication step of every point [s] (default the scene's)"),
))

#: the [tune] table (cvfmu.scenes.tune): targets as "measure <= bound", the search space
TUNE = Table((
    Key("targets", list, "the bounds, 'err_f1 <= 1e-13'", default=[]),
    Key("methods", list, "the methods searched (default: the FMU's choices)"),
    Key("integrators", list, "the integrators searched (default: the FMU's choices)"),
    Key("rtols", list, "the tolerance range, loosest first", valid=tolerance_range,
        expected="[loosest, tightest], two positive tolerances, the loosest first",
        default=[1e-4, 1e-13]),
    Key("resolution", NUMBER, "how close the search brackets the boundary [decades]",
        valid=lambda x: 0 < x <= 1,
        expected="in (0, 1] decades (how close the search brackets the boundary)",
        default=0.1),
))

#: the scene itself (the top level of its file)
SCENE = Table((
    Key("description", str, "what the scene is; shown in the report"),
    Key("fmu", str, "the FMU: a name in the folder of built FMUs, or a path from the scene",
        required=True),
    Key("stop_time", NUMBER, "the end of every run [s]", required=True, valid=positive_time,
        expected="a positive time in s"),
    Key("step", NUMBER, "the communication step [s]", required=True, valid=positive_time,
        expected="a positive time in s"),
    Key("outputs", list, "the outputs (or inputs) to record", required=True),
    Key("parameters", dict, "start values for every variant", holds="parameter"),
    Key("inputs", dict, "each input: a number, {time, values} or a CSV file", holds="input"),
    Key("sweep", dict, "one variant per combination of the listed values", holds="parameter"),
    Key("variants", list, "the runs, each a [[variants]] table", holds=VARIANT),
    Key("checks", list, "bounds every variant must meet, each a [[checks]] table",
        holds=CHECK),
    Key("invariants", dict, "outputs that should stay constant: a target or 'initial'",
        holds="recorded"),
    Key("paper", dict, "printed values per variant, for the report", holds="variant"),
    Key("plots", list, "extra figures, each a [[plots]] table", holds=PLOT),
    Key("effects", list, "the physical effects to simulate; the others are off"),
    Key("study", dict, "the work-precision study of the scene (cvfmu.scenes.study)",
        holds=STUDY),
    Key("tune", dict, "the targets and search space of cvfmu tune (a [tune] table)",
        holds=TUNE),
    Key("expect_failure", str, "the run is expected to fail with a message containing this"),
))

#: the words of ``Key.holds`` for tables whose keys are names the scene's FMU (or the scene)
#: gives: a caller of :func:`misplaced` passes the names of each it knows
HELD_NAMES = {"parameter": "the FMU's parameters", "input": "the FMU's inputs",
              "recorded": "the FMU's outputs and inputs", "variant": "the scene's variants"}

#: every table of a scene file, by the heading that documents it in docs/scenarios.md
DOCUMENTED = {"Every key": SCENE, "The keys of a variant": VARIANT,
              "The keys of a check": CHECK, "The keys of a plot": PLOT}


def misplaced(where: str, raw: dict, names: dict[str, set[str]]) -> tuple[list[str], dict]:
    """The scene's own keys written inside one of its tables: TOML puts a key written after
    `[invariants]` in that table. A key of :data:`SCENE` is misplaced in a table that cannot
    hold it: not one of the table's own keys (a table of the schema), nor among ``names`` of
    the kind it holds (:data:`HELD_NAMES`; a table of a kind not in ``names`` is not looked
    at: an FMU may have a parameter `outputs`). Returns (one line each, saying where the key
    belongs; ``raw`` without those keys, so that no other check reads them again)."""
    problems, kept = [], dict(raw)
    for key in SCENE:
        value = raw.get(key.name)
        holds = key.holds
        if not isinstance(value, key.types) or holds is None or \
                not (isinstance(holds, Table) or holds in names):
            continue
        allowed = set(holds.names if isinstance(holds, Table) else names[holds])
        entries = value if key.types is list else [value]
        cleaned = []
        for i, entry in enumerate(entries):
            if not isinstance(entry, dict):
                cleaned.append(entry)
                continue
            here = f"{where}: {key.name}" + (f"[{i}]" if key.types is list else "")
            wrong = [k for k in entry if k in SCENE.names and k not in allowed]
            problems += [f"{here}: key `{k}` = {entry[k]!r} is a key of the scene, not of "
                         f"{key.heading}; did you mean to put `{k}` before {key.heading}?"
                         for k in wrong]
            cleaned.append({k: v for k, v in entry.items() if k not in wrong})
        kept[key.name] = cleaned if key.types is list else cleaned[0]
    return problems, kept
