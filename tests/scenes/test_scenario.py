"""Scenario files: validation messages, runs through fmpy, written results."""
import json

import pytest

from cvfmu.cli import main

pytestmark = pytest.mark.integration

GOOD = """
fmu = "{fmu}"
stop_time = 5.0
step = 0.5
outputs = ["f1", "KE", "V2", "V3"]
[parameters]
rtol = 1e-8
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "reimpose"
parameters = {{ method = "reimpose" }}
checks = [{{ output = "max_abs_V", max = 1e-12 }}]
[[checks]]
output = "KE"
target = "initial"
relative = true
tolerance = 1e-5
[invariants]
f1 = 0.6
KE = "initial"
"""


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


STEERED = """
fmu = "{fmu}"
stop_time = 5.0
step = 0.1
outputs = ["u1", "u2", "u3", "V2", "V3"]
[parameters]
steer_input = true
[inputs]
F = 1.0
q4 = {{ time = [0.0, 5.0], values = [0.0, 1.0] }}
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "broken"
parameters = {{ q4_limit = 0.5 }}
{expect}
[[variants]]
name = "reimpose"
parameters = {{ method = "reimpose" }}
checks = [{{ output = "max_abs_V", max = 1e-12 }}]
[invariants]
u1 = "initial"
"""


def test_run_writes_csv_summary_plots_and_keeps_going_after_a_failed_variant(fmus, tmp_path,
                                                                            capsys):
    # "broken" passes its steering limit after t = 2.5 s; the others go on
    scenario = write(tmp_path, "small.toml", STEERED.format(fmu=fmus["Tricycle"], expect=""))
    results = tmp_path / "results"
    assert main(["run", "--quiet", str(scenario), "--results", str(results)]) == 1
    out = results / "small"
    for name in ("none.csv", "reimpose.csv", "broken.csv", "summary.json", "violation.png",
                 "invariants.png"):
        assert (out / name).is_file(), name
    header = (out / "reimpose.csv").read_text().splitlines()[0]
    assert header.startswith("time,") and "max_abs_V" in header
    summary = {v["variant"]: v for v in json.loads((out / "summary.json").read_text())["variants"]}
    assert summary["reimpose"]["status"] == "ok"
    assert all(c["passed"] for c in summary["reimpose"]["checks"])
    assert summary["reimpose"]["final"]["time"] == 5.0
    assert summary["reimpose"]["n_steps"] > 0 and "cpu_time" in summary["reimpose"]
    assert summary["broken"]["status"] == "failed"
    assert "q4_limit = 0.5" in summary["broken"]["message"]
    # q4 = t / 5 passes 0.5 after t = 2.5 s: the step from 2.6 s is the first refused
    assert "stopped at t = 2.6 s" in summary["broken"]["message"]  # rounded, not 2.600..01
    captured = capsys.readouterr()
    assert "small/broken: failed" in captured.err and "1 variant(s) failed" in captured.err
    assert "small/reimpose: ok" in captured.out
    # a later, invalid scenario does not touch what is already written
    bad = write(tmp_path, "bad.toml", GOOD.format(fmu=fmus["FourBar"]).replace(
        "stop_time = 5.0", "stop_time = -5.0"))
    assert main(["run", str(bad), "--results", str(results)]) == 2
    assert (out / "reimpose.csv").is_file()


def test_a_failure_the_scene_expects_passes(fmus, tmp_path, capsys):
    expect = 'expect_failure = "q4_limit = 0.5"'
    path = write(tmp_path, "expected.toml", STEERED.format(fmu=fmus["Tricycle"], expect=expect))
    assert main(["run", "--quiet", str(path), "--results", str(tmp_path / "r")]) == 0
    assert "expected/broken: failed" in capsys.readouterr().out
    # the same scene where the failure does not come is a failure
    path.write_text(STEERED.format(fmu=fmus["Tricycle"], expect=expect).replace(
        "stop_time = 5.0", "stop_time = 2.0"))  # q4 reaches 0.4 only
    assert main(["run", "--quiet", str(path), "--results", str(tmp_path / "r")]) == 1
    assert "expects a failure naming 'q4_limit = 0.5'" in capsys.readouterr().err


