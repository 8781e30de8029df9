"""Absurd scenes refused by `cvfmu validate` (and so by `cvfmu run`, which validates first),
each problem one line naming the file, the key, the value and what is expected, no traceback:
a communication-point count past the limit, paths too long for the file system, the scene's
own keys written inside one of its tables."""
import os
import subprocess
import sys

import pytest

from cvfmu.scenes import schema
from tests.paths import ROOT

pytestmark = pytest.mark.integration

SCENE = """
fmu = "{fmu}"
stop_time = {stop_time}
step = {step}
outputs = ["f1", "KE"]
"""


def cvfmu(*args, timeout=120):
    """The command line as a user runs it: (exit code, stdout, stderr)."""
    done = subprocess.run([sys.executable, "-m", "cvfmu.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)
    return done.returncode, done.stdout, done.stderr


def cvfmu_here(capsys, *args):
    """The same command in this process (the parametrized cases: a process each would cost a
    second apiece): (exit code, stdout, stderr)."""
    from cvfmu.cli import main

    capsys.readouterr()
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("stop_time, step, count", [
    ("1e308", "1e-300", "1e+608"),  # stop_time / step overflows: said by its decades
    ("1000.0", "1e-9", "1e+12"),
])
def test_a_point_count_past_the_limit_is_refused_with_the_count_and_a_step(
        fmus, tmp_path, stop_time, step, count):
    path = tmp_path / "absurd.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=stop_time, step=step))
    code, _, err = cvfmu("validate", path)
    line = one_line(err)
    assert code == 1
    for words in (str(path), f"key `step` = {float(step)!r}", f"{count} communication points",
                  f"{schema.MAX_POINTS:,}", "choose a step of at least"):
        assert words in line, (words, line)
    # `cvfmu run` refuses it at once (before, it hung printing nothing)
    code, _, err = cvfmu("run", path, "--results", tmp_path / "r", timeout=60)
    assert code == 2 and one_line(err) == line


def test_the_largest_point_count_allowed_is_the_limit(fmus, tmp_path):
    path = tmp_path / "limit.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=float(schema.MAX_POINTS),
                                 step=1.0))
    code, out, err = cvfmu("validate", path)
    assert (code, err) == (0, "") and "ok" in out
    path.write_text(path.read_text().replace("step = 1.0", "step = 0.999"))
    code, _, err = cvfmu("validate", path)
    assert code == 1 and "1e+07 communication points" in one_line(err)


def test_a_study_step_past_the_limit_is_refused(fmus, tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1000.0, step=1.0)
                    + "[study]\nstep = 1e-9\n")
    code, _, err = cvfmu("validate", path)
    line = one_line(err)
    assert code == 1
    assert "study: key `step` = 1e-09 makes stop_time / step = 1e+12" in line, line


def _limits(folder):
    return os.pathconf(folder, "PC_NAME_MAX"), os.pathconf(folder, "PC_PATH_MAX")


def test_an_fmu_name_too_long_for_the_file_system_is_one_line(fmus, tmp_path):
    name_max, path_max = _limits(tmp_path)
    path = tmp_path / "long.toml"
    path.write_text(SCENE.format(fmu="x" * (name_max + 45), stop_time=1.0, step=0.1))
    code, _, err = cvfmu("validate", path, "--fmus", fmus["FourBar"].parent)
    line = one_line(err)
    assert code == 1
    for words in (str(path), "key `fmu` = 'xxxx", f"({name_max + 45} characters)",
                  f"{name_max + 49} bytes", f"limit of {name_max} (NAME_MAX",
                  os.strerror(36)):
        assert words in line, (words, line)
    # a path of short names, too long as a whole
    deep = "/".join(["y" * 200] * (path_max // 200 + 1)) + ".fmu"
    path.write_text(SCENE.format(fmu=deep, stop_time=1.0, step=0.1))
    code, _, err = cvfmu("run", path, "--fmus", fmus["FourBar"].parent, "--results",
                         tmp_path / "r")
    line = one_line(err)
    assert code == 2
    assert "key `fmu` = 'yyyy" in line and f"limit of {path_max} (PATH_MAX" in line, line


def test_a_csv_input_or_a_scene_file_named_too_long_is_one_line(fmus, tmp_path):
    name_max, _ = _limits(tmp_path)
    path = tmp_path / "csv.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1)
                    + f'[inputs]\ntorque = "{"t" * (name_max + 1)}.csv"\n')
    code, _, err = cvfmu("validate", path)
    line = one_line(err)
    assert code == 1
    assert "inputs: input `torque` = 'tttt" in line and "NAME_MAX" in line, line
    too_long = tmp_path / ("s" * (name_max + 1) + ".toml")
    code, _, err = cvfmu("validate", too_long)
    line = one_line(err)
    assert code == 1 and "no scenario file can be named so" in line and "NAME_MAX" in line


def test_a_key_after_invariants_is_said_to_belong_before_it(fmus, tmp_path):
    """The issue's case: TOML puts `effects` written after [invariants] in that table."""
    path = tmp_path / "misplaced.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1)
                    + '[invariants]\nf1 = 0.6\neffects = ["friction"]\n')
    code, _, err = cvfmu("validate", path)
    line = one_line(err)
    assert code == 1
    assert line == (f"{path}: invariants: key `effects` = ['friction'] is a key of the scene, "
                    f"not of [invariants]; did you mean to put `effects` before "
                    f"[invariants]?")


