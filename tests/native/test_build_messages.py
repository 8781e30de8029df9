"""Builds say one line per FMU, and a mistake in a model file is said in the file's own
terms (file:line: the error), not as a traceback through cvfmu; a failed compilation shows
the compiler's log in full."""
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT


def cvfmu(*args, env=None):
    return subprocess.run([sys.executable, "-m", "cvfmu.cli", *args], capture_output=True,
                          text=True, timeout=600, env=env)


@pytest.mark.parametrize("text, expected", [
    ('import sympy as sm\nfrom cvfmu.symbolic import Model\n\nx = sm.Symbol("x")\n'
     'model = Modle.from_equations("T", q=[x])\n', ":5: NameError: name 'Modle' is not defined"),
    ("def f(:\n", ":1: SyntaxError: invalid syntax"),
    ("import sympy as sm\n\n\nsm.Matrix([1, 2]) * sm.Matrix([1, 2])\n", ":4: ShapeError"),
])
def test_a_mistake_in_a_model_file_is_one_line_naming_file_and_line(tmp_path, text, expected):
    model = tmp_path / "mine.py"
    model.write_text(text)
    for native in ([], ["--native"]):
        done = cvfmu("build", *native, str(model), "--dest", str(tmp_path))
        assert done.returncode != 0
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1, done.stderr
        assert lines[0].startswith(f"cvfmu build: {model}{expected.split(':')[0]}:")
        assert expected in lines[0]


def test_a_native_build_says_one_line(tmp_path, native_toolchain):
    done = cvfmu("build", "--native", str(ROOT / "models/benchmarks/pendulum.py"), "--dest",
                 str(tmp_path))
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines() == [f"built {tmp_path / 'Pendulum.fmu'}"]
    assert done.stderr == ""


FAILING = """
import sys
from pathlib import Path
from cvfmu.native import build
build.native_c_flags = lambda: "-std=c99 -DCVFMU_FUSED_TRSM=not_a_number"
from cvfmu import cli
sys.exit(cli.main(["build", "--native", sys.argv[1], "--dest", sys.argv[2]]))
"""


def test_a_failed_compilation_shows_the_compilers_log(tmp_path, native_toolchain):
    done = subprocess.run([sys.executable, "-c", FAILING,
                           str(ROOT / "models/benchmarks/pendulum.py"), str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode != 0
    assert "compiling the native Pendulum (pendulum.py) failed" in done.stderr
    assert "the compiler's log:" in done.stderr
    assert "not_a_number" in done.stderr  # the compiler's own complaint, from its log


@pytest.mark.parametrize("args, expected", [
    (["--native", "--platforms", "linux64,mac"],
     "unknown platform mac: the native platforms are linux64, win64"),
    (["--platforms", "win64"], "--platforms chooses the binaries of native FMUs: add --native"),
])
def test_a_platform_mistake_is_one_line_naming_it(tmp_path, args, expected):
    done = cvfmu("build", *args, str(ROOT / "models/benchmarks/pendulum.py"), "--dest",
                 str(tmp_path))
    lines = done.stderr.strip().splitlines()
    assert done.returncode != 0 and len(lines) == 1, done.stderr
    assert lines[0].startswith(f"cvfmu build: {expected}")
    assert not list(tmp_path.iterdir())  # refused before anything was built


def test_win64_without_mingw_says_what_to_install(tmp_path, native_toolchain):
    """A PATH without MinGW-w64's compiler (and everything else the build needs kept)."""
    import os
    import shutil

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("cc", "gcc", "cmake"):
        if shutil.which(tool):
            (bin_dir / tool).symlink_to(shutil.which(tool))
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{Path(sys.executable).parent}"}
    done = cvfmu("build", "--native", "--platforms", "linux64,win64",
                 str(ROOT / "models/benchmarks/pendulum.py"), "--dest", str(tmp_path / "out"),
                 env=env)
    assert done.returncode != 0
    assert "the win64 binary needs x86_64-w64-mingw32-gcc: install MinGW-w64 (Debian: " \
           "apt-get install gcc-mingw-w64-x86-64)" in done.stderr
