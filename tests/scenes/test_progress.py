"""Progress on long work: `cvfmu study`, `cvfmu tune` and a multi-variant `cvfmu run` say each
finished point on standard error, as plain lines where it is no terminal (a CI log, a pipe),
as a bar on one; `--quiet` says nothing."""
import io
import re
import subprocess
import sys

import pytest

from cvfmu.scenes.progress import Progress

SCENE = """
fmu = "{fmu}"
stop_time = 1.0
step = 0.5
outputs = ["q1", "u1", "KE"]
[[variants]]
name = "none"
parameters = {{ method = "none" }}
[[variants]]
name = "reimpose"
parameters = {{ method = "reimpose" }}
[invariants]
KE = "initial"
[study]
methods = ["none", "reimpose"]
integrators = ["DOP853"]
rtols = [1e-5, 1e-7]
[tune]
targets = ["err_KE <= 1e-6"]
methods = ["reimpose"]
integrators = ["DOP853", "kutta_merson"]
rtols = [1e-3, 1e-9]
"""


def cvfmu(*args):
    """The command line with its output piped (no terminal): (exit code, stdout, stderr)."""
    done = subprocess.run([sys.executable, "-m", "cvfmu.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout, done.stderr


@pytest.fixture
def scene(fmus, tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(SCENE.format(fmu=fmus["FourBar"]))
    return path


def test_a_study_says_each_point_as_a_plain_line_and_quiet_says_nothing(scene, tmp_path):
    code, out, err = cvfmu("study", scene, "--results", tmp_path / "r", "--workers", "2")
    assert code == 0, err
    lines = err.splitlines()
    assert lines[0].startswith("study small: 4 points to run, the reference first")
    done = [line for line in lines[1:] if re.match(r"study small: \d/4 ", line)]
    assert len(done) == 4 == len(lines) - 1, lines  # one per point, no bar redraws
    assert "\r" not in err
    named = {re.match(r"study small: \d/4 (\S+/\S+/rtol \S+) ok \(CPU", line).group(1)
             for line in done}
    assert named == {f"{m}/DOP853/rtol {r}" for m in ("none", "reimpose")
                     for r in ("1e-05", "1e-07")}
    assert [line.split()[2] for line in done] == ["1/4", "2/4", "3/4", "4/4"]
    assert all(re.search(r"; ETA \d\d:\d\d$", line) for line in done), done
    # resumed: the kept points are said in one line, nothing runs
    code, _, err = cvfmu("study", scene, "--results", tmp_path / "r")
    assert code == 0 and err.splitlines() == ["study small: 4 of 4 points kept from before "
                                              "(runs/)"]
    code, _, err = cvfmu("study", scene, "--results", tmp_path / "fresh", "--quiet")
    assert (code, err) == (0, "")


def test_a_multi_variant_run_says_each_variant(scene, tmp_path):
    code, out, err = cvfmu("run", scene, "--results", tmp_path / "r")
    assert code == 0, err
    lines = err.splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("run small: 1/2 none ok (CPU") and "; ETA" in lines[0]
    assert lines[1].startswith("run small: 2/2 reimpose ok (CPU")
    assert "small/none: ok" in out  # the results stay on stdout
    code, out, err = cvfmu("run", scene, "--results", tmp_path / "r", "--quiet")
    assert (code, err) == (0, "") and "small/reimpose: ok" in out


def test_a_tuning_says_first_what_it_tries_then_each_run(scene, tmp_path):
    code, out, err = cvfmu("tune", scene, "--results", tmp_path / "r", "--cost", "rhs",
                           "--workers", "2")
    assert code == 0, err
    lines = err.splitlines()
    assert lines[0] == ("tune small: 2 searches side by side (reimpose x DOP853, kutta_merson),"
                        " each from rtol 0.001 toward 1e-09 for err_KE <= 1e-06; trying "
                        "reimpose/DOP853/rtol 0.001, reimpose/kutta_merson/rtol 0.001 (the "
                        "reference run first, where none is kept)")
    runs = [line for line in lines if re.match(r"tune small: run \d+ reimpose/", line)]
    assert len(runs) >= 2 and all(line.endswith("so far") for line in runs), lines
    assert lines[-1].startswith("tune small: pick reimpose/")
    code, out, err = cvfmu("tune", scene, "--results", tmp_path / "quiet", "--cost", "rhs",
                           "--quiet")
    assert (code, err) == (0, "") and "pick:" in out


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_on_a_terminal_it_is_a_bar_with_the_point_running():
    stream = Terminal()
    with Progress("study x", 2, stream=stream) as shown:
        shown.running("none/DOP853/rtol 1e-05")
        shown.finished("none/DOP853/rtol 1e-05", "ok")
    assert "\r" in stream.getvalue() and "1/2" in stream.getvalue()
    assert "none/DOP853/rtol 1e-05" in stream.getvalue()
    quiet = Terminal()
    with Progress("study x", 2, stream=quiet, enabled=False) as shown:
        shown.say("nothing")
        shown.finished("a", "ok")
    assert quiet.getvalue() == ""


def test_a_point_is_named_by_what_sets_it_apart_a_timing_copy_by_its_repeat():
    from cvfmu.scenes.study import point_label

    row = {"start_values": {"method": "reimpose", "integrator": "DOP853", "rtol": 1e-7}}
    assert point_label(row) == "reimpose/DOP853/rtol 1e-07"
    assert point_label({**row, "repeat": 2}) == "reimpose/DOP853/rtol 1e-07 repeat 2"
