"""The Python API: result shape, and clear errors for bad input."""
import math

import numpy as np
import pytest

import cvfmu


def test_result_is_a_structured_array_with_time_first():
    r = cvfmu.simulate("fourbar", 2.0, output_interval=0.5)
    assert r.dtype.names[0] == "time"
    np.testing.assert_allclose(r["time"], [0, 0.5, 1.0, 1.5, 2.0], atol=0)
    for key in ("n_steps", "n_rhs", "max_abs_V", "cpu_time", "status"):
        assert key in r.info
    assert r.info["n_steps"] == r["n_steps"][-1] > 0


@pytest.mark.parametrize("kwargs, words", [
    (dict(mechanism="fourbar", parameters={"lA": -0.2}), ["lA", "-0.2", "positive"]),
    (dict(mechanism="tricycle", parameters={"mA": 0.0}), ["parameter `mA`", "got 0", "positive [kg]"]),
    (dict(mechanism="fourbar", start={"u1": math.nan}), ["u1", "nan", "finite"]),
    (dict(mechanism="fourbar", start={"u7": 1.0}), ["u7", "u1"]),
    (dict(mechanism="fourbar", method="magic"), ["method", "magic", "reimpose"]),
    (dict(mechanism="fourbar", integrator="Euler"), ["integrator", "Euler", "kutta_merson"]),
    (dict(mechanism="bicycle"), ["mechanism", "bicycle", "fourbar"]),
    (dict(mechanism="fourbar", parameters={"mass": 1.0}), ["mass", "rho"]),
    (dict(mechanism="fourbar", rtol=-1e-6), ["rtol", "-1e-06", "positive"]),
    (dict(mechanism="tricycle", project_positions=True), ["project_positions"]),
    (dict(mechanism="tricycle", method="baumgarte", alpha=[1, 2, 3]), ["alpha", "2"]),
])
def test_bad_input_raises_value_error_naming_it(kwargs, words):
    mechanism = kwargs.pop("mechanism")
    with pytest.raises(ValueError) as info:
        cvfmu.simulate(mechanism, 1.0, **kwargs)
    for word in words:
        assert word in str(info.value)


def test_a_failed_step_ends_the_run_with_a_reason_not_a_crash():
    r = cvfmu.simulate("tricycle", 1.0, inputs={"q4": 1.55}, output_interval=0.5)
    assert r.info["status"] == "failed"
    assert "q4" in r.info["message"] and len(r) == 1


def test_a_diagnostic_that_was_not_computed_reads_nan_not_zero():
    r = cvfmu.simulate("fourbar", 1.0, outputs=["f1", "KE"])
    assert np.isnan(r.info["max_abs_V"]) and np.isnan(r.info["max_residual"])
    tracked = cvfmu.simulate("fourbar", 1.0, outputs=["f1", "max_abs_V"])
    assert 0 < tracked.info["max_abs_V"] < 1e-12  # computed: rounding, not zero


