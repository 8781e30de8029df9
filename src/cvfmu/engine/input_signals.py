"""An input of the Python API as a function of time, from any of the forms a user has at hand.

``inputs={"torque": ...}`` of :func:`cvfmu.simulate` takes a number (held), the path of a CSV
file (header ``time,<input>``, comma separated, linearly interpolated, held beyond its ends: the
scenario files' convention), a ``(time, values)`` pair of sequences, or a function of time.
Like an FMU host, the simulation samples each input at the start of every output interval and
holds it over that interval. A scene's ``[inputs]`` read their tables with the same
:func:`csv_columns` and :func:`checked_table`, so both refuse the same files with the same words.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import ParameterError

FORMS = ("a number, a CSV file path (columns time,<input>), a (time, values) pair of "
         "sequences, or a function of time")


def input_function(name: str, spec) -> tuple[Callable[[float], float], bool]:
    """(the input as a function of time, whether it is constant)."""
    if isinstance(spec, (int, float, np.number)) and not isinstance(spec, bool):
        value = float(spec)
        return (lambda t: value), True
    if isinstance(spec, (str, Path)):
        return _table(name, *csv_columns(name, Path(spec))), False
    if callable(spec):
        return _checked_call(name, spec), False
    if isinstance(spec, (tuple, list)) and len(spec) == 2:
        return _table(name, spec[0], spec[1]), False
    raise ParameterError(f"input `{name}` must be {FORMS}; got {type(spec).__name__} "
                         f"{spec!r:.60}")


def csv_columns(name: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) of input ``name`` from a CSV file with the header ``time,<name>``."""
    if not path.is_file():
        raise ParameterError(f"input `{name}`: no CSV file {path}")
    try:
        data = np.genfromtxt(path, delimiter=",", names=True)
    except ValueError as exc:  # numpy's message lists every bad line: keep the first
        first = next((line.strip() for line in str(exc).splitlines() if "Line #" in line),
                     str(exc).splitlines()[0])
        raise ParameterError(f"input `{name}`: {path} is not a CSV table: its first line must "
                             f"be the header time,{name} and every other line hold one number "
                             f"per column ({first})") from None
    if data.dtype.names is None or "time" not in data.dtype.names \
            or name not in data.dtype.names:
        raise ParameterError(f"input `{name}`: {path} needs the columns time and {name} in "
                             f"its header, found {', '.join(data.dtype.names or ())}")
    return checked_table(name, np.atleast_1d(data["time"]), np.atleast_1d(data[name]),
                         source=path)


def checked_table(name: str, times, values, source=None) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) as float arrays, refused unless of one length, finite and in time order
    (``source``: the file they came from, named in the refusal)."""
    where = f"input `{name}`" + (f" ({source})" if source is not None else "")
    try:
        t, x = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{where}: the (time, values) table must hold numbers")
    if t.ndim != 1 or t.shape != x.shape or t.size < 1:
        raise ParameterError(f"{where}: time and values must be sequences of the same "
                             f"length, got {t.shape} and {x.shape}")
    bad = ~(np.isfinite(t) & np.isfinite(x))
    bad[1:] |= np.diff(t) < 0
    if np.any(bad):
        row = int(np.argmax(bad))
        line = f", line {row + 2} of the file" if source is not None else ""  # after the header
        raise ParameterError(f"{where}: time must be finite and non-decreasing and the "
                             f"values finite; row {row + 1} of the table{line} (time "
                             f"{float(t[row])!r}, value {float(x[row])!r}) is not")
    return t, x


def _table(name: str, times, values) -> Callable[[float], float]:
    t, x = checked_table(name, times, values)
    return lambda time: float(np.interp(time, t, x))


def _checked_call(name: str, function) -> Callable[[float], float]:
    def value(t: float) -> float:
        try:
            x = float(function(t))
        except Exception as exc:  # noqa: BLE001 - the user's function: say whose it is
            raise ParameterError(f"input `{name}`: the function raised at t = {t:g} s: "
                                 f"{type(exc).__name__}: {exc}") from None
        if not math.isfinite(x):
            raise ParameterError(f"input `{name}`: the function gave {x!r} at t = {t:g} s")
        return x

    return value
