"""The FMU's interface, declared once: one :class:`Variable` per FMU variable.

:func:`mechanism_interface` builds the table of a mechanism's FMU from the mechanism (its
parameters, signals, violation measures and effects) and from the options the methods and
integrators declare (:mod:`cvfmu.engine.options`); :func:`partner_interface` that of a
partner block. Everything that speaks of an FMU's variables reads this table: the bindings
register it (:mod:`.fmi2`, :mod:`.fmi3`), the model-description writer prints it
(:mod:`.description`), the native build prints its C variable table from it
(:mod:`cvfmu.native.build`), and the documentation page shows what those wrote.

A variable's ``meaning`` says what it is, so no one guesses it from its name:
``("parameter", i)`` the i-th field of the parameter dataclass, ``("effect", i)`` the i-th
effect switch among them, ``("option", name)`` an option, ``("gain", name, k)`` a
per-constraint option for the k-th violation measure, ``("start", "q"|"u", i)`` a start
value, ``("input", i)``, ``("coordinate", i)``, ``("speed", i)``, ``("violation", k)``,
``("output", i)`` an extra output, ``("quadrature", i)``, ``("counter", name)``.
"""
from __future__ import annotations

import dataclasses
import sys

import numpy as np

from ..engine.integrators import INTEGRATOR_OPTIONS
from ..engine.methods import method_options
from ..engine.model import effects
from ..engine import requirements
from ..engine.options import Option
from ..engine.simulation import COUNTERS, SIMULATION_OPTIONS, make_parameters
from ..errors import ParameterError

PARAMETER, INPUT, OUTPUT = "parameter", "input", "output"

