"""Calls that cannot half-apply (issue 31), in the Python and the native FourBar, FMI 2.0 and
3.0, through fmpy's FMU2Slave and FMU3Slave:

* a setter call with one refused value changes nothing: ``set([rho, rtol], [10, -1])`` is
  refused naming `rtol` in the words of every cvfmu FMU, and rho reads what it read before
  (the native FMU returns Error; pythonfmu lets a Python FMU return no Error from a setter,
  so it answers OK with the refusal in its log and refuses the steps until the value is set
  again to a good one);
* a doStep from a time, or with a step size, that is not a finite number is an Error naming
  the argument and the value: no step is taken, none is counted refused (n_refused stays 0),
  no Discard, and the next good step is taken (the Python FMU answers OK, with the Error in
  its log: pythonfmu returns no Error from a step either).
"""
from __future__ import annotations

import ctypes
import math

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from fmu_host import Host

OK, DISCARD, ERROR = 0, 2, 3
RTOL_REFUSED = "parameter `rtol` must be positive, got -1"
RUNTIMES = ["python", "native"]


def fmu_of(which, fmi, request):
    if which == "python":
        return request.getfixturevalue("fmus" if fmi == 2 else "fmus3")["FourBar"]
    return request.getfixturevalue("native_fmu")("FourBar", fmi)


def expected_status(which):
    """What a refused call returns: pythonfmu cannot return Error from a setter or a step."""
    return ERROR if which == "native" else OK


class Host3:
    """fmpy's FMU3Slave around one instance in initialization mode, with its log."""

    def __init__(self, fmu, tmp_path):
        md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu), tmp_path),
                             modelIdentifier=md.coSimulation.modelIdentifier)
        self.fmu.instantiate(logMessage=lambda env, status, category, message:
                             self.log.append((status, message.decode(errors="replace"))))
        self.fmu.enterInitializationMode()

    def get(self, *names, elements=None):
        """The Float64 values of `names` (`elements` of them in all, where an array is
        among them)."""
        return list(self.fmu.getFloat64([self.vr[n] for n in names],
                                        nValues=elements or len(names)))

    def set(self, names, values):
        """setFloat64 of `names` (an array takes its elements): the status returned."""
        try:
            self.fmu.setFloat64([self.vr[n] for n in names], values)
        except FMICallException as exc:
            return exc.status
        return OK

    def n_refused(self):
        return self.fmu.getInt32([self.vr["n_refused"]])[0]

    def do_step(self, t, h):
        f = self.fmu
        event, terminate, early, last = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(),
                                         ctypes.c_double())
        return f.dll.fmi3DoStep(ctypes.c_void_p(f.component), ctypes.c_double(t),
                                ctypes.c_double(h), ctypes.c_bool(True), ctypes.byref(event),
                                ctypes.byref(terminate), ctypes.byref(early),
                                ctypes.byref(last))

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def host2_in_initialization(path):
    host = Host(path, start_values=None)
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    return host


def set_reals2(host, names, values):
    try:
        host.fmu.setReal([host.vars[n].valueReference for n in names], values)
    except FMICallException as exc:
        return exc.status
    return OK


def do_step2(host, t, h):
    f = host.fmu
    return f.dll.fmi2DoStep(ctypes.c_void_p(f.component), ctypes.c_double(t),
                            ctypes.c_double(h), ctypes.c_int(1))


def refusals(log, text):
    return [m for status, m in log if text in m]


@pytest.mark.parametrize("which", RUNTIMES)
def test_fmi2_a_set_call_with_one_refused_value_changes_nothing(which, request):
    host = host2_in_initialization(fmu_of(which, 2, request))
    (rho, rtol), log = host.get("rho", "rtol"), host.log
    assert set_reals2(host, ["rho", "rtol"], [2 * rho, -1.0]) == expected_status(which)
    assert len(refusals(log, RTOL_REFUSED)) == 1, log
    assert host.get("rho", "rtol") == [rho, rtol]  # rho not half-applied
    # the good value alone is kept: the call, not the value, was refused
    assert set_reals2(host, ["rho"], [2 * rho]) == OK
    assert host.get("rho") == [2 * rho]
    # a good rtol lifts the Python FMU's refusal (which, not being an Error status, refuses
    # the steps until then); the run then goes on
    assert set_reals2(host, ["rtol"], [rtol]) == OK
    host.fmu.exitInitializationMode()
    assert do_step2(host, 0.0, 0.1) == OK
    host.close()


@pytest.mark.parametrize("which", RUNTIMES)
def test_fmi3_a_set_call_with_one_refused_value_changes_nothing(which, request, tmp_path):
    host = Host3(fmu_of(which, 3, request), tmp_path)
    (rho, rtol), log = host.get("rho", "rtol"), host.log
    assert host.set(["rho", "rtol"], [2 * rho, -1.0]) == expected_status(which)
    assert len(refusals(log, RTOL_REFUSED)) == 1, log
    assert host.get("rho", "rtol") == [rho, rtol]
    # an array with one refused element: no element kept, nor the scalar before it
    q0 = host.get("q_0", elements=3)
    refused = host.set(["rho", "q_0"], [2 * rho, 1.2, math.nan, -math.pi / 3])
    assert refused == expected_status(which)
    assert refusals(log, "parameter `q2_0` must be finite, got nan"), log
    assert host.get("rho") == [rho] and host.get("q_0", elements=3) == q0
    assert host.set(["rho", "q_0"], [2 * rho, 1.2, 0.0, -math.pi / 3]) == OK
    assert host.get("rho") == [2 * rho] and host.get("q_0", elements=3)[0] == 1.2
    assert host.set(["rtol"], [rtol]) == OK  # as in FMI 2.0: lifts the Python refusal
    host.fmu.exitInitializationMode()
    assert host.do_step(0.0, 0.1) == OK
    host.close()


CURRENT_TIME = "the current communication point must be finite, got"
STEP_SIZE = "the communication step size must be"
BAD_STEPS = [(math.nan, 0.1, CURRENT_TIME, "nan"), (math.inf, 0.1, CURRENT_TIME, "inf"),
             (0.0, math.nan, STEP_SIZE, "nan"), (0.0, math.inf, STEP_SIZE, "inf")]


def assert_bad_steps_refused_as_arguments(which, do_step, n_refused, log):
    for t, h, argument, value in BAD_STEPS:
        assert do_step(t, h) == expected_status(which), (t, h)
        said = [m for m in refusals(log, argument) if f"got {value}" in m]
        assert said, (t, h, log)
        log.clear()
    assert n_refused() == 0  # not refused steps
    assert not refusals(log, "lies before the current time")
    assert do_step(0.0, 0.1) == OK  # the state is as it was: the next good step is taken


@pytest.mark.parametrize("which", RUNTIMES)
def test_fmi2_do_step_from_nan_is_an_error_not_a_refused_step(which, request):
    host = host2_in_initialization(fmu_of(which, 2, request))
    host.fmu.exitInitializationMode()
    assert_bad_steps_refused_as_arguments(
        which, lambda t, h: do_step2(host, t, h),
        lambda: host.get("n_refused")[0], host.log)
    assert host.get("n_refused") == [0]
    host.close()


@pytest.mark.parametrize("which", RUNTIMES)
def test_fmi3_do_step_from_nan_is_an_error_not_a_refused_step(which, request, tmp_path):
    host = Host3(fmu_of(which, 3, request), tmp_path)
    host.fmu.exitInitializationMode()
    assert_bad_steps_refused_as_arguments(which, host.do_step, host.n_refused, host.log)
    assert host.n_refused() == 0
    host.close()
