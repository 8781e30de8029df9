"""FMI 2.0 co-simulation slaves (pythonfmu) for cvfmu's mechanisms and partner blocks.

An entry script written by :mod:`cvfmu.fmi.build` subclasses :class:`MechanismSlave` (naming the
mechanism) or :class:`PartnerSlave` (naming the partner); what the FMU does lives in a core of
:mod:`cvfmu.fmi.core`, shared with the FMI 3.0 slaves of :mod:`cvfmu.fmi.fmi3`. This module
registers the core's variable table with pythonfmu (types, causalities) and maps its
messages onto log statuses.
"""
from __future__ import annotations

import atexit
import ctypes
import os
import sys

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from .core import MechanismCore, PartnerCore
from .interface import INPUT, OUTPUT, PARAMETER

TYPES = {float: Real, int: Integer, bool: Boolean, str: String}
ROLES = {  # role -> kind -> (causality, variability)
    OUTPUT: lambda kind: (Fmi2Causality.output, Fmi2Variability.continuous if kind is float
                          else Fmi2Variability.discrete),
    INPUT: lambda kind: (Fmi2Causality.input, Fmi2Variability.continuous),
    PARAMETER: lambda kind: (Fmi2Causality.parameter, Fmi2Variability.fixed),
}
STATUSES = {"error": Fmi2Status.error, "warning": Fmi2Status.warning}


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


class CoreCalls:
    """The calls pythonfmu and pythonfmu3 both make, under the same names, handed to the
    binding's core; and the core's messages, logged with the binding's statuses."""

    STATUSES: dict = {}

    def _log(self, level, message):
        self.log(message, self.STATUSES[level])
        # the exporters forward a log only where debug logging is on; a host that reads the
        # log itself (cvfmu's runner and validator) sets CVFMU_FMU_STDERR=0
        if level == "error" and os.environ.get("CVFMU_FMU_STDERR", "1") != "0":
            text = message.removeprefix(f"{self.modelName}: ")
            print(f"{self.modelName}: error: {text}", file=sys.stderr, flush=True)

    def exit_initialization_mode(self):
        self.core.exit_initialization_mode()

    def do_step(self, current_time, step_size):
        return self.core.do_step(current_time, step_size)

    def _get_fmu_state(self):
        return self.core.get_state()

    def _set_fmu_state(self, state):
        self.core.set_state(state)


_FINALIZED_AT_EXIT: set[str] = set()  # FMU libraries whose interpreter state is reset early


def _reset_interpreter_state_at_exit(resources: str, model_identifier: str,
                                     platform: str = "linux64") -> None:
    """In a Python host, reset pythonfmu's interpreter state from Python's atexit.

    pythonfmu 0.7.0 (and pythonfmu3 0.3.4 alike; ``platform``: the FMI version's name of the
    binaries folder) keeps that state in a static shared_ptr that is released twice at exit:
    by its own destructor (a C++ exit handler) and again by the library's destructor
    ``finalizePythonInterpreter``, which assigns to the destroyed pointer. That double free
    aborted a Python host at exit now and then ("corrupted double-linked list", seen in about
    one run in twenty). Calling ``finalizePythonInterpreter`` first, while the pointer is
    alive, leaves both with nothing to free. Only where a Python program is the host (its
    command line is known): in a C host pythonfmu's own thread made the interpreter
    (``Py_Initialize`` leaves ``sys.orig_argv`` empty), and the host calls the function
    itself (see the guide's C hosts).
    """
    library = os.path.join(os.path.dirname(os.path.abspath(resources)), "binaries", platform,
                           f"{model_identifier}.so")
    if (not sys.platform.startswith("linux") or library in _FINALIZED_AT_EXIT
            or not sys.orig_argv or not os.path.isfile(library)):
        return
    handle = ctypes.CDLL(library)  # the host's handle: the library stays loaded until exit
    atexit.register(handle.finalizePythonInterpreter)
    _FINALIZED_AT_EXIT.add(library)


class Fmi2Binding(CoreCalls, Fmi2Slave):
    """Registers a core's variable table through pythonfmu and hands it the FMI calls."""

    author = "cvfmu"
    license = "BSD-3-Clause"
    STATUSES = STATUSES

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        if self.resources:
            _reset_interpreter_state_at_exit(self.resources, self.modelName)
        self.core = self.make_core(self.modelName, self._log)
        self.description = self.core.description
        for v in self.core.interface:
            causality, variability = ROLES[v.causality](v.kind)
            self.register_variable(TYPES[v.kind](
                v.name, causality=causality, variability=variability,
                description=v.description, setter=self.core.setter(v),
                getter=lambda name=v.name: self.core.values[name]))

    def make_core(self, model_name, log):
        raise NotImplementedError  # MechanismSlave and PartnerSlave say which core

class MechanismSlave(Fmi2Binding):
    """FMI 2.0 co-simulation slave for the mechanism named by :attr:`mechanism` (a built-in
    name, a mechanism class, a symbolic model or a model file)."""

    mechanism = ""

    def make_core(self, model_name, log):
        return MechanismCore(self.mechanism, model_name, log)


class PartnerSlave(Fmi2Binding):
    """FMI 2.0 co-simulation slave for the partner block named by :attr:`partner`."""

    partner = ""

    def make_core(self, model_name, log):
        return PartnerCore(self.partner, model_name, log)