#: SI base-unit exponents of the units cvfmu's FMUs use (FMI <BaseUnit>); "1" is unitless.
#: One unit per quantity: energy is "J", torque "N.m" (same base units, another quantity).
BASE_UNITS = {
    "1": {}, "s": {"s": 1}, "m": {"m": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "1/s": {"s": -1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
    "N.m2": {"kg": 1, "m": 3, "s": -2}, "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1}, "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "kg.m2": {"kg": 1, "m": 2},
    "kg/m": {"kg": 1, "m": -1},
}

#: the FMU's own option (not the engine's): which outputs to compute
OUTPUTS_OPTION = Option("outputs", str, "", "outputs to compute, separated by spaces or commas "
                                            "(empty: all); the others are not computed and "
                                            "read 0")
#: the arrays of an FMI 3.0 mechanism FMU, over the scalars of each group (a model's variable
#: may not take their names; the other fixed names clash as duplicates in the table)
FMU_ARRAYS = ("q", "u", "q_0", "u_0")


@dataclasses.dataclass(frozen=True)
class Variable:
    """One FMU variable as every binding registers it and every writer prints it.

    ``group`` ("q" or "u") marks the coordinates and speeds and their start values, which
    FMI 3.0 also carries as the arrays ``q``, ``u``, ``q_0`` and ``u_0``. ``minimum`` and
    ``maximum`` are the range a model description states (None: open); ``choices`` the
    values a string option takes.
    """

    name: str
    kind: type          # float, int, bool or str
    default: object
    description: str
    unit: str
    causality: str      # PARAMETER, INPUT or OUTPUT
    meaning: tuple
    group: str | None = None
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False  # the minimum 0 itself is refused
    choices: tuple | None = None

    @property
    def requirement(self) -> str | None:
        """What a value set to this variable must be, in words (None: any value goes);
        both runtimes refuse a value that fails it, with :meth:`refusal`'s text."""
        if self.causality == OUTPUT:
            return None
        return requirements.requirement(self.kind, **self._declared())

    def refusal(self, value) -> str | None:
        """The text refusing ``value`` (None where it is accepted)."""
        if self.causality == OUTPUT or requirements.accepts(self.kind, value, **self._declared()):
            return None
        return requirements.refusal(self.causality, self.name, self.requirement, value)

    def _declared(self) -> dict:
        return dict(unit=self.unit, positive=self.positive, minimum=self.minimum,
                    maximum=self.maximum, choices=self.choices)


def choices_description(label: str, choices) -> str:
    """The description of a string option with a fixed set of values, ``label: a, b, c``
    (written for people; the choices as data go in the cvfmu annotation)."""
    return f"{label}: {', '.join(choices)}"


def describe(cls) -> str:
    """One line about a mechanism or partner class: its docstring's or its module's."""
    doc = cls.__doc__ or getattr(sys.modules.get(cls.__module__), "__doc__", None) or cls.name
    return doc.strip().splitlines()[0]


def _kind(meta) -> type:
    return bool if meta.get("boolean") else int if meta.get("integer") else float


def _parameter_rows(parameters_class) -> list[Variable]:
    """One FMI parameter per field of a parameter dataclass, with its unit and range (a
    positive one has min 0: FMI's bounds are inclusive, the value 0 itself is refused)."""
    rows, count = [], {"parameter": 0, "effect": 0}
    for field in dataclasses.fields(parameters_class):
        meta = field.metadata
        unit = f" [{meta['unit']}]" if meta["unit"] else ""
        minimum = meta.get("minimum")
        if meta.get("positive") and minimum is None:
            minimum = 0.0
        what = "effect" if meta.get("effect") else "parameter"
        meaning, count[what] = (what, count[what]), count[what] + 1
        rows.append(Variable(field.name, _kind(meta), field.default, meta["description"] + unit,
                             meta["unit"], PARAMETER, meaning, minimum=minimum,
                             maximum=meta.get("maximum"), positive=bool(meta.get("positive"))))
    return rows


def _option_row(option: Option, default=None) -> Variable:
    default = option.default if default is None else default
    return Variable(option.name, option.kind, default,
                    choices_description(option.description, option.choices)
                    if option.choices else option.description, option.unit, PARAMETER,
                    ("option", option.name), minimum=option.minimum, positive=option.positive,
                    choices=option.choices)


def with_choices(v: Variable, choices) -> Variable:
    """The row of the choice option ``v`` offering only ``choices`` (a native FMU's), printed
    again from its declaration."""
    option = next(o for o in SIMULATION_OPTIONS if o.name == v.meaning[1])
    return _option_row(dataclasses.replace(option, choices=tuple(choices)), v.default)


def option_rows() -> list[Variable]:
    """The options every mechanism FMU has, in their FMU order: the method and the methods'
    own scalar options, the integrator and its options, the outputs, the bounds on the work
    of one step."""
    by_name = {o.name: o for o in SIMULATION_OPTIONS}
    scalars = [o for _, o in method_options().values() if not o.per_constraint]
    return ([_option_row(by_name["method"])] + [_option_row(o) for o in scalars]
            + [_option_row(by_name["integrator"])]
            + [_option_row(o) for o in INTEGRATOR_OPTIONS] + [_option_row(OUTPUTS_OPTION)]
            + [_option_row(by_name[name]) for name in ("max_steps", "max_steps_per_second")])


def _signal_rows(signals, causality, kind, group=None) -> list[Variable]:
    return [Variable(s.name, float, s.start, f"{s.description} [{s.unit}]", s.unit, causality,
                     (kind, i), group, s.minimum, s.maximum) for i, s in enumerate(signals)]


def _counter(name, kind, description, unit="") -> Variable:
    return Variable(name, kind, kind(0), description, unit, OUTPUT, ("counter", name))


REFUSALS = _counter("n_refused", int, "communication steps refused or failed so far (for "
                                      "hosts that do not act on the FMI status)")


def mechanism_interface(cls, probe) -> list[Variable]:
    """Every variable of a mechanism's FMU, in value-reference order; ``probe`` is the
    mechanism with every effect on, which has every variable any configuration can have."""
    rows = _parameter_rows(cls.Parameters) + option_rows()
    per_constraint = [o for _, o in method_options().values() if o.per_constraint]
    for k, v in enumerate(probe.violations):
        rows += [Variable(f"{o.name}{v.number}", o.kind, o.default,
                          f"{o.description} for {v.name} [{o.unit}]", o.unit, PARAMETER,
                          ("gain", o.name, k)) for o in per_constraint]
    for group, signals in (("q", probe.coordinates), ("u", probe.speeds)):
        rows += [Variable(f"{s.name}_0", float, s.start, f"start value of {s.name}: "
                          f"{s.description}", s.unit, PARAMETER, ("start", group, i), group)
                 for i, s in enumerate(signals)]
    start = next(o for o in SIMULATION_OPTIONS if o.name == "consistent_start")
    rows.append(dataclasses.replace(_option_row(start, cls.consistent_start_default),
                                    description="complete the dependent q and u from the "
                                                "independent ones"))
    rows += _signal_rows(cls.inputs, INPUT, "input")
    rows += (_signal_rows(probe.coordinates, OUTPUT, "coordinate", "q")
             + _signal_rows(probe.speeds, OUTPUT, "speed", "u"))
    rows += (_signal_rows(probe.violations, OUTPUT, "violation")
             + _signal_rows(probe.extra_outputs, OUTPUT, "output")
             + _signal_rows(probe.quadratures, OUTPUT, "quadrature"))
    rows += [_counter(name, *spec) for name, spec in COUNTERS.items()] + [REFUSALS]
    q0 = np.array([s.start for s in probe.coordinates])
    u0 = np.array([s.start for s in probe.speeds])
    if probe.terminal_event(0.0, q0, u0, probe.input_start()) is not None:
        rows += [_counter("stopped", bool, "the motion has reached its end event"),
                 _counter("t_event", float, "time of the end event [s] (0 before it)", "s")]
    _refuse_clashes(probe.name, rows)
    return rows


def partner_interface(cls) -> list[Variable]:
    rows = (_parameter_rows(cls.Parameters) + _signal_rows(cls.inputs, INPUT, "input")
            + _signal_rows(cls.outputs, OUTPUT, "output") + [REFUSALS])
    _refuse_clashes(cls.name, rows)
    return rows


def _refuse_clashes(name: str, rows) -> None:
    seen = set()
    for row in rows:
        if row.name in seen or row.name in FMU_ARRAYS:
            raise ParameterError(f"{name!r}: the name {row.name!r} clashes with the FMU "
                                 f"variable {row.name!r} that every cvfmu FMU has")
        seen.add(row.name)


@dataclasses.dataclass(frozen=True)
class Interface:
    """An FMU's interface: its variables in value-reference order, and what the cvfmu
    annotation says beyond them (effects: effect -> its switch parameter; violation
    measures)."""

    variables: tuple[Variable, ...]
    description: str
    effects: dict = dataclasses.field(default_factory=dict)
    violations: tuple = ()

    def choices(self) -> dict[str, tuple]:
        """variable name -> its choices, for the string options that have them."""
        return {v.name: v.choices for v in self.variables if v.choices}

    def units(self) -> dict[str, str]:
        return {v.name: v.unit for v in self.variables}


def probe(cls):
    """The mechanism ``cls`` with every effect on: it has every variable any configuration
    of its parameters can have."""
    switches = {f.name: True for f in dataclasses.fields(cls.Parameters)
                if f.metadata.get("effect") and f.metadata.get("boolean")}
    return cls(make_parameters(cls.Parameters, switches))


def of_mechanism(cls) -> Interface:
    """The interface of a mechanism class's FMU."""
    full = probe(cls)
    return Interface(tuple(mechanism_interface(cls, full)), describe(cls), effects(cls.Parameters),
                     tuple(full.violations))


def of_partner(cls) -> Interface:
    """The interface of a partner block's FMU."""
    return Interface(tuple(partner_interface(cls)), describe(cls))
