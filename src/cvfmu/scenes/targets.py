"""Targets of a tuning, ``"err_KE <= 1e-8"``, and the checks of its search space.

A target bounds one measure of a study's run (:mod:`.study`): an error from above, or the
correct digits ``mescd`` from below. The [tune] table (:data:`.schema.TUNE`) names the
targets and the space searched; :func:`space_problems` finds every problem of it, one line
each, for a scene's tuning and for a chain component's alike.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re

from ..fmi import annotation
from .measures import measure_names
from .schema import TUNE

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


def tune_problems(s, table: dict) -> list[str]:
    """Every problem of a scene's [tune] table (and of targets given on the command line,
    merged in it), one line each: :func:`space_problems` against the scene's measures and
    its FMU's choices."""
    return space_problems(f"{s.path}: tune", table, measure_names(s),
                          annotation.read(s.fmu)["choices"], s.fmu.name)


def space_problems(where: str, table: dict, known: list[str], choices: dict,
                   fmu_name: str, of: str = "a study of this scene") -> list[str]:
    """The problems of any tuning's space (a scene's, a chain's component's): unknown keys,
    wrong types and ranges (:data:`.schema.TUNE`), targets that do not parse or name no
    measure of ``known`` (with the likely spelling), a method or integrator not among the
    FMU's ``choices``."""
    problems = TUNE.problems(where, table)
    good = TUNE.usable(table)
    problems += target_problems(where, good.get("targets", []), known, of)
    if "targets" in good and not good["targets"]:
        problems.append(f"{where}: key `targets` is empty: name at least one, such as "
                        f"'{known[0]} <= 1e-10'")
    for key, option in (("methods", "method"), ("integrators", "integrator")):
        values = good.get(key)
        if values is None:
            continue
        allowed = choices.get(option, [])
        unknown = [x for x in values if allowed and x not in allowed]
        if not values or unknown:
            problems.append(f"{where}: key `{key}` = {values!r}: {fmu_name}'s {option} "
                            f"choices are {', '.join(allowed)}")
    return problems


def target_problems(where: str, texts: list, known: list[str],
                    of: str = "a study of this scene") -> list[str]:
    """Targets that do not parse or name no measure of ``known`` (the measures ``of`` a
    run, in words), with the likely spelling, one line each."""
    problems = []
    for text in texts:
        try:
            target = parse_target(text)
        except ValueError as exc:
            problems.append(f"{where}: key `targets`: {exc}")
            continue
        if target.measure not in known:
            close = difflib.get_close_matches(target.measure, known, n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"the measures are {', '.join(known)}"
            problems.append(f"{where}: key `targets`: {text!r} names no measure of {of}; "
                            f"{hint}")
        elif (target.op == ">=") != (target.measure == "mescd"):
            form = "mescd >= digits" if target.measure == "mescd" else \
                f"{target.measure} <= bound"
            problems.append(f"{where}: key `targets`: {text!r} must read {form}")
        elif target.op == "<=" and target.bound <= 0:
            problems.append(f"{where}: key `targets`: {text!r}: the bound must be positive "
                            f"(an error's largest allowed value)")
    return problems
