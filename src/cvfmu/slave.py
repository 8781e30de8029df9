"""FMI 2.0 co-simulation slaves (pythonfmu) for cvfmu's mechanisms and partner blocks.

An entry script in ``fmus/`` subclasses :class:`MechanismSlave` (naming the mechanism) or
:class:`PartnerSlave` (naming the partner); what the FMU does lives in
:mod:`cvfmu.fmu_core`, shared with the FMI 3.0 slaves of :mod:`cvfmu.slave3`. This module
maps it onto pythonfmu: variable types, causalities, log statuses.
"""
from __future__ import annotations

import ctypes
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from .fmu_core import INPUT, OUTPUT, MechanismCore, PartnerCore

TYPES = {float: Real, int: Integer, bool: Boolean, str: String}


def _balance_entry_module_refcount(cls: type) -> None:
    """Undo pythonfmu's extra Py_DECREF of the entry module's namespace.

    pythonfmu 0.7.0's C++ findClass, run by every fmi2Instantiate, imports the entry
    script, executes its source once more in the module's namespace and then releases that
    *borrowed* dict. Without help the dict is freed at the first instantiation while the
    module still uses it, and the host crashes (at once or in a later fmi2Instantiate,
    depending on what reuses the memory). The entry class is created once at import and
    once per findClass, so taking one reference here, per class creation, keeps one spare
    reference that absorbs each release. Where the C++ did not run (builder, in-process
    tests) the dict merely lives on, which is harmless.
    """
    module = sys.modules.get(cls.__module__)
    if module is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))


class Fmi2Binding(Fmi2Slave):
    """Declares cvfmu's variables and log messages through pythonfmu."""

    author = "cvfmu"
    license = "MIT"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._setup()

    def declare(self, name, kind, default, description, unit, role, setter=None):
        if role == OUTPUT:
            causality = Fmi2Causality.output
            variability = (Fmi2Variability.continuous if kind is float
                           else Fmi2Variability.discrete)
        elif role == INPUT:
            causality, variability = Fmi2Causality.input, Fmi2Variability.continuous
        else:
            causality, variability = Fmi2Causality.parameter, Fmi2Variability.fixed
        self.register_variable(TYPES[kind](name, causality=causality, variability=variability,
                                           description=description, setter=setter,
                                           getter=lambda name=name: self.values[name]))

    def log_error(self, message):
        self.log(message, Fmi2Status.error)

    def log_warning(self, message):
        self.log(message, Fmi2Status.warning)


class MechanismSlave(MechanismCore, Fmi2Binding):
    """FMI 2.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""


class PartnerSlave(PartnerCore, Fmi2Binding):
    """FMI 2.0 co-simulation slave for the partner block named by :attr:`partner`."""
