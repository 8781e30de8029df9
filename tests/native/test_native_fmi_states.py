"""The FMI 2.0 state machine of a native FMU (runtime/cvfmu_fmi_unit.c, through the binding
cvfmu_fmi2.c), call by call through ctypes on the native FourBar's binary: every function
refuses a NULL instance with fmi2Error (fmi2FreeInstance(NULL) does nothing), every call
that is illegal in the instance's state returns fmi2Error with a log line naming the
function and the state and changes nothing,
and the legitimate calls keep their documented behaviour (a refused step is fmi2Discard with
the state kept and may be retried; a bad value is fmi2Error naming the variable; saved
states restore the run).

ALLOWED below is the table the FMU is held to: FMI 2.0's for co-simulation, with the calls
of "step complete" legal in "step failed" too (a refused step keeps the state as it was).
"fatal" is not reachable (no call of this FMU corrupts it), so its column is not tested.
"""
import ctypes
import subprocess
import sys
import zipfile
from ctypes import POINTER, byref, c_char, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation,
                       fmi2Discard, fmi2DoStepStatus, fmi2Error, fmi2LastSuccessfulTime,
                       fmi2OK, fmi2PendingStatus, fmi2Terminated, calloc, free)

from test_fmu_documentation import HAVE_TOOLS

pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not HAVE_TOOLS, reason="no C compiler or cmake on this "
                                 "machine: native FMUs cannot be built here")]

VR, D, I, S = POINTER(c_uint), POINTER(c_double), POINTER(c_int), POINTER(c_char_p)
#: every FMI 2.0 co-simulation function that takes an instance, with its argument types
SIGNATURES = {
    "fmi2SetDebugLogging": [c_void_p, c_int, c_size_t, S],
    "fmi2SetupExperiment": [c_void_p, c_int, c_double, c_double, c_int, c_double],
    "fmi2EnterInitializationMode": [c_void_p],
    "fmi2ExitInitializationMode": [c_void_p],
    "fmi2Terminate": [c_void_p],
    "fmi2Reset": [c_void_p],
    "fmi2FreeInstance": [c_void_p],
    "fmi2GetReal": [c_void_p, VR, c_size_t, D],
    "fmi2GetInteger": [c_void_p, VR, c_size_t, I],
    "fmi2GetBoolean": [c_void_p, VR, c_size_t, I],
    "fmi2GetString": [c_void_p, VR, c_size_t, S],
    "fmi2SetReal": [c_void_p, VR, c_size_t, D],
    "fmi2SetInteger": [c_void_p, VR, c_size_t, I],
    "fmi2SetBoolean": [c_void_p, VR, c_size_t, I],
    "fmi2SetString": [c_void_p, VR, c_size_t, S],
    "fmi2GetFMUstate": [c_void_p, POINTER(c_void_p)],
    "fmi2SetFMUstate": [c_void_p, c_void_p],
    "fmi2FreeFMUstate": [c_void_p, POINTER(c_void_p)],
    "fmi2SerializedFMUstateSize": [c_void_p, c_void_p, POINTER(c_size_t)],
    "fmi2SerializeFMUstate": [c_void_p, c_void_p, POINTER(c_char), c_size_t],
    "fmi2DeSerializeFMUstate": [c_void_p, POINTER(c_char), c_size_t, POINTER(c_void_p)],
    "fmi2GetDirectionalDerivative": [c_void_p, VR, c_size_t, VR, c_size_t, D, D],
    "fmi2SetRealInputDerivatives": [c_void_p, VR, c_size_t, I, D],
    "fmi2GetRealOutputDerivatives": [c_void_p, VR, c_size_t, I, D],
    "fmi2DoStep": [c_void_p, c_double, c_double, c_int],
    "fmi2CancelStep": [c_void_p],
    "fmi2GetStatus": [c_void_p, c_int, I],
    "fmi2GetRealStatus": [c_void_p, c_int, D],
    "fmi2GetIntegerStatus": [c_void_p, c_int, I],
    "fmi2GetBooleanStatus": [c_void_p, c_int, I],
    "fmi2GetStringStatus": [c_void_p, c_int, S],
}

STATES = ["instantiated", "initialization mode", "step complete", "step failed", "terminated",
          "error"]
