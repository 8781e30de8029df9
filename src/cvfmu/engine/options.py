"""Options declared once, as data, by what uses them.

An :class:`Option` is one setting: its name, type, default, range or choices, unit and
meaning. The simulation declares the choice of method and integrator
(:data:`cvfmu.engine.simulation.SIMULATION_OPTIONS`), the integrators their tolerances
(:data:`cvfmu.engine.integrators.INTEGRATOR_OPTIONS`), each method its own (``options`` of a
:class:`cvfmu.engine.methods.Method`). :class:`cvfmu.Options`, the FMU's variables, the
checks, the guide's tables and the native FMU's variable table are all read from these
declarations, so a new option of one method is declared in that method alone.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError
from . import requirements


@dataclasses.dataclass(frozen=True)
class Option:
    """One option of the simulation, of an integrator or of a method.

    ``positive``: a finite number > 0 (its range in a model description starts at 0, as FMI
    bounds are inclusive). ``choices``: the values a string option takes. ``per_constraint``:
    one value per constraint V_k (the FMU has one variable ``<name><k>`` per constraint; the
    API takes a number for all or a list). ``exclusive``: refused, when set, with any other
    method than the one that declares it.
    """

    name: str
    kind: type
    default: object
    description: str
    unit: str = ""
    positive: bool = False
    choices: tuple | None = None
    per_constraint: bool = False
    exclusive: bool = False

    @property
    def minimum(self):
        return 0.0 if self.positive else None

    def check(self, value):
        """The value, checked (a ParameterError names the option, the value and what is
        allowed); per-constraint values are checked where the number of constraints is
        known (:func:`cvfmu.engine.methods.gains`)."""
        if self.choices is not None and value not in self.choices:
            raise ParameterError(requirements.refusal(
                "option", self.name, requirements.requirement(str, choices=self.choices), value))
        if self.positive:
            return positive_finite(self.name, value)
        return value


def positive_finite(name: str, value) -> float:
    """``value`` as a float, if it is a positive finite number; else a ParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
            or not math.isfinite(value) or not value > 0:
        raise ParameterError(requirements.refusal(
            "option", name, requirements.requirement(float, positive=True), value))
    return float(value)