#: a table of each kind the schema has, with what it holds well-placed (the FourBar's names)
TABLES = {
    "parameters": "rtol = 1e-8",
    "inputs": "torque = 0.0",
    "sweep": 'method = ["none", "reimpose"]',
    "variants": 'name = "none"',
    "checks": 'output = "f1"\nmax = 1.0',
    "invariants": "f1 = 0.6",
    "paper": "default = { f1 = 0.6 }",
    "plots": 'name = "f1"\noutputs = ["f1"]',
    "study": "rtols = [1e-6]",
    "tune": 'targets = ["max_abs_V <= 1e-6"]',
}


def test_every_table_of_the_schema_is_covered_here():
    assert set(TABLES) == {k.name for k in schema.SCENE if k.holds is not None}


@pytest.mark.parametrize("table", sorted(TABLES))
def test_a_scene_key_written_inside_any_table_is_said_to_belong_before_it(fmus, tmp_path,
                                                                          table, capsys):
    heading = schema.SCENE[table].heading
    path = tmp_path / f"{table}.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1)
                    + f'{heading}\n{TABLES[table]}\ndescription = "the four-bar"\n')
    code, _, err = cvfmu_here(capsys, "validate", path)
    line = one_line(err)
    assert code == 1
    assert str(path) in line and "key `description` = 'the four-bar'" in line
    assert line.endswith(f"did you mean to put `description` before {heading}?"), line
    # well placed, the same scene is fine
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1)
                    + f'description = "the four-bar"\n{heading}\n{TABLES[table]}\n')
    code, out, err = cvfmu_here(capsys, "validate", path)
    assert (code, err) == (0, ""), err


def test_a_parameter_named_like_a_scene_key_is_no_misplaced_key(fmus, tmp_path):
    """The FMU's own parameter `outputs` is a parameter, not the scene's `outputs`."""
    path = tmp_path / "outputs.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1)
                    + '[parameters]\noutputs = "f1 KE"\n')
    code, out, err = cvfmu("validate", path)
    assert (code, err) == (0, ""), err


def test_the_guide_says_the_limit():
    guide = (ROOT / "docs" / "scenarios.md").read_text()
    assert f"At most {schema.MAX_POINTS:,} communication points" in guide


def test_the_schemas_study_keys_are_the_studys():
    """[study]'s keys are declared in the schema (what the table holds) and read by
    cvfmu.scenes.study (their defaults): the two name the same keys."""
    from cvfmu.scenes import study

    assert set(schema.STUDY.names) == set(study.DEFAULTS)


def test_a_results_folder_named_too_long_is_one_line_not_a_traceback(fmus, tmp_path):
    """`--results` is no scene key, so validate cannot see it: the folder the file system
    refuses ends the run with one line naming it, and exit code 2."""
    path = tmp_path / "fine.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"], stop_time=1.0, step=0.1))
    results = tmp_path / ("r" * 300)
    code, _, err = cvfmu("run", path, "--results", results)
    line = one_line(err)
    assert code == 2
    assert line.startswith("cvfmu run: ") and "File name too long" in line and "rrrr" in line