RUNNING = {"step complete", "step failed"}
ALIVE = set(STATES)
SETTING = {"instantiated", "initialization mode", *RUNNING}
GETTING = {"initialization mode", *RUNNING, "terminated", "error"}
ALLOWED = {
    "fmi2SetDebugLogging": ALIVE,
    "fmi2SetupExperiment": {"instantiated"},
    "fmi2EnterInitializationMode": {"instantiated"},
    "fmi2ExitInitializationMode": {"initialization mode"},
    "fmi2Terminate": RUNNING,
    "fmi2Reset": ALIVE,
    "fmi2FreeInstance": ALIVE,
    **{f"fmi2Get{t}": GETTING for t in ("Real", "Integer", "Boolean", "String")},
    **{f"fmi2Set{t}": SETTING for t in ("Real", "Integer", "Boolean", "String")},
    **{f: ALIVE for f in ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                          "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate",
                          "fmi2DeSerializeFMUstate")},
    "fmi2GetDirectionalDerivative": GETTING,
    "fmi2SetRealInputDerivatives": SETTING,
    "fmi2GetRealOutputDerivatives": {*RUNNING, "terminated", "error"},
    "fmi2DoStep": RUNNING,
    "fmi2CancelStep": set(),
    **{f"fmi2Get{t}Status": {*RUNNING, "terminated"}
       for t in ("", "Real", "Integer", "Boolean", "String")},
}
assert set(ALLOWED) == set(SIGNATURES)


