"""FMI 3.0 co-simulation slaves (pythonfmu3) from the same FMU logic as the FMI 2.0 ones.

:mod:`cvfmu.fmi.core` does the work; this module maps it onto pythonfmu3. The variables are
those of :func:`cvfmu.fmi.fmi3_layout.variables` (the FMI 2.0 FMU's, with ``time``, the start
values as the arrays ``q_0`` and ``u_0``, the arrays ``q`` and ``u``), the native FMI 3.0
build's too. The arrays read and write the scalar values of the core, so the core is the
same for both FMI versions. Array setters are cvfmu's own: pythonfmu3 0.3.4's default array
setter calls ``np.reshape(v, newshape=...)``, a keyword numpy 2.4 removed, so setting an
array start value through it fails with a fatal status.
"""
from __future__ import annotations

import numpy as np
from pythonfmu3 import (Boolean, Dimension, Fmi3Causality, Fmi3Slave, Fmi3Status,
                        Fmi3Variability, Float64, Int32, String, Unit)

from . import fmi3_layout
from .interface import BASE_UNITS, OUTPUT
from .fmi2 import CoreCalls, MechanismCalls, PartnerCalls, fmi_roles

TYPES = {float: Float64, int: Int32, bool: Boolean, str: String}
ROLES = fmi_roles(Fmi3Causality, Fmi3Variability)
STATUSES = {"error": Fmi3Status.error, "warning": Fmi3Status.warning}


class Fmi3Binding(CoreCalls, Fmi3Slave):
    """Registers a core's variable table through pythonfmu3 and hands it the FMI calls."""

    STATUSES = STATUSES
    BINARIES = "x86_64-linux"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3's __init__ sets these on the instance, hiding the entry class's values
        self.author, self.license = type(self).author, type(self).license
        self.default_experiment = getattr(type(self), "default_experiment", None)
        self._attach_core()
        for v in fmi3_layout.variables(self.core.table):
            if not v.rows:  # the independent variable
                self.register_variable(Float64(v.name, causality=Fmi3Causality.independent,
                                               variability=Fmi3Variability.continuous,
                                               description=v.description, unit=v.unit,
                                               getter=lambda: self.core.current_time()))
            elif v.array:
                self._register_array(v)
            else:
                self._register_scalar(self.core.interface[v.rows[0]])
        self.register_units([Unit(u, **BASE_UNITS.get(u, {})) for u in
                             sorted({u for u in self.core.units.values() if u} | {"s"})])

    # the types this FMU has (int32, float64, boolean, string), each call checked whole
    def set_int32(self, vrs, values):
        self._set_values_of_one_call("set_int32", vrs, values)

    def set_float64(self, vrs, values):
        self._set_values_of_one_call("set_float64", vrs, values)

    def set_boolean(self, vrs, values):
        self._set_values_of_one_call("set_boolean", vrs, values)

    def set_string(self, vrs, values):
        self._set_values_of_one_call("set_string", vrs, values)

    def _register_scalar(self, v):
        causality, variability = ROLES[v.causality](v.kind)
        extra = {"unit": v.unit} if v.kind is float and v.unit else {}
        # outputs are "calculated" in FMI 3.0 and carry no start value
        self.register_variable(TYPES[v.kind](
            v.name, causality=causality, variability=variability, description=v.description,
            start=None if v.causality == OUTPUT else v.default, setter=self.core.setter(v),
            getter=lambda name=v.name: self.core.values[name], **extra))

    def _register_array(self, array):
        """A Float64 array over scalar rows of the table (an fmi3_layout.Fmi3Variable): it
        reads and writes those scalars, so the core sees the same values whatever the FMI
        version."""
        rows = [self.core.interface[i] for i in array.rows]
        causality, variability = ROLES[array.causality](float)
        extra = {"unit": array.unit} if array.unit else {}
        output = array.causality == OUTPUT
        self.register_variable(Float64(
            array.name, causality=causality, variability=variability,
            description=array.description, start=None if output else list(array.start),
            dimensions=[Dimension(start=str(len(rows)))],
            setter=None if output else self._array_setter(rows), **extra,
            getter=lambda: [float(self.core.values[v.name]) for v in rows]))

    def _array_setter(self, rows):
        """cvfmu's own: pythonfmu3's default calls np.reshape(newshape=), gone in numpy 2.4."""
        def set_array(value):
            for v, x in zip(rows, np.asarray(value, dtype=float).reshape(len(rows))):
                self.core.setter(v)(float(x))
        return set_array


class MechanismSlave3(MechanismCalls, Fmi3Binding):
    """FMI 3.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""


class PartnerSlave3(PartnerCalls, Fmi3Binding):
    """FMI 3.0 co-simulation slave for the partner block named by :attr:`partner`."""
