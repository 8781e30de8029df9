"""Issue 24: `cvfmu validate` finds every problem of a scene in one pass, whatever its kind;
`cvfmu run` runs the good variants of a scene and fails the bad ones by name."""
import json

import pytest

from cvfmu.cli import main

pytestmark = pytest.mark.integration

SCENE = """
fmu = "FourBar"
stop_time = {stop_time}
step = {step}
{extra}
outputs = ["f1", "KE", "V2", "V3"{more_outputs}]
[parameters]
rtol = 1e-8
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "reimpose"
parameters = {{ method = "{method}" }}
[[variants]]
name = "impossible"
parameters = {{ lD = 1.0, lA = 0.1, lB = 0.1, lC = 0.1 }}
[[checks]]
output = "KE"
target = "initial"
relative = true
tolerance = 1e-5
"""


def fmu_dir(fmus):
    return str(fmus["FourBar"].parent)


def test_six_kinds_of_problem_are_six_lines_of_one_validate(fmus, tmp_path, capsys):
    """An unknown key, a wrong type, a negative step, an unknown output, a misspelt method
    and an impossible start in one variant: none hides another."""
    path = tmp_path / "six.toml"
    path.write_text(SCENE.format(stop_time="'long'", step=-0.5, extra='colour = "red"',
                                 more_outputs=', "speed"', method="reimpos"))
    assert main(["validate", str(path), "--fmus", fmu_dir(fmus)]) == 6
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 6, lines
    assert all(line.startswith(f"{path}: ") for line in lines), lines
    for words in (["unknown key `colour`", "expected one of", "stop_time"],
                  ["key `stop_time` = 'long'", "must be a number"],
                  ["key `step` = -0.5", "must be a positive time in s"],
                  ["outputs: 'speed' is not an output or input of FourBar.fmu", "f1"],
                  ["variant 'reimpose'", "`method` must be one of", "reimpose",
                   "got 'reimpos'"],
                  ["variant 'impossible'", "cannot close in any position",
                   "lD = 1 m > lA + lB + lC = 0.3 m"]):
        assert sum(all(w in line for w in words) for line in lines) == 1, (words, lines)
    assert "ok" not in captured.out


def test_one_bad_variant_among_good_ones_is_failed_by_name_and_the_others_run(
        fmus, tmp_path, capsys):
    path = tmp_path / "onebad.toml"
    path.write_text(SCENE.format(stop_time=2.0, step=0.5, extra="", more_outputs="",
                                 method="reimpose"))
    assert main(["validate", str(path), "--fmus", fmu_dir(fmus)]) == 1
    capsys.readouterr()
    results = tmp_path / "results"
    code = main(["run", "--quiet", str(path), "--fmus", fmu_dir(fmus),
                 "--results", str(results)])
    captured = capsys.readouterr()
    assert code == 1, captured
    assert "onebad/none: ok" in captured.out and "onebad/reimpose: ok" in captured.out
    assert "onebad/impossible: failed: not run: variant 'impossible': the four-bar cannot " \
           "close in any position" in captured.err
    assert "1 variant(s) failed" in captured.err
    out = results / "onebad"
    assert (out / "none.csv").is_file() and (out / "reimpose.csv").is_file()
    assert not (out / "impossible.csv").exists()
    summary = {v["variant"]: v for v in json.loads((out / "summary.json").read_text())
               ["variants"]}
    assert summary["none"]["status"] == summary["reimpose"]["status"] == "ok"
    assert summary["impossible"]["status"] == "failed"
    assert "cannot close" in summary["impossible"]["refused"][0]


def test_a_problem_of_the_whole_scene_still_refuses_it(fmus, tmp_path, capsys):
    """A bad common value (or a bad key) is the scene's: nothing runs, every problem named."""
    path = tmp_path / "whole.toml"
    path.write_text(SCENE.format(stop_time=2.0, step=0.5, extra="", more_outputs=', "speed"',
                                 method="reimpos"))
    results = tmp_path / "results"
    assert main(["run", "--quiet", str(path), "--fmus", fmu_dir(fmus),
                 "--results", str(results)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 3, lines  # the output, and the two bad variants as validate says
    assert "'speed' is not an output" in lines[0]
    assert not results.exists()


def test_an_unusable_value_skips_only_the_checks_that_need_it(fmus, tmp_path, capsys):
    """A variant table with an unknown key is still checked for the rest (its parameters,
    its checks), and a check table with one bad key still has its output checked."""
    path = tmp_path / "partial.toml"
    path.write_text(f"""
fmu = "FourBar"
stop_time = 1.0
step = 0.1
outputs = ["q1"]
[[variants]]
name = "fast"
speed = 3
parameters = {{ rtol = -1e-6 }}
checks = [{{ output = "max_abs_v", max = 1e-12, colour = "red" }}]
[[variants]]
name = "slow"
""")
    assert main(["validate", str(path), "--fmus", fmu_dir(fmus)]) == 4
    err = capsys.readouterr().err
    assert "variants[0]: unknown key `speed`" in err
    assert "variants[0].checks[0]: unknown key `colour`" in err
    assert "check: 'max_abs_v' is not an output or input of FourBar.fmu; did you mean " \
           "'max_abs_V'?" in err
    assert "variant 'fast': parameter `rtol` must be positive, got -1e-06" in err


def test_a_wrong_type_among_the_parameters_leaves_the_others_checked(fmus, tmp_path, capsys):
    path = tmp_path / "types.toml"
    path.write_text("""
fmu = "FourBar"
stop_time = 1.0
step = 0.1
outputs = ["q1"]
[parameters]
rtol = "tight"
lA = -1.0
""")
    assert main(["validate", str(path), "--fmus", fmu_dir(fmus)]) == 2
    err = capsys.readouterr().err
    assert "`rtol` = 'tight' must be a number (Real parameter)" in err
    assert "parameters: parameter `lA`" in err and "got -1" in err


def test_a_variant_left_unchecked_does_not_make_anothers_problem_the_scenes(fmus, tmp_path,
                                                                            capsys):
    """A variant whose effects are wrong is not put through the FMU; the other's bad value
    stays its own, not a `parameters:` problem of every variant."""
    path = tmp_path / "attributed.toml"
    path.write_text("""
fmu = "FourBar"
stop_time = 1.0
step = 0.5
outputs = ["f1"]
[[variants]]
name = "typo"
parameters = { method = "reimpos" }
[[variants]]
name = "effects"
effects = ["nope"]
""")
    assert main(["validate", str(path), "--fmus", fmu_dir(fmus)]) == 2
    err = capsys.readouterr().err
    assert "variant 'typo': parameter `method` must be one of" in err
    assert "variant 'effects': effect 'nope' is not an effect" in err
    assert "parameters:" not in err