def test_a_native_build_without_a_compiler_says_so_in_one_line(monkeypatch, capsys, tmp_path):
    """No C compiler (or no cmake): `cvfmu build --native` fails at once with one line that
    names what is missing and the way out, before anything is derived or built."""
    import shutil

    from cvfmu import cli

    monkeypatch.setattr(shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    code = cli.main(["build", "--native", "models/benchmarks/pendulum.py", "--dest",
                     str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1   # the command line's exit code for bad use
    assert "needs a C compiler (cc, gcc or clang) and cmake" in err[0]
    assert "without --native" in err[0]
    assert not list(tmp_path.iterdir())


def test_start_values_take_the_fmus_names_too():
    """`start={"q1_0": ...}` is what the FMU calls `start={"q1": ...}`: the same run; both
    for one quantity is refused, naming it."""
    by_name = cvfmu.simulate("fourbar", 1.0, start={"q1": 0.9, "u1": 1.5})
    by_fmu_name = cvfmu.simulate("fourbar", 1.0, start={"q1_0": 0.9, "u1_0": 1.5})
    np.testing.assert_array_equal(by_name["q1"], by_fmu_name["q1"])
    assert by_name["q1"][0] == 0.9
    with pytest.raises(cvfmu.errors.ParameterError, match="start value of q1 given twice"):
        cvfmu.simulate("fourbar", 1.0, start={"q1": 0.9, "q1_0": 0.8})
    with pytest.raises(cvfmu.errors.ParameterError, match=r"each also as <name>_0"):
        cvfmu.simulate("fourbar", 1.0, start={"q9_0": 0.1})


def test_the_command_line_says_its_version(capsys):
    from cvfmu import cli

    with pytest.raises(SystemExit) as ended:
        cli.main(["--version"])
    assert ended.value.code == 0
    assert capsys.readouterr().out.strip() == f"cvfmu {cvfmu.__version__}"


def test_inputs_take_a_csv_file_a_table_or_a_function_of_time(tmp_path):
    """The same torque history three ways gives the same run; each is sampled at the start
    of an output interval and held over it, as an FMU host does (so a ramp given as a
    function equals the table of its samples)."""
    ramp = lambda t: 0.01 * t  # noqa: E731
    times = np.arange(0.0, 2.01, 0.1)
    csv = tmp_path / "torque.csv"
    rows = "".join(f"{float(t)!r},{float(ramp(t))!r}\n" for t in times)
    csv.write_text("time,torque\n" + rows)
    runs = [cvfmu.simulate("fourbar", 2.0, output_interval=0.1, inputs={"torque": spec},
                           parameters={"crank_torque": True})
            for spec in (ramp, (times, ramp(times)), str(csv))]
    for other in runs[1:]:
        np.testing.assert_allclose(other["q1"], runs[0]["q1"], rtol=0, atol=1e-13)
    constant = cvfmu.simulate("fourbar", 2.0, output_interval=0.1, inputs={"torque": 0.0},
                              parameters={"crank_torque": True})
    assert np.max(np.abs(runs[0]["u1"] - constant["u1"])) > 1e-4  # the torque acted


@pytest.mark.parametrize("spec, words", [
    ("nowhere.csv", ["torque", "no CSV file", "nowhere.csv"]),
    (("a", "b"), ["torque", "must hold numbers"]),
    (([0.0, 1.0], [1.0]), ["torque", "same length"]),
    (lambda t: 1 / 0, ["torque", "ZeroDivisionError", "t = 0"]),
    ({"time": [0]}, ["torque", "a CSV file path", "a function of time"]),
])
def test_a_bad_input_form_names_the_input_and_the_forms_allowed(spec, words):
    with pytest.raises(cvfmu.errors.ParameterError) as info:
        cvfmu.simulate("fourbar", 1.0, output_interval=0.1, inputs={"torque": spec},
                       parameters={"crank_torque": True})
    for word in words:
        assert word in str(info.value)


def test_a_varying_input_needs_an_output_interval():
    with pytest.raises(cvfmu.errors.ParameterError, match="give `output_interval`"):
        cvfmu.simulate("fourbar", 1.0, inputs={"torque": lambda t: t})


def test_an_input_named_in_outputs_is_recorded_as_held_over_each_interval():
    """The row at t_k holds the value sampled at t_(k-1) (the start of the interval that ends
    there); the first row the value at 0."""
    interval = 0.25
    r = cvfmu.simulate("fourbar", 2.0, output_interval=interval,
                       inputs={"torque": lambda t: 1e-4 * t}, outputs=["torque", "q1"],
                       parameters={"crank_torque": True})
    sampled_at = np.concatenate([[0.0], r["time"][:-1]])
    np.testing.assert_allclose(r["torque"], 1e-4 * sampled_at, rtol=0, atol=1e-18)
    assert "torque" not in cvfmu.simulate("fourbar", 0.5).dtype.names  # only where named


def test_every_option_of_every_subcommand_is_described():
    import argparse

    from cvfmu import cli

    parser = cli.make_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(commands.choices) == {"build", "run", "validate", "study", "tune", "host-env", "report"}
    for name, sub in commands.choices.items():
        for action in sub._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"cvfmu {name} {action.dest}: no help text"


@pytest.mark.parametrize("text, words", [
    ("# a comment\ntime,torque\n0,0\n", ["first line must be the header time,torque",
                                          "Line #2"]),
    ("time,torque\n0,0\n2,1\n1,1\n",
     ["row 3 of the table, line 4 of the file (time 1.0, value 1.0)"]),
])
def test_a_malformed_csv_input_says_what_to_fix(tmp_path, text, words):
    csv = tmp_path / "torque.csv"
    csv.write_text(text)
    with pytest.raises(cvfmu.errors.ParameterError) as info:
        cvfmu.simulate("fourbar", 1.0, output_interval=0.1, inputs={"torque": str(csv)})
    assert "torque.csv" in str(info.value)
    for word in words:
        assert word in str(info.value)
