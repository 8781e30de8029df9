"""A Python FMU and a native FMU of the same model file refuse a bad value with the same
words, through fmpy with its defaults (no debug logging): the words a user reads do not depend
on the runtime. What the host then does differs, and is fixed here: the native FMU returns
fmi2Error from the setter and fmpy raises; pythonfmu lets a Python FMU return no Error, so its
FMU prints the message, refuses the step (Discard) and fmpy returns the rows up to it."""
import pytest
from fmu_host import run_with_fmpy_defaults

STOP = 1.0  # the stop time of fmu_host.DEFAULT_RUN

#: what each FMU says: the value's declaration in words (hand-written here, not read back
#: from the FMUs); the method lists are each FMU's own choices, in the same order
CASES = [
    ({"lA": -1.0}, "parameter `lA` must be positive [m], got -1", None),
    ({"method": "warp"},
     "parameter `method` must be one of none, baumgarte, reimpose, eliminate, got 'warp'",
     "parameter `method` must be one of none, baumgarte, reimpose, got 'warp'"),
    ({"u1_0": float("nan")}, "parameter `u1_0` must be finite, got nan", None),
    ({"torque": float("nan")}, "input `torque` must be finite, got nan", None),
    ({"rtol": -1e-6}, "parameter `rtol` must be positive, got -1e-06", None),
]


def _run(fmu, start):
    done = run_with_fmpy_defaults(fmu, start)
    assert done.returncode == 0, done.stderr[-2000:]  # the host never crashes
    return done.stdout.strip().splitlines()[-1], done.stdout + done.stderr


@pytest.mark.parametrize("start, python_text, native_text", CASES,
                         ids=[next(iter(c[0])) for c in CASES])
def test_python_and_native_fmus_refuse_a_bad_value_with_the_same_words(
        model_fmus, native_fourbar, start, python_text, native_text):
    native_text = native_text or python_text
    outcome, printed = _run(model_fmus["FourBarSym"], start)
    assert f"FourBarSym: error: {python_text}" in printed
    kind, rows, t_last, refused = outcome.split()
    # pythonfmu's setter cannot answer fmi2Error: the result stops at the refused step
    assert kind == "returned" and float(t_last) < STOP and float(refused) >= 1
    if "torque" not in start:   # a bad parameter: not one step taken
        assert float(t_last) == 0.0

    outcome, printed = _run(native_fourbar, start)
    assert f"[ERROR] {native_text}" in printed  # fmpy's default logger prints Errors
    assert outcome.startswith("raised 3 fmi2Set")  # fmi2Error from the setter: fmpy raises