@pytest.mark.parametrize("change, words", [
    (("step = 0.5", "step = 0.5\ncolour = 'red'"), ["colour", "unknown key", "expected one of"]),
    (("stop_time = 5.0", "stop_time = 'long'"), ["stop_time", "'long'", "must be a number"]),
    (("stop_time = 5.0", "stop_time = -5.0"), ["stop_time", "-5.0", "positive"]),
    (("rtol = 1e-8", "rtol = 'tight'"), ["rtol", "'tight'", "number", "Real parameter"]),
    (('"f1", "KE"', '"f1", "KE", "speed"'), ["speed", "not an output", "f1"]),
    (("[parameters]", "[inputs]\nforce = 1.0\n[parameters]"), ["force", "not an input", "torque"]),
])
def test_bad_scenario_stops_with_one_line_naming_file_key_value(fmus, tmp_path, capsys, change,
                                                                words):
    text = GOOD.format(fmu=fmus["FourBar"]).replace(*change)
    path = write(tmp_path, "bad.toml", text)
    assert main(["run", str(path), "--results", str(tmp_path / "r")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert str(path) in lines[0]
    for word in words:
        assert word in lines[0], lines[0]
    assert not (tmp_path / "r").exists()


def test_missing_fmu_file_is_named(tmp_path, capsys):
    path = write(tmp_path, "nofmu.toml", GOOD.format(fmu="NoSuch"))
    assert main(["validate", str(path), "--fmus", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "fmu" in err and "NoSuch" in err and "cvfmu build" in err


def test_paper_scenarios_validate(fmus, capsys):
    from tests.paths import ROOT

    scenarios = sorted((ROOT / "scenarios" / "paper").glob("*.toml"))
    assert scenarios
    fmu_dir = str(next(iter(fmus.values())).parent)
    assert main(["validate", *map(str, scenarios), "--fmus", fmu_dir]) == 0


def test_six_planted_problems_are_six_lines_of_one_pass(fmus, tmp_path, capsys):
    text = GOOD.format(fmu=fmus["FourBar"])
    for old, new in (("stop_time = 5.0", "stop_time = -5.0"), ("step = 0.5", "step = 0.0"),
                     ('"f1", "KE"', '"f1", "KE", "speed"'),
                     ("rtol = 1e-8", 'rtol = 1e-8\nlA = -1.0\nintegrator = "RK99"'),
                     ('method = "reimpose"', 'method = "reimpos"')):
        assert old in text
        text = text.replace(old, new)
    path = write(tmp_path, "six.toml", text)
    assert main(["validate", str(path), "--fmus", str(fmus["FourBar"].parent)]) == 6
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 6, lines
    for words in (["stop_time", "-5.0"], ["step", "0.0"], ["speed", "not an output"],
                  ["parameters:", "parameter `lA`", "positive [m]", "got -1"],
                  ["parameters:", "`integrator`", "RK99"],
                  ["variant 'reimpose'", "`method`", "'reimpos'"]):
        assert any(all(w in line for w in words) for line in lines), (words, lines)


def test_an_impossible_four_bar_is_refused_before_a_run_with_its_reason(fmus, tmp_path,
                                                                       capsys):
    text = GOOD.format(fmu=fmus["FourBar"]).replace(
        "rtol = 1e-8", "rtol = 1e-8\nlD = 1.0\nlA = 0.1\nlB = 0.1\nlC = 0.1")
    path = write(tmp_path, "impossible.toml", text)
    assert main(["validate", str(path), "--fmus", str(fmus["FourBar"].parent)]) == 1
    err = capsys.readouterr().err
    assert "cannot close in any position: lD = 1 m > lA + lB + lC = 0.3 m" in err
    assert "np.float64" not in err


def test_an_input_is_recorded_as_the_fmu_was_given_it(fmus, tmp_path):
    """`outputs` may name an input: its column at each communication point is the value the
    FMU held over the step that ended there (sampled at the step's start, a CSV input
    interpolated linearly, as the scene format says)."""
    import numpy as np

    (tmp_path / "torque.csv").write_text("time,torque\n0.0,0.0\n2.0,0.02\n")
    scene = write(tmp_path, "recorded.toml", f"""
fmu = "{fmus['FourBar']}"
stop_time = 2.0
step = 0.1
outputs = ["q1", "torque"]
[inputs]
torque = "torque.csv"
""")
    results = tmp_path / "results"
    assert main(["run", "--quiet", str(scene), "--results", str(results)]) == 0
    data = np.genfromtxt(results / "recorded" / "default.csv", delimiter=",", names=True)
    held = 0.01 * np.concatenate([[0.0], data["time"][:-1]])
    np.testing.assert_allclose(data["torque"], held, rtol=0, atol=1e-15)


def test_a_csv_input_with_a_non_finite_value_is_refused_naming_the_file(fmus, tmp_path, capsys):
    """A scene's CSV tables are checked as the API's are: a NaN is refused before the run,
    the line naming the scene, the input and the CSV file."""
    (tmp_path / "torque.csv").write_text("time,torque\n0.0,0.0\n1.0,nan\n")
    scene = write(tmp_path, "nan_input.toml", f"""
fmu = "{fmus['FourBar']}"
stop_time = 2.0
step = 0.1
outputs = ["q1"]
[inputs]
torque = "torque.csv"
""")
    assert main(["validate", str(scene)]) == 1
    err = capsys.readouterr().err
    assert "nan_input.toml: inputs: input `torque`" in err
    assert "torque.csv" in err and "values finite" in err


def test_a_lone_variants_own_bad_value_is_named_as_the_variants(fmus, tmp_path, capsys):
    scene = write(tmp_path, "lone.toml", f"""
fmu = "{fmus['FourBar']}"
stop_time = 1.0
step = 0.1
outputs = ["q1"]
[[variants]]
name = "fast"
parameters = {{ rtol = -1e-6 }}
""")
    assert main(["validate", str(scene)]) == 1
    assert "lone.toml: variant 'fast': parameter `rtol` must be positive, got -1e-06" \
        in capsys.readouterr().err


def test_a_misspelt_check_output_is_named_with_its_likely_spelling(fmus, tmp_path, capsys):
    scene = write(tmp_path, "typo.toml", f"""
fmu = "{fmus['FourBar']}"
stop_time = 1.0
step = 0.1
outputs = ["q1"]
[[checks]]
output = "max_abs_v"
max = 1e-12
[[plots]]
name = "speed"
outputs = ["u1"]
""")
    assert main(["validate", str(scene)]) == 2
    err = capsys.readouterr().err
    assert "check: 'max_abs_v' is not an output or input of FourBar.fmu; did you mean " \
           "'max_abs_V'?" in err
    assert "plots 'speed': 'u1' needs it among `outputs` (add it there)" in err


def test_a_constant_input_that_is_not_finite_is_refused(fmus, tmp_path, capsys):
    scene = write(tmp_path, "nan_constant.toml", f"""
fmu = "{fmus['FourBar']}"
stop_time = 1.0
step = 0.1
outputs = ["q1"]
[inputs]
torque = nan
""")
    assert main(["validate", str(scene)]) == 1
    assert "inputs: input `torque`: time must be finite" in capsys.readouterr().err
