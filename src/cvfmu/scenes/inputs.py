"""A scene's inputs as (time, values) tables: a constant, an inline table or a CSV file."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..engine import input_signals


def input_table(s, name: str, spec) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) of one input of a scene ``s``: :func:`signal_table` from its file's
    folder."""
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
