"""The keys of a scene file, declared once as data, and the check of a table against them.

Each table of a scene (the scene itself, a `[[variants]]` entry, a `[[checks]]` entry, a
`[[plots]]` entry, the `[tune]` table) is a :class:`Table` of :class:`Key` rows: the key's
name, its TOML types, whether it is required, its range or choices (a test of a value of the
right type, with what it asks for in words), its default and what it means. The guide's
tables (docs/scenarios.md, docs/tuning.md) document the same keys; tests/test_docs.py holds
the two to each other. :func:`Table.problems` reads every check of a table from its rows, so
each message names the place, the key, the value and what is expected, in one wording.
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
    Key("parameters", dict, "start values for every variant"),
    Key("inputs", dict, "each input: a number, {time, values} or a CSV file"),
    Key("sweep", dict, "one variant per combination of the listed values"),
    Key("variants", list, "the runs, each a [[variants]] table"),
    Key("checks", list, "bounds every variant must meet, each a [[checks]] table"),
    Key("invariants", dict, "outputs that should stay constant: a target or 'initial'"),
    Key("paper", dict, "printed values per variant, for the report"),
    Key("plots", list, "extra figures, each a [[plots]] table"),
    Key("effects", list, "the physical effects to simulate; the others are off"),
    Key("study", dict, "the work-precision study of the scene (cvfmu.scenes.study)"),
    Key("tune", dict, "the targets and search space of cvfmu tune (a [tune] table)"),
    Key("expect_failure", str, "the run is expected to fail with a message containing this"),
))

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

#: every table of a scene file, by the heading that documents it in docs/scenarios.md
DOCUMENTED = {"Every key": SCENE, "The keys of a variant": VARIANT,
              "The keys of a check": CHECK, "The keys of a plot": PLOT}
