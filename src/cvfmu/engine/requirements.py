"""What a value must be, in words: one phrase per declaration, one refusal text.

A parameter, an option, a start value or an input declares what it accepts (a number that is
finite, positive, or within bounds; a string among choices). The phrase that says so is made
here, once: the engine's checks use it, the Python FMUs refuse a bad value with it when it is
set, and a native FMU's variable table carries it as text (cvfmu.native.build), so that every
FMU says the same words about the same value: ``parameter `lA` must be positive [m], got -1``.
Numbers are written with C's ``%.15g`` (Python's ``.15g`` is the same format), so that the C
runtime prints them alike.
"""
from __future__ import annotations

import math

#: how a number is written in a refusal, in Python and in the C runtime
NUMBER_FORMAT = ".15g"


def number_text(value) -> str:
    """A value as a refusal writes it: a number in %.15g, a string in single quotes."""
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return format(float(value), NUMBER_FORMAT)
    return repr(value)


def requirement(kind: type, *, unit: str = "", positive: bool = False, minimum=None,
                maximum=None, choices=None) -> str | None:
    """The phrase after "must be" for a value of this declaration (None: anything goes)."""
    if choices:
        return f"one of {', '.join(choices)}"
    if kind is not float:
        return None
    in_unit = f" [{unit}]" if unit and unit != "1" else ""
    if positive and maximum is not None:
        return f"in (0, {number_text(maximum)}]{in_unit}"
    if positive:
        return f"positive{in_unit}"
    if minimum is not None and maximum is not None:
        return f"in [{number_text(minimum)}, {number_text(maximum)}]{in_unit}"
    if minimum is not None:
        return f">= {number_text(minimum)}{in_unit}"
    if maximum is not None:
        return f"<= {number_text(maximum)}{in_unit}"
    return "finite"


def accepts(kind: type, value, *, unit: str = "", positive: bool = False, minimum=None,
            maximum=None, choices=None) -> bool:
    """Whether ``value`` meets the declaration :func:`requirement` describes (``unit`` is
    taken, and not read, so that one declaration serves both)."""
    if choices:
        return value in choices
    if kind is not float:
        return True
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if not math.isfinite(value) or (positive and not value > 0):
        return False
    return (minimum is None or positive or value >= minimum) and \
        (maximum is None or value <= maximum)


def refusal(role: str, name: str, phrase: str, value) -> str:
    """The one text of a refused value: ``<role> `<name>` must be <phrase>, got <value>``."""
    return f"{role} `{name}` must be {phrase}, got {number_text(value)}"