class Binary:
    """The FMU's shared library with its functions declared, a logger that keeps every line,
    and instances brought into each state of the table."""

    def __init__(self, path, md):
        self.lib = ctypes.CDLL(str(path))
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []
        self.time = {}  # the communication point of an instance that has stepped
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        for name, args in SIGNATURES.items():
            function = getattr(self.lib, name)
            function.argtypes = args
            function.restype = None if name == "fmi2FreeInstance" else c_int
        self.lib.fmi2Instantiate.restype = c_void_p
        self.lib.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p,
                                             POINTER(fmi2CallbackFunctions), c_int, c_int]

    def _logger(self, env, instance, status, category, message):
        self.log.append((status, message.decode(errors="replace")))

    def refs(self, *names):
        return (c_uint * len(names))(*(self.vr[n] for n in names))

    def instantiate(self):
        c = self.lib.fmi2Instantiate(b"states", fmi2CoSimulation, self.md.guid.encode(),
                                     b"file:///tmp", byref(self.callbacks), 0, 0)
        assert c
        return c

    def set_real(self, c, name, value):
        return self.lib.fmi2SetReal(c, self.refs(name), 1, (c_double * 1)(value))

    def get_real(self, c, name):
        out = (c_double * 1)()
        assert self.lib.fmi2GetReal(c, self.refs(name), 1, out) == fmi2OK
        return out[0]

    def step(self, c, t, h):
        return self.lib.fmi2DoStep(c, t, h, 1)

    def in_state(self, state):
        """A fresh instance in `state`, and a saved state of it taken when it was made."""
        lib = self.lib
        c = self.instantiate()
        self.time.pop(c, None)  # (a freed instance's address may come back)
        saved = c_void_p()
        assert lib.fmi2GetFMUstate(c, byref(saved)) == fmi2OK
        if state == "instantiated":
            return c, saved
        assert lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
        assert lib.fmi2EnterInitializationMode(c) == fmi2OK
        if state == "initialization mode":
            return c, saved
        if state == "error":  # options the run refuses: the initialization fails
            assert lib.fmi2SetString(c, self.refs("method"), 1,
                                     (c_char_p * 1)(b"baumgarte")) == fmi2OK
            assert lib.fmi2SetBoolean(c, self.refs("project_positions"), 1,
                                      (c_int * 1)(1)) == fmi2OK
            assert lib.fmi2ExitInitializationMode(c) == fmi2Error
            return c, saved
        assert lib.fmi2ExitInitializationMode(c) == fmi2OK
        if state == "step failed":  # a torque no step survives: the state turns non-finite
            assert self.step(c, 0.0, 0.1) == fmi2OK  # (from t = 0 the steps could be 1e-323 s)
            assert self.set_real(c, "torque", 1e300) == fmi2OK
            assert self.step(c, 0.1, 0.1) == fmi2Discard
            self.time[c] = 0.1
        elif state == "terminated":
            assert self.step(c, 0.0, 0.1) == fmi2OK
            assert lib.fmi2Terminate(c) == fmi2OK
        return c, saved

    def call(self, name, c, saved):
        """`name` with arguments that are valid wherever the call is legal."""
        lib, f = self.lib, getattr(self.lib, name)
        if name == "fmi2SetDebugLogging":
            return f(c, 0, 0, None)
        if name == "fmi2SetupExperiment":
            return f(c, 0, 0.0, 0.0, 0, 0.0)
        if name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                    "fmi2Terminate", "fmi2Reset", "fmi2CancelStep", "fmi2FreeInstance"):
            return f(c)
        get = {"Real": ("q1", c_double), "Integer": ("n_steps", c_int),
               "Boolean": ("consistent_start", c_int), "String": ("method", c_char_p)}
        for kind, (variable, ctype) in get.items():
            if name == f"fmi2Get{kind}":
                return f(c, self.refs(variable), 1, (ctype * 1)())
        if name == "fmi2SetReal":
            return f(c, self.refs("torque"), 1, (c_double * 1)(0.01))
        if name == "fmi2SetInteger":
            return f(c, self.refs("n_steps"), 0, (c_int * 1)(0))
        if name == "fmi2SetBoolean":
            return f(c, self.refs("consistent_start"), 0, (c_int * 1)(1))
        if name == "fmi2SetString":
            return f(c, self.refs("method"), 0, (c_char_p * 1)(b"reimpose"))
        if name == "fmi2GetFMUstate":
            state = c_void_p()
            status = f(c, byref(state))
            if status == fmi2OK:
                lib.fmi2FreeFMUstate(c, byref(state))
            return status
        if name == "fmi2SetFMUstate":
            return f(c, saved)
        if name == "fmi2FreeFMUstate":
            return f(c, byref(c_void_p()))  # nothing to free: legal means OK
        if name == "fmi2SerializedFMUstateSize":
            return f(c, saved, byref(c_size_t()))
        size = self._serialized_size(saved)
        if name == "fmi2SerializeFMUstate":
            return f(c, saved, (c_char * size)(), size)
        if name == "fmi2DeSerializeFMUstate":
            blob = (c_char * size)()
            assert lib.fmi2SerializeFMUstate(self._helper(), saved, blob, size) == fmi2OK
            state = c_void_p()
            status = f(c, blob, size, byref(state))
            if status == fmi2OK:
                lib.fmi2FreeFMUstate(self._helper(), byref(state))
            return status
        if name == "fmi2GetDirectionalDerivative":
            return f(c, self.refs("torque"), 1, self.refs("q1"), 1, (c_double * 1)(1.0),
                     (c_double * 1)())
        if name == "fmi2SetRealInputDerivatives":
            return f(c, self.refs("torque"), 1, (c_int * 1)(1), (c_double * 1)(0.0))
        if name == "fmi2GetRealOutputDerivatives":
            return f(c, self.refs("q1"), 1, (c_int * 1)(1), (c_double * 1)())
        if name == "fmi2DoStep":
            return f(c, self.time.get(c, 0.0), 0.1, 1)
        kinds = {"fmi2GetStatus": (fmi2DoStepStatus, c_int),
                 "fmi2GetRealStatus": (fmi2LastSuccessfulTime, c_double),
                 "fmi2GetIntegerStatus": (fmi2PendingStatus, c_int),
                 "fmi2GetBooleanStatus": (fmi2Terminated, c_int),
                 "fmi2GetStringStatus": (fmi2PendingStatus, c_char_p)}
        kind, ctype = kinds[name]
        return f(c, kind, byref(ctype()))

    def _helper(self):
        """An instance in "instantiated" for serializing outside the instance under test."""
        if not hasattr(self, "_spare"):
            self._spare = self.instantiate()
        return self._spare

    def _serialized_size(self, saved):
        size = c_size_t()
        assert self.lib.fmi2SerializedFMUstateSize(self._helper(), saved, byref(size)) == fmi2OK
        return size.value

    def illegal_lines(self, since):
        return [m for status, m in self.log[since:] if status == fmi2Error
                and "illegal call" in m]


@pytest.fixture(scope="module")
def binary(native_fourbar, tmp_path_factory):
    folder = tmp_path_factory.mktemp("fourbar_states")
    with zipfile.ZipFile(native_fourbar) as archive:
        archive.extractall(folder)
    md = read_model_description(str(native_fourbar))
    return Binary(folder / "binaries" / "linux64" / "FourBar.so", md)


PAIRS = [(f, s) for f in SIGNATURES for s in STATES]


