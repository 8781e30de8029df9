"""FMI 3.0 co-simulation slaves (pythonfmu3) from the same FMU logic as the FMI 2.0 ones.

:mod:`cvfmu.fmi.core` does the work; this module maps it onto pythonfmu3. The variables are
those of the FMI 2.0 FMUs, with three differences FMI 3.0 allows or requires:

* a ``time`` variable (causality independent), which FMI 3.0 requires;
* start values as arrays, ``q_0`` and ``u_0``, in place of the scalars ``<q>_0``/``<u>_0``;
* the coordinates and speeds also as the array outputs ``q`` and ``u``.

The arrays read and write the scalar values of the core, so the core is the same for both
FMI versions. Array setters are cvfmu's own: pythonfmu3 0.3.4's default array setter calls
``np.reshape(v, newshape=...)``, a keyword numpy 2.4 removed, so setting an array start value
through it fails with a fatal status.
"""
from __future__ import annotations

import numpy as np
from pythonfmu3 import (Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Status,
                        Fmi3Variability, Float64, Int32, String, Unit)

from .core import MechanismCore, PartnerCore
from .interface import BASE_UNITS, INPUT, OUTPUT, PARAMETER
from .fmi2 import CoreCalls, _balance_entry_module_refcount, _reset_interpreter_state_at_exit

TYPES = {float: Float64, int: Int32, bool: Boolean, str: String}
ROLES = {  # role -> kind -> (causality, variability)
    OUTPUT: lambda kind: (Fmi3Causality.output, Fmi3Variability.continuous if kind is float
                          else Fmi3Variability.discrete),
    INPUT: lambda kind: (Fmi3Causality.input, Fmi3Variability.continuous),
    PARAMETER: lambda kind: (Fmi3Causality.parameter, Fmi3Variability.fixed),
}
STATUSES = {"error": Fmi3Status.error, "warning": Fmi3Status.warning}


class Fmi3Binding(CoreCalls, Fmi3Slave):
    """Registers a core's variable table through pythonfmu3 and hands it the FMI calls."""

    author = "cvfmu"
    license = "BSD-3-Clause"
    STATUSES = STATUSES

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.resources:
            _reset_interpreter_state_at_exit(self.resources, self.modelName, "x86_64-linux")
        # pythonfmu3's __init__ sets these on the instance, hiding the entry class's values
        self.author, self.license = type(self).author, type(self).license
        self.default_experiment = getattr(type(self), "default_experiment", None)
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time [s]", unit="s",
                                       getter=lambda: self.core.current_time()))
        self.core = core = self.make_core(self.modelName, self._log)
        self.description = core.description
        for v in core.interface:
            if v.group is None or v.causality != PARAMETER:
                self._register_scalar(v)
            elif v is self._rows(v.group, PARAMETER)[0]:  # the start values as one array
                self._register_array(f"{v.group}_0", v.group, PARAMETER)
        for group in ("q", "u"):
            if self._rows(group, OUTPUT):
                self._register_array(group, group, OUTPUT)
        self.register_units([Unit(u, **BASE_UNITS.get(u, {}))
                             for u in sorted({u for u in core.units.values() if u} | {"s"})])

    def make_core(self, model_name, log):
        raise NotImplementedError  # MechanismSlave3 and PartnerSlave3 say which core

    def _register_scalar(self, v):
        causality, variability = ROLES[v.causality](v.kind)
        extra = {"unit": v.unit} if v.kind is float and v.unit else {}
        # outputs are "calculated" in FMI 3.0 and carry no start value
        self.register_variable(TYPES[v.kind](
            v.name, causality=causality, variability=variability, description=v.description,
            start=None if v.causality == OUTPUT else v.default, setter=self.core.setter(v),
            getter=lambda name=v.name: self.core.values[name], **extra))

    def _rows(self, group, role):
        return [v for v in self.core.interface if v.group == group and v.causality == role]

    def _register_array(self, name, group, role):
        """A Float64 array over the scalar rows of one group (q or u): it reads and writes
        those scalars, so the core sees the same values whatever the FMI version."""
        rows = self._rows(group, role)
        causality, variability = ROLES[role](float)
        units = {v.unit for v in rows}
        extra = {"unit": units.pop()} if len(units) == 1 and "" not in units else {}
        what = "start values of " if role == PARAMETER else ""
        self.register_variable(Float64(
            name, causality=causality, variability=variability,
            description=f"{what}{', '.join(v.name.removesuffix('_0') for v in rows)} as one "
                        f"array", start=None if role == OUTPUT else [v.default for v in rows],
            dimensions=[Dimension(start=str(len(rows)))],
            setter=None if role == OUTPUT else self._array_setter(rows), **extra,
            getter=lambda: [float(self.core.values[v.name]) for v in rows]))

    def _array_setter(self, rows):
        """cvfmu's own: pythonfmu3's default calls np.reshape(newshape=), gone in numpy 2.4."""
        def set_array(value):
            for v, x in zip(rows, np.asarray(value, dtype=float).reshape(len(rows))):
                self.core.setter(v)(float(x))
        return set_array


class MechanismSlave3(Fmi3Binding):
    """FMI 3.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""

    mechanism = ""

    def make_core(self, model_name, log):
        return MechanismCore(self.mechanism, model_name, log)


class PartnerSlave3(Fmi3Binding):
    """FMI 3.0 co-simulation slave for the partner block named by :attr:`partner`."""

    partner = ""

    def make_core(self, model_name, log):
        return PartnerCore(self.partner, model_name, log)
