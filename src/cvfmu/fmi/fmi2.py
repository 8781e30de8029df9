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
import hashlib
import json
import os
import re
import sys
import zlib

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from .core import MechanismCore, PartnerCore
from .interface import INPUT, OUTPUT, PARAMETER


def fmi_roles(causality, variability) -> dict:
    """role -> kind -> (causality, variability) in an exporter's enums: FMI 2.0 and 3.0 give
    a role the same causality and variability, under the same member names."""
    return {
        OUTPUT: lambda kind: (causality.output, variability.continuous if kind is float
                              else variability.discrete),
        INPUT: lambda kind: (causality.input, variability.continuous),
        PARAMETER: lambda kind: (causality.parameter, variability.fixed),
    }


TYPES = {float: Real, int: Integer, bool: Boolean, str: String}
ROLES = fmi_roles(Fmi2Causality, Fmi2Variability)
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
    """What the FMI 2.0 and FMI 3.0 bindings share: the core made once the exporter's own
    ``__init__`` has run (:meth:`_attach_core`), the calls pythonfmu and pythonfmu3 both
    make, under the same names, handed to that core, and the core's messages, logged with
    the binding's statuses."""

    author = "cvfmu"
    license = "BSD-3-Clause"
    STATUSES: dict = {}
    BINARIES = ""  # the FMI version's name of the folder of the Linux binaries

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def make_core(self, model_name, log):
        raise NotImplementedError  # MechanismCalls and PartnerCalls say which core

    def _attach_core(self):
        if self.resources:
            _reset_interpreter_state_at_exit(self.resources, self.modelName, self.BINARIES)
        self.core = self.make_core(self.modelName, self._log)
        self.description = self.core.description

    def _log(self, level, message):
        self.log(message, self.STATUSES[level])
        # the exporters forward a log only where debug logging is on; a host that reads the
        # log itself (cvfmu's runner and validator) sets CVFMU_FMU_STDERR=0
        if level == "error" and os.environ.get("CVFMU_FMU_STDERR", "1") != "0":
            text = message.removeprefix(f"{self.modelName}: ")
            print(f"{self.modelName}: error: {text}", file=sys.stderr, flush=True)

    def exit_initialization_mode(self):
        self.core.exit_initialization_mode()

    def _set_values_of_one_call(self, setter, vrs, values):
        """The exporter's ``setter`` (its set_real...) as one call of the core: every value
        is checked before any is kept (:meth:`~cvfmu.fmi.core.UnitCore.one_call`)."""
        with self.core.one_call():
            getattr(super(CoreCalls, self), setter)(vrs, values)

    def do_step(self, current_time, step_size):
        return self.core.do_step(current_time, step_size)

    # -- saved states (layout and checks: the comment above SAVED_STATE_MARK) ----------------
    def _state_identity(self) -> str:
        """Who saved a state: the model's name, the entry module (named by cvfmu's build
        after a digest of the entry script, which names the digest of the cvfmu code the
        FMU carries) and a digest of the interface table (every variable's name, causality
        and type, in order). pythonfmu gives the slave no GUID of its model description
        (its ``guid`` is a fresh uuid1 per instance), so this is the FMU's identity."""
        identity = getattr(self, "_identity", None)
        if identity is None:
            table = "\n".join(f"{v.name} {v.causality} {v.kind.__name__}"
                               for v in self.core.interface)
            digest = hashlib.sha256(table.encode()).hexdigest()[:16]
            identity = f"{self.modelName} {type(self).__module__} interface:{digest}"
            self._identity = identity
        return identity

    def _get_fmu_state(self):
        return {"fmu": self._state_identity(), "state": self.core.get_state()}

    def _set_fmu_state(self, state):
        """Restore a saved state, or refuse it (logged as an error; the state is what it
        was). pythonfmu turns any exception into fmi2Fatal, so nothing here raises: the
        host sees fmi2OK from fmi2SetFMUstate and the refusal in its log."""
        if isinstance(state, RefusedState):
            self._log("error", f"{self.modelName}: saved state refused: {state.why}; the "
                               f"state is what it was")
            return
        if not isinstance(state, dict) or set(state) != {"fmu", "state"}:
            self._log("error", f"{self.modelName}: saved state refused: not a saved state of "
                               f"a cvfmu FMU; the state is what it was")
            return
        if state["fmu"] != self._state_identity():
            self._log("error", f"{self.modelName}: saved state refused: wrong FMU: saved by "
                               f"{state['fmu']!r}, this FMU is {self._state_identity()!r} "
                               f"(another model or another build); the state is what it "
                               f"was")
            return
        self.core.set_state(state["state"])

    # pythonfmu (and pythonfmu3) call these two on the slave's class, not on the instance
    @classmethod
    def _fmu_state_to_bytes(cls, state) -> bytes:
        if isinstance(state, RefusedState):  # a refused blob serializes as it came
            return state.blob
        return encode_state(state["fmu"], state["state"])

    @classmethod
    def _fmu_state_from_bytes(cls, blob) -> object:
        """The saved state in ``blob``, or a :class:`RefusedState` naming what is wrong
        (never an exception: pythonfmu would make it fmi2Fatal). The class cannot log to
        the instance that deserializes, so the refusal is logged when the state is set."""
        try:
            return decode_state(bytes(blob))
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            return RefusedState(bytes(blob), f"{type(exc).__name__}: {exc}")


