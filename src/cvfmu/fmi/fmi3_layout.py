"""The variables of an FMI 3.0 FMU, derived once from its interface table
(:mod:`cvfmu.fmi.interface`) for the Python binding (:mod:`cvfmu.fmi.fmi3`, through
pythonfmu3), the one FMI 3.0 description writer (:mod:`cvfmu.fmi.description`) and the
native C table (:mod:`cvfmu.native.fmi3`) alike.

They are the interface table's variables with three differences FMI 3.0 allows or requires:
the independent variable ``time`` first; the start values of each group (the coordinates,
the speeds) as one array, ``q_0`` and ``u_0``, in place of the scalars ``<q>_0``/``<u>_0``;
the coordinates and speeds also as the array outputs ``q`` and ``u``. Each array reads and
writes the scalar rows of the table, so what is behind both FMI versions is one.
"""
from __future__ import annotations

import dataclasses

from .interface import OUTPUT, PARAMETER


@dataclasses.dataclass(frozen=True)
class Fmi3Variable:
    """One FMI 3.0 variable over ``rows`` of the interface table (none: the time)."""

    name: str
    kind: type
    causality: str
    description: str
    unit: str
    rows: tuple
    start: object = None     # a scalar, a tuple for an array, None for an output
    array: bool = False
    minimum: float | None = None
    maximum: float | None = None


def variables(table) -> list[Fmi3Variable]:
    """The FMI 3.0 variables of an interface table, in value-reference order."""
    rows = list(table.variables)
    found = [Fmi3Variable("time", float, "independent", "simulation time [s]", "s", ())]

    def array(name, group, role):
        members = [i for i, v in enumerate(rows) if v.group == group and v.causality == role]
        units = {rows[i].unit for i in members}
        what = "start values of " if role == PARAMETER else ""
        return Fmi3Variable(
            name, float, role,
            f"{what}{', '.join(rows[i].name.removesuffix('_0') for i in members)} as one "
            f"array", units.pop() if len(units) == 1 and "" not in units else "",
            tuple(members), None if role == OUTPUT else tuple(rows[i].default for i in members),
            array=True)

    for i, v in enumerate(rows):
        if v.group is None or v.causality != PARAMETER:
            found.append(Fmi3Variable(v.name, v.kind, v.causality, v.description, v.unit, (i,),
                                      None if v.causality == OUTPUT else v.default,
                                      minimum=v.minimum, maximum=v.maximum))
        elif i == min(k for k, w in enumerate(rows) if w.group == v.group
                      and w.causality == PARAMETER):
            found.append(array(f"{v.group}_0", v.group, PARAMETER))
    for group in ("q", "u"):
        if any(v.group == group and v.causality == OUTPUT for v in rows):
            found.append(array(group, group, OUTPUT))
    return found