@pytest.mark.parametrize("function, state", PAIRS, ids=[f"{f}-{s}" for f, s in PAIRS])
def test_each_call_in_each_state(binary, function, state):
    """An illegal call: fmi2Error and one log line naming the function and the state; a
    legal one is not called illegal (its own checks may still refuse its arguments)."""
    c, saved = binary.in_state(state)
    since = len(binary.log)
    status = binary.call(function, c, saved)
    lines = binary.illegal_lines(since)
    if state in ALLOWED[function]:
        assert not lines, lines
        if function == "fmi2FreeInstance":
            return
    else:
        assert status == fmi2Error
        assert len(lines) == 1
        assert lines[0].startswith(f"{function}: illegal call in state {state} "), lines[0]
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


def test_the_table_has_every_function_and_every_state_has_a_legal_way_out(binary):
    """A check of the table itself: each reachable state can be left (fmi2Reset) and freed."""
    for state in STATES:
        assert {"fmi2Reset", "fmi2FreeInstance"} <= {f for f, where in ALLOWED.items()
                                                     if state in where}


# -- a NULL instance, in a process of its own (a crash fails the test, not the session) ----------
def null_calls(path):
    """Every function of SIGNATURES with a NULL instance: 'name status' per line."""
    lib = ctypes.CDLL(str(path))
    for name, args in SIGNATURES.items():
        function = getattr(lib, name)
        function.argtypes = args
        function.restype = None if name == "fmi2FreeInstance" else c_int
        values = []
        for arg in args[1:]:
            if arg in (c_int, c_size_t, c_uint):
                values.append(1)
            elif arg is c_double:
                values.append(0.1)
            elif arg is c_void_p:
                values.append(None)
            else:  # a pointer: a buffer of one, or a pointer to a NULL pointer
                values.append(ctypes.cast((ctypes.c_byte * 64)(), arg))
        print(name, end=" ", flush=True)
        status = function(None, *values)
        print(status, flush=True)


