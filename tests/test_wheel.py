"""The wheel as a user installs it: ``pip wheel .`` installed in a fresh virtual environment
builds native FMUs of a model file in an empty folder (the runtime's C sources are package
data). The only test that builds and installs the wheel: one wheel and one venv per session.

The fresh venv gets cvfmu from the wheel alone; its dependencies (numpy, sympy, fmpy...) are
this test environment's, reached through a path file placed after the venv's own
site-packages, so nothing is downloaded and the editable checkout is never imported."""
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.special import ellipk

from tests.paths import ROOT

pytestmark = [pytest.mark.integration, pytest.mark.wheel]


@pytest.fixture(scope="session")
def fresh_venv(tmp_path_factory, native_toolchain):
    """(the fresh venv's python, the wheel): the wheel of this checkout installed alone."""
    where = tmp_path_factory.mktemp("wheel")
    env = _env(where)
    # from a copy of what a source distribution holds: setuptools' build/ folder in the
    # checkout keeps files from earlier builds, which would make their way into the wheel
    source = where / "source"
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / name, source / name)
    shutil.copytree(ROOT / "src", source / "src", ignore=shutil.ignore_patterns(
        "__pycache__", "*.egg-info"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-q",
                    "-w", str(where)], check=True, capture_output=True, env=env)
    (wheel,) = where.glob("cvfmu-*.whl")
    venv = where / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   env=env)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q",
                    "--no-deps", "--no-index", str(wheel)], check=True, capture_output=True,
                   env=env)
    purelib = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig."
                              "get_paths()['purelib'])"], check=True, capture_output=True,
                             text=True, env=env).stdout.strip()
    Path(purelib, "test-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return python, wheel, env


def _env(where):
    """The environment of a user's shell: no checkout on the path, a derivation cache of
    this session's own."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return {**env, "CVFMU_CACHE": str(where / "cache")}


def test_the_wheel_carries_the_runtime_sources(fresh_venv):
    _, wheel, _ = fresh_venv
    names = set(zipfile.ZipFile(wheel).namelist())
    runtime = ROOT / "src" / "cvfmu" / "native" / "runtime"
    expected = {f"cvfmu/native/runtime/{p.name}" for p in runtime.iterdir()
                if p.suffix in (".c", ".h")}
    assert expected and expected <= names, sorted(expected - names)


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_an_installed_wheel_builds_a_native_fmu_in_an_empty_folder(fresh_venv, tmp_path, fmi):
    """The pendulum (models/benchmarks/pendulum.py, copied alone into an empty folder) as a
    native FMU built by the installed ``cvfmu`` command; run in fmpy it keeps its energy (0 J
    from rest at the horizontal) and its length, and reaches the bottom after a quarter
    period, T/4 = sqrt(L/g) K(1/2) for a release from 90 degrees (K the complete elliptic
    integral of the first kind)."""
    python, _, env = fresh_venv
    work = tmp_path / "empty"
    work.mkdir()
    shutil.copyfile(ROOT / "models" / "benchmarks" / "pendulum.py", work / "pendulum.py")
    where = subprocess.run([str(python), "-c", "import cvfmu; print(cvfmu.__file__)"],
                           cwd=work, env=env, check=True, capture_output=True,
                           text=True).stdout
    assert Path(where).is_relative_to(python.parent.parent)  # the wheel's, not the checkout's
    done = subprocess.run([str(python.parent / "cvfmu"), "build", "--native", "--fmi", fmi,
                           "pendulum.py", "--dest", "out"], cwd=work, env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    fmu = work / "out" / "Pendulum.fmu"
    r = simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.001,
                     start_values={"rtol": 1e-10, "atol": 1e-12}, output=["x", "y", "energy"])
    assert np.max(np.abs(r["energy"])) < 1e-7
    assert np.max(np.abs(np.hypot(r["x"], r["y"]) - 1.0)) < 1e-9
    quarter = np.sqrt(1.0 / 9.81) * ellipk(0.5)
    assert r["time"][np.argmin(r["y"])] == pytest.approx(quarter, abs=1e-3)