# -- the serialized form of a saved state -------------------------------------------------------
#
# A saved state of a Python FMU serializes as one JSON document (ASCII), written exactly so:
#
#   {"cvfmu_state":1,"fmu":"<identity>","encoding":"json","size":P,"head":"<crc>",
#    "state":<payload, P bytes>,"crc32":"<crc>"}
#
# (without the line break) where ``cvfmu_state`` is the format version, ``fmu`` the identity
# of the FMU that saved it (:meth:`CoreCalls._state_identity`), ``size`` the payload's size in
# bytes, ``head`` the CRC-32 (zlib.crc32, 8 lowercase hex digits) of the text before
# ``,"head"``, the payload the core's state as JSON (``json.dumps``: its values by variable
# name and the simulation's state) and ``crc32`` the CRC-32 of every byte before
# ``,"crc32"``. The header's own checksum tells a corrupted size from a truncated blob. A
# blob is checked for, in this order: the mark ``{"cvfmu_state":`` (a native FMU's blob,
# which begins with ``CVFS``, is refused as such), the header and its checksum, the size
# it announces (truncated, or too long), the checksum, the version, the encoding; the
# identity is checked when the state is set.

SAVED_STATE_MARK = b'{"cvfmu_state":'
SAVED_STATE_VERSION = 1
NATIVE_STATE_MARK = b"CVFS"
_HEAD = re.compile(rb'\{"cvfmu_state":(\d{1,9}),"fmu":("(?:[^"\\\x00-\x1f]|\\.){0,1024}"),'
                   rb'"encoding":"([a-z0-9]{1,16})","size":(\d{1,15}),"head":"([0-9a-f]{8})",'
                   rb'"state":')
_TAIL = re.compile(rb',"crc32":"([0-9a-f]{8})"\}\Z')
_TAIL_SIZE = len(b',"crc32":"00000000"}')


class RefusedState:
    """A blob that is not a saved state of this FMU, with what is wrong with it."""

    def __init__(self, blob: bytes, why: str):
        self.blob, self.why = blob, why


def _crc(data: bytes) -> str:
    return f"{zlib.crc32(data) & 0xFFFFFFFF:08x}"


def encode_state(identity: str, state) -> bytes:
    """The serialized form of a saved state (the layout above)."""
    payload = json.dumps(state).encode("ascii")
    head = (SAVED_STATE_MARK + f'{SAVED_STATE_VERSION},"fmu":{json.dumps(identity)},'
            f'"encoding":"json","size":{len(payload)}'.encode("ascii"))
    body = head + f',"head":"{_crc(head)}","state":'.encode("ascii") + payload
    return body + f',"crc32":"{_crc(body)}"}}'.encode("ascii")


