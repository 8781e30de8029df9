"""The bound on the work of one step (issue 24): a runaway input is refused, not integrated
for ever.

One advance (one doStep) takes at most max(max_steps, max_steps_per_second * its interval)
accepted integration steps; past it the step is refused with the state kept (Python: a
StepFailure, the FMU's Discard; C: a nonzero return), and the message names the bound.
The runaway case is the four-bar with a torque of 1e12 N.m (a wrong unit) at the FMU's
default settings and fmpy's default step (the default experiment's 0.1 s).
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

import cvfmu
from cvfmu.engine.simulation import MAX_STEPS, MAX_STEPS_PER_SECOND, step_bound

from fmu_host import Host

RUNTIME = Path(cvfmu.__file__).parent / "native" / "runtime"
RUNAWAY = {"torque": 1e12}
STEP = 0.1  # fmpy's default: the FourBar's default experiment's step size
BOUND = step_bound(MAX_STEPS, MAX_STEPS_PER_SECOND, STEP)
CAUSE = ("a stiff or runaway input, or Baumgarte gains past the explicit integrator's "
         "limit")


def assert_names_the_bound(message):
    assert "refused" in message and "integration steps did not reach it" in message
    assert f"max_steps = {MAX_STEPS!r}" in message
    assert f"max_steps_per_second = {MAX_STEPS_PER_SECOND!r}" in message
    assert re.search(r"at t = \S+ s with step size \S+ s", message)
    assert CAUSE in message


def test_the_c_defaults_are_the_python_defaults():
    header = (RUNTIME / "cvfmu_sim.h").read_text()
    assert f"#define CVFMU_MAX_STEPS {MAX_STEPS!r}" in header
    assert f"#define CVFMU_MAX_STEPS_PER_SECOND {MAX_STEPS_PER_SECOND!r}" in header


def test_the_bound_is_the_larger_of_the_two():
    assert step_bound(100.0, 1000.0, 0.01) == 100.0
    assert step_bound(100.0, 1000.0, 10.0) == 10000.0
    assert step_bound(1e300, 1.0, 1.0) == 1e15  # the cap both runtimes share


def test_simulate_refuses_the_runaway_naming_the_bound():
    r = cvfmu.simulate("fourbar", STEP, inputs=RUNAWAY)  # 1e4 steps: seconds
    assert r.info["status"] == "failed"
    assert_names_the_bound(r.info["message"])
    assert "step to t = 0.1 s refused" in r.info["message"]


def test_a_small_max_steps_refuses_a_sane_run():
    r = cvfmu.simulate("fourbar", 1.0, max_steps=5.0, max_steps_per_second=1.0)
    assert r.info["status"] == "failed"
    assert "5 integration steps did not reach it" in r.info["message"]
    assert "max_steps = 5.0" in r.info["message"]
    assert cvfmu.simulate("fourbar", 1.0).info["status"] != "failed"  # the default does not


@pytest.mark.parametrize("value", [0.0, -1.0, float("inf")])
def test_a_bound_that_is_not_a_positive_number_is_refused(value):
    with pytest.raises(cvfmu.ParameterError, match="option `max_steps` must be positive, got"):
        cvfmu.Options(max_steps=value)


def runaway_through_fmpy(path):
    """fmpy.simulate_fmu on the runaway at its defaults: the result (None where fmpy
    raised), what it raised, and the FMU's log."""
    log, result, error = [], None, ""
    try:
        result = simulate_fmu(str(path), start_values=RUNAWAY, debug_logging=True,
                              logger=lambda *args: log.append(args[-1].decode(
                                  errors="replace")))
    except FMICallException as exc:
        error = str(exc)
    return result, error, log


def runaway_step_by_step(path):
    """The first doStep of the runaway, then the counters: the state as it was."""
    host = Host(path, start_values=RUNAWAY)
    with pytest.raises(FMICallException) as info:
        host.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=STEP)
    assert "discard" in str(info.value).lower()
    n_steps, n_refused = host.get("n_steps", "n_refused")
    messages = [m for _, m in host.log]
    host.close()
    return n_steps, n_refused, messages


@pytest.mark.parametrize("which", ["python", "native"])
def test_the_fmus_refuse_the_runaway_through_fmpy(which, fmus, request):
    path = fmus["FourBar"] if which == "python" else request.getfixturevalue("native_fourbar")
    result, error, log = runaway_through_fmpy(path)
    # both FMUs answer fmi2Terminated = true after the Discard (fmpy's protocol): fmpy ends
    # the result early, at the last successful time (the start), and keeps its rows
    assert error == "" and result is not None and result["time"][-1] == 0.0
    refusals = [m for m in log if "integration steps did not reach it" in m]
    assert len(refusals) == 1, log
    assert_names_the_bound(refusals[0])
    assert "step to t = 0.1 s refused" in refusals[0]
    assert f"{BOUND:.9g} integration steps" in refusals[0]


def test_both_fmus_give_the_same_refusal_and_keep_the_state(fmus, native_fourbar):
    python = runaway_step_by_step(fmus["FourBar"])
    native = runaway_step_by_step(native_fourbar)
    for n_steps, n_refused, messages in (python, native):
        assert n_steps == 0 <= BOUND  # the state as it was before the refused step
        assert n_refused == 1
        assert any("integration steps did not reach it" in m for m in messages)

    def refusal(messages):
        text = next(m for m in messages if "integration steps did not reach it" in m)
        return text[text.index("step to t"):]  # after the FMU's own prefix

    py, c = refusal(python[2]), refusal(native[2])
    # the same text, but for the time and step size reached, which the runtimes reach by
    # their own rounding of a runaway integration
    pattern = r"at t = \S+ s with step size \S+ s"
    assert re.sub(pattern, "", py) == re.sub(pattern, "", c)


@pytest.mark.parametrize("which", ["python", "native"])
def test_max_steps_is_a_variable_of_both_fmus_and_bounds_a_run_through_fmpy(which, fmus,
                                                                           request):
    """max_steps and max_steps_per_second are FMU parameters: set to 2 and 1 they refuse a
    sane communication step of 0.5 s (about 10 accepted steps at rtol 1e-12: 21 over the
    second), where the defaults take it; fmpy keeps the rows up to the last successful time,
    and the refusal names the bound set."""
    from fmpy import read_model_description

    path = fmus["FourBar"] if which == "python" else request.getfixturevalue("native_fourbar")
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    for name in ("max_steps", "max_steps_per_second"):
        assert names[name].causality == "parameter" and names[name].type == "Real"
    assert float(names["max_steps"].start) == MAX_STEPS
    log = []
    r = simulate_fmu(str(path), stop_time=1.0, output_interval=0.5,
                     start_values={"max_steps": 2.0, "max_steps_per_second": 1.0,
                                   "rtol": 1e-12},
                     debug_logging=True,  # pythonfmu forwards no message without it
                     logger=lambda *args: log.append(args[-1].decode(errors="replace")))
    assert r["time"][-1] < 1.0  # ended early, rows kept
    refusals = [m for m in log if "integration steps did not reach it" in m]
    assert refusals and "max_steps = 2.0" in refusals[0], log
    full = simulate_fmu(str(path), stop_time=1.0, output_interval=0.5,
                        start_values={"rtol": 1e-12})
    assert full["time"][-1] == pytest.approx(1.0)
