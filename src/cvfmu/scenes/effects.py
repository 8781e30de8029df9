"""The physical effects an FMU declares, and the start values that choose some of them."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..fmi import annotation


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