def decode_state(blob: bytes):
    """``{"fmu": identity, "state": the core's state}`` from a blob of :func:`encode_state`,
    or a :class:`RefusedState` naming what is wrong with it."""
    def refuse(why):
        return RefusedState(blob, why)

    n = len(blob)
    if blob.startswith(NATIVE_STATE_MARK):
        return refuse("it is a state saved by a native FMU (binary values, by the C "
                      "runtime's arrays); a Python FMU restores only Python saved states, "
                      "whose values are laid out otherwise (JSON, by variable name)")
    if not blob.startswith(SAVED_STATE_MARK):
        if n < len(SAVED_STATE_MARK) and SAVED_STATE_MARK.startswith(blob):
            return refuse(f"truncated: {n} bytes")
        if blob.startswith(b'{"values":'):
            return refuse("a saved state of an older cvfmu, without format version or "
                          "checksum")
        return refuse(f"not a cvfmu saved state (it does not begin with "
                      f"{SAVED_STATE_MARK.decode()})")
    head = _HEAD.match(blob)
    if head is None:
        if b',"state":' not in blob:
            return refuse(f"truncated or corrupted: {n} bytes end before its header does")
        return refuse("corrupted: its header is not one of a saved state")
    version, identity, encoding, size, head_crc = head.groups()
    if _crc(blob[:head.start(5) - len(b',"head":"')]) != head_crc.decode():
        return refuse("bad checksum of the header (its size, version and FMU): the saved "
                      "state is corrupted")
    start = head.end()
    total = start + int(size) + _TAIL_SIZE
    if n < total:
        return refuse(f"truncated: {n} of the {total} bytes its header announces")
    if n > total:
        return refuse(f"corrupted: {n} bytes, its header announces {total}")
    tail = _TAIL.match(blob, n - _TAIL_SIZE)
    if tail is None:
        return refuse("bad checksum (its checksum field is damaged): the saved state is "
                      "corrupted")
    stored, computed = tail.group(1).decode(), _crc(blob[:n - _TAIL_SIZE])
    if stored != computed:
        return refuse(f"bad checksum (CRC-32 {stored} stored, {computed} computed): the saved "
                      f"state is corrupted")
    if int(version) != SAVED_STATE_VERSION:
        return refuse(f"wrong version: format version {int(version)}, this FMU reads "
                      f"version {SAVED_STATE_VERSION}")
    if encoding != b"json":
        return refuse(f"payload encoding {encoding.decode()!r}; a Python FMU reads 'json'")
    return {"fmu": json.loads(identity), "state": json.loads(blob[start:start + int(size)])}


_FINALIZED_AT_EXIT: set[str] = set()  # FMU libraries whose interpreter state is reset early


def _reset_interpreter_state_at_exit(resources: str, model_identifier: str,
                                     platform: str) -> None:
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

    STATUSES = STATUSES
    BINARIES = "linux64"

    def set_real(self, vrs, values):
        self._set_values_of_one_call("set_real", vrs, values)

    def set_integer(self, vrs, values):
        self._set_values_of_one_call("set_integer", vrs, values)

    def set_boolean(self, vrs, values):
        self._set_values_of_one_call("set_boolean", vrs, values)

    def set_string(self, vrs, values):
        self._set_values_of_one_call("set_string", vrs, values)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._attach_core()
        for v in self.core.interface:
            causality, variability = ROLES[v.causality](v.kind)
            self.register_variable(TYPES[v.kind](
                v.name, causality=causality, variability=variability,
                description=v.description, setter=self.core.setter(v),
                getter=lambda name=v.name: self.core.values[name]))


# -- which core: the same for both FMI versions ------------------------------------------------
class MechanismCalls:
    """The core of the mechanism named by :attr:`mechanism` (a built-in name, a mechanism
    class, a symbolic model or a model file)."""

    mechanism = ""

    def make_core(self, model_name, log):
        return MechanismCore(self.mechanism, model_name, log)


class PartnerCalls:
    """The core of the partner block named by :attr:`partner`."""

    partner = ""

    def make_core(self, model_name, log):
        return PartnerCore(self.partner, model_name, log)


class MechanismSlave(MechanismCalls, Fmi2Binding):
    """FMI 2.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""


class PartnerSlave(PartnerCalls, Fmi2Binding):
    """FMI 2.0 co-simulation slave for the partner block named by :attr:`partner`."""
