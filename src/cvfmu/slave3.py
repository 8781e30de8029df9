"""FMI 3.0 co-simulation slaves (pythonfmu3) from the same FMU logic as the FMI 2.0 ones.

:mod:`cvfmu.fmu_core` does the work; this module maps it onto pythonfmu3. The variables are
those of the FMI 2.0 FMUs, with three differences FMI 3.0 allows or requires:

* a ``time`` variable (causality independent), which FMI 3.0 requires;
* start values as arrays, ``q_0`` and ``u_0``, in place of the scalars ``<q>_0``/``<u>_0``;
* the coordinates and speeds also as the array outputs ``q`` and ``u``.

Array setters are cvfmu's own (:func:`_array_setter`): pythonfmu3 0.3.4's default array
setter calls ``np.reshape(v, newshape=...)``, a keyword numpy 2.4 removed, so setting an
array start value through it fails with a fatal status.
"""
from __future__ import annotations

import numpy as np
from pythonfmu3 import (Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Status,
                        Fmi3Variability, Float64, Int32, String, Unit)

from .fmu_core import INPUT, OUTPUT, PARAMETER, MechanismCore, PartnerCore
from .slave import _balance_entry_module_refcount

TYPES = {float: Float64, int: Int32, bool: Boolean, str: String}


def _array_setter(values: dict, name: str, size: int):
    """Store an array variable as a list of ``size`` floats (no np.reshape(newshape=))."""
    def set_array(value):
        values[name] = [float(v) for v in np.asarray(value, dtype=float).reshape(size)]
    return set_array


class Fmi3Binding(Fmi3Slave):
    """Declares cvfmu's variables and log messages through pythonfmu3."""

    author = "cvfmu"
    license = "MIT"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author, self.license = type(self).author, type(self).license
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time [s]", unit="s",
                                       getter=lambda: self.current_time()))
        self._setup()
        self.register_units([Unit(u) for u in sorted({u for u in self.unit_of.values() if u}
                                                     | {"s"})])

    def _roles(self, kind, role):
        if role == OUTPUT:
            return Fmi3Causality.output, (Fmi3Variability.continuous if kind is float
                                          else Fmi3Variability.discrete)
        if role == INPUT:
            return Fmi3Causality.input, Fmi3Variability.continuous
        return Fmi3Causality.parameter, Fmi3Variability.fixed

    def declare(self, name, kind, default, description, unit, role, setter=None):
        causality, variability = self._roles(kind, role)
        extra = {"unit": unit} if kind is float and unit else {}
        # outputs are "calculated" in FMI 3.0 and carry no start value
        self.register_variable(TYPES[kind](name, causality=causality, variability=variability,
                                           description=description,
                                           start=None if role == OUTPUT else default,
                                           setter=setter, **extra,
                                           getter=lambda name=name: self.values[name]))

    def declare_array(self, name, defaults, description, unit, role):
        """A Float64 array variable of len(defaults) entries."""
        causality, variability = self._roles(float, role)
        self.values[name] = [float(v) for v in defaults]
        self.unit_of[name] = unit
        setter = None if role == OUTPUT else _array_setter(self.values, name, len(defaults))
        extra = {"unit": unit} if unit else {}
        self.register_variable(Float64(name, causality=causality, variability=variability,
                                       description=description,
                                       start=None if role == OUTPUT else list(defaults),
                                       dimensions=[Dimension(start=str(len(defaults)))],
                                       setter=setter, **extra,
                                       getter=lambda name=name: list(self.values[name])))

    def log_error(self, message):
        self.log(message, Fmi3Status.error)

    def log_warning(self, message):
        self.log(message, Fmi3Status.warning)



class MechanismSlave3(MechanismCore, Fmi3Binding):
    """FMI 3.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""

    def _arrays(self, suffix=""):
        """(array name, its signals) for q and u, where the mechanism has any."""
        probe = self.probe
        return [(name + suffix, signals) for name, signals
                in (("q", probe.coordinates), ("u", probe.speeds)) if signals]

    def _setup(self):
        super()._setup()
        for array, signals in self._arrays():
            self.declare_array(array, [s.start for s in signals],
                               f"{', '.join(s.name for s in signals)} as one array",
                               _common_unit(signals), OUTPUT)

    def _declare_start_values(self, probe):
        for array, signals in self._arrays("_0"):
            self.declare_array(array, [s.start for s in signals],
                               f"start values of {', '.join(s.name for s in signals)}",
                               _common_unit(signals), PARAMETER)

    def start_values(self, mech):
        present = {s.name for s in mech.coordinates + mech.speeds}
        return {s.name: value for array, signals in self._arrays("_0")
                for s, value in zip(signals, self.values[array]) if s.name in present}

    def _publish(self):
        super()._publish()
        for array, signals in self._arrays():
            self.values[array] = [float(self.values[s.name]) for s in signals]


class PartnerSlave3(PartnerCore, Fmi3Binding):
    """FMI 3.0 co-simulation slave for the partner block named by :attr:`partner`."""


def _common_unit(signals) -> str:
    units = {s.unit for s in signals}
    return units.pop() if len(units) == 1 else ""