def test_every_function_refuses_a_null_instance(binary):
    """fmi2Error from each (no crash); fmi2FreeInstance(NULL) does nothing; fmi2DoStep(NULL)
    and fmi2Terminate(NULL) crashed before."""
    out = subprocess.run([sys.executable, __file__, str(binary.lib._name)], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, (out.returncode, out.stdout[-500:], out.stderr[-2000:])
    results = dict(line.split() for line in out.stdout.splitlines())
    assert set(results) == set(SIGNATURES)
    assert results.pop("fmi2FreeInstance") == "None"
    assert results == {name: str(fmi2Error) for name in results}
    assert "fmi2DoStep" in results and "fmi2Terminate" in results


# -- the three calls of the issue, and the documented behaviour around them -----------------------
def test_a_second_enter_initialization_mode_is_an_error(binary):
    c, saved = binary.in_state("step complete")
    since = len(binary.log)
    assert binary.lib.fmi2EnterInitializationMode(c) == fmi2Error
    assert binary.illegal_lines(since) == [
        "fmi2EnterInitializationMode: illegal call in state step complete (legal in "
        "instantiated)"]
    assert binary.step(c, 0.0, 0.1) == fmi2OK  # nothing changed: the run goes on
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


@pytest.mark.parametrize("h", [-0.1, 0.0, float("nan"), float("inf")])
def test_a_step_size_that_is_not_positive_is_an_error_and_changes_nothing(binary, h):
    c, saved = binary.in_state("step complete")
    assert binary.step(c, 0.0, 0.1) == fmi2OK
    q1 = binary.get_real(c, "q1")
    since = len(binary.log)
    assert binary.step(c, 0.1, h) == fmi2Error
    assert [m for s, m in binary.log[since:] if s == fmi2Error] == [
        f"fmi2DoStep: the communication step size must be positive and finite, got "
        f"{'%g' % h}"]
    assert binary.get_real(c, "q1") == q1
    assert binary.step(c, 0.1, 0.1) == fmi2OK  # still in step complete, at t = 0.1
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


def test_an_illegal_call_changes_nothing(binary):
    """fmi2DoStep in initialization mode is refused; the run made afterwards is the run of an
    instance that never saw it."""
    clean, saved_clean = binary.in_state("step complete")
    c, saved = binary.in_state("initialization mode")
    assert binary.step(c, 0.0, 0.1) == fmi2Error
    assert binary.lib.fmi2ExitInitializationMode(c) == fmi2OK
    for k in range(3):
        assert binary.step(c, 0.1 * k, 0.1) == fmi2OK
        assert binary.step(clean, 0.1 * k, 0.1) == fmi2OK
    assert binary.get_real(c, "q1") == binary.get_real(clean, "q1")
    for instance, state in ((c, saved), (clean, saved_clean)):
        binary.lib.fmi2FreeFMUstate(instance, byref(state))
        binary.lib.fmi2FreeInstance(instance)


def test_a_refused_step_is_a_discard_that_keeps_the_state_and_may_be_retried(binary):
    c, saved = binary.in_state("step complete")
    assert binary.step(c, 0.0, 0.1) == fmi2OK
    q1 = binary.get_real(c, "q1")
    assert binary.set_real(c, "torque", 1e300) == fmi2OK
    since = len(binary.log)
    assert binary.step(c, 0.1, 0.1) == fmi2Discard  # now in "step failed"
    assert any("failed; state kept at t = 0.1 s" in m for _, m in binary.log[since:])
    assert binary.get_real(c, "q1") == q1
    when = c_double()
    assert binary.lib.fmi2GetRealStatus(c, fmi2LastSuccessfulTime, byref(when)) == fmi2OK
    assert when.value == pytest.approx(0.1)
    assert binary.set_real(c, "torque", 0.0) == fmi2OK  # the host recovers and retries
    assert binary.step(c, 0.1, 0.1) == fmi2OK
    assert binary.get_real(c, "q1") != q1
    n_refused = (c_int * 1)()
    assert binary.lib.fmi2GetInteger(c, binary.refs("n_refused"), 1, n_refused) == fmi2OK
    assert n_refused[0] == 1
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


def test_a_bad_value_is_an_error_naming_the_variable_and_the_run_goes_on(binary):
    c, saved = binary.in_state("step complete")
    since = len(binary.log)
    assert binary.set_real(c, "torque", float("nan")) == fmi2Error
    assert [m for s, m in binary.log[since:] if s == fmi2Error] == [
        "input `torque` must be finite, got nan"]
    assert binary.set_real(c, "lA", 2.0) == fmi2Error  # a parameter, fixed by now
    assert "variable lA cannot be set after initialization" in binary.log[-1][1]
    assert binary.step(c, 0.0, 0.1) == fmi2OK
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


def test_a_failed_initialization_is_the_error_state_until_reset(binary):
    c, saved = binary.in_state("error")
    assert any("`project_positions` works with method 'reimpose' only" in m
               for s, m in binary.log if s == fmi2Error)
    since = len(binary.log)
    assert binary.step(c, 0.0, 0.1) == fmi2Error
    (line,) = binary.illegal_lines(since)
    assert line.startswith("fmi2DoStep: illegal call in state error (legal in step complete, "
                           "step failed); the initialization failed: FourBar: `project_")
    assert binary.lib.fmi2Reset(c) == fmi2OK  # back to instantiated, the defaults again
    assert binary.lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK
    assert binary.lib.fmi2EnterInitializationMode(c) == fmi2OK
    assert binary.lib.fmi2ExitInitializationMode(c) == fmi2OK
    assert binary.step(c, 0.0, 0.1) == fmi2OK
    binary.lib.fmi2FreeFMUstate(c, byref(saved))
    binary.lib.fmi2FreeInstance(c)


def test_a_saved_run_restored_after_terminate_runs_on_as_it_did(binary):
    """fmi2SetFMUstate with a running state makes the instance running again ("step
    complete"), from wherever it was; the steps replay bit for bit."""
    c, saved = binary.in_state("step complete")
    assert binary.step(c, 0.0, 0.1) == fmi2OK
    run = c_void_p()
    assert binary.lib.fmi2GetFMUstate(c, byref(run)) == fmi2OK
    assert binary.step(c, 0.1, 0.1) == fmi2OK
    q1 = binary.get_real(c, "q1")
    assert binary.lib.fmi2Terminate(c) == fmi2OK
    assert binary.step(c, 0.2, 0.1) == fmi2Error  # terminated
    assert binary.lib.fmi2SetFMUstate(c, run) == fmi2OK
    assert binary.step(c, 0.1, 0.1) == fmi2OK
    assert binary.get_real(c, "q1") == q1
    # a run's state cannot be set where there is no run: refused, nothing written
    fresh, fresh_saved = binary.in_state("instantiated")
    since = len(binary.log)
    assert binary.lib.fmi2SetFMUstate(fresh, run) == fmi2Error
    assert "cannot be set before initialization" in binary.log[since][1]
    for instance, state in ((c, run), (c, saved), (fresh, fresh_saved)):
        binary.lib.fmi2FreeFMUstate(instance, byref(state))
    binary.lib.fmi2FreeInstance(c)
    binary.lib.fmi2FreeInstance(fresh)


if __name__ == "__main__":  # the NULL-instance calls, run by a subprocess of the test above
    null_calls(Path(sys.argv[1]))
