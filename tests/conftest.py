"""Shared fixtures: runs that several tests read are made once per session, and the FMUs
they run are built once per test run, whatever the number of pytest-xdist workers."""
import contextlib
import fcntl
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cvfmu

EPS = np.finfo(float).eps


_RUNS = {}

#: fixtures that build FMUs: a test that uses one is an integration test, whatever its file says
BUILDING_FIXTURES = {"fmus", "model_fmus", "builds", "fmus3", "cross_check_dir", "native_fmu",
                     "native_fourbar"}


def pytest_addoption(parser):
    parser.addoption("--long", action="store_true",
                     help="also run the tests marked `long` (the long originals of tests that "
                          "make test runs on a shorter horizon; make bench runs them)")


def pytest_collection_modifyitems(config, items):
    """Mark every test that builds or drives FMUs `integration`, so that
    `pytest -m "not integration"` builds none; leave out the tests marked `long` unless
    ``--long`` is given (each has a shorter twin that make test runs)."""
    for item in items:
        if BUILDING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.integration)
    if not config.getoption("--long"):
        long = [item for item in items if item.get_closest_marker("long")]
        if long:
            config.hook.pytest_deselected(items=long)
            items[:] = [item for item in items if not item.get_closest_marker("long")]


def run(mechanism, t_end, **options):
    """A :func:`cvfmu.simulate` call made once per session for the same arguments."""
    key = repr((mechanism, t_end, sorted(options.items())))
    if key not in _RUNS:
        _RUNS[key] = cvfmu.simulate(mechanism, t_end, **options)
    return _RUNS[key]


@pytest.fixture(scope="session")
def fourbar_reimpose_1000():
    """The paper's four-bar, 1000 s, reimpose, Kutta-Merson, rtol 1e-8, every step."""
    return run("fourbar", 1000.0, method="reimpose", integrator="kutta_merson", rtol=1e-8)


def _run_folder(tmp_path_factory) -> Path:
    """The test run's own temporary folder, which every xdist worker of the run shares (a
    worker's base folder is ``<run>/popen-gw<k>``)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def _locked(path: Path):
    with open(path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        yield


def built_once(tmp_path_factory, name: str, build) -> Path:
    """The folder ``name``, filled by ``build(folder)`` once per test run: the first worker
    to ask builds it under a lock, the others wait for it and read what it built (the FMUs are
    only read by the tests)."""
    root = _run_folder(tmp_path_factory)
    folder = root / f"built-{name}"
    with _locked(root / f"built-{name}.lock"):
        if not (folder / ".complete").exists():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            build(folder)
            (folder / ".complete").touch()
    return folder


#: the built-in FMUs are built in a process of their own: a Python FMU that ran in this one
#: has put its own copy of pythonfmu (which carries no binaries) on sys.path
BUILD_ALL = "import sys; from cvfmu.fmi.build import build_all; build_all(sys.argv[1], int(sys.argv[2]))"


def build_all_in_a_process(folder: Path, fmi_version: int = 2) -> None:
    subprocess.run([sys.executable, "-c", BUILD_ALL, str(folder), str(fmi_version)], check=True,
                   capture_output=True)


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """The built-in FMUs built into a fresh folder, by name (FourBar, Tricycle...)."""
    folder = built_once(tmp_path_factory, "fmus", lambda dest: build_all_in_a_process(dest, 2))
    return {p.stem: p for p in folder.glob("*.fmu")}


@pytest.fixture(scope="session")
def fmus3(tmp_path_factory):
    """The built-in FMUs as FMI 3.0 builds, by name."""
    folder = built_once(tmp_path_factory, "fmi3", lambda dest: build_all_in_a_process(dest, 3))
    return {p.stem: p for p in folder.glob("*.fmu")}


_MODELS = Path(__file__).resolve().parent.parent / "models"
#: the native FMUs the tests use: FMU name -> (model file, its --name)
NATIVE_MODELS = {"Pendulum": (_MODELS / "benchmarks" / "pendulum.py", None),
                 "SliderCrank": (_MODELS / "slider_crank.py", None),
                 "FourBar": (_MODELS / "fourbar.py", "FourBar"),
                 "TricycleSym": (_MODELS / "tricycle.py", None)}
#: native FMUs only some tests use (not built by test_native's comparisons)
MORE_NATIVE_MODELS = {"Andrews": (_MODELS / "benchmarks" / "andrews.py", None)}
#: the native FMUs built with a win64 binary too where MinGW-w64 is installed (one build serves
#: the Windows tests and the others)
WINDOWS_TOO = ("FourBar",)


@pytest.fixture(scope="session")
def derivation_cache(tmp_path_factory):
    """A fresh derivation cache (CVFMU_CACHE) for the test run's FMU builds: the Python and the
    native FMU of one model file derive it once (the cache is keyed by the model's content, and
    its files are written atomically, so workers may share it)."""
    return built_once(tmp_path_factory, "derivation_cache", lambda folder: None)


@pytest.fixture(scope="session")
def native_toolchain():
    """Skips, saying why, where ``cvfmu build --native`` cannot run (no C compiler or cmake)."""
    from cvfmu.native.build import NativeBuildError, require_toolchain

    try:
        require_toolchain()
    except NativeBuildError as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory, native_toolchain, derivation_cache):
    """``native_fmu(name, fmi=2)``: the native FMU ``name`` (of :data:`NATIVE_MODELS` or
    :data:`MORE_NATIVE_MODELS`) for FMI ``fmi``, built by the command line on first use into a
    fresh folder with the session's derivation cache, once per test process; with a win64
    binary beside the linux64 one for :data:`WINDOWS_TOO` where MinGW-w64 is installed.
    Skips where the native build cannot run (:func:`native_toolchain`)."""
    env = {**os.environ, "CVFMU_CACHE": str(derivation_cache)}
    built = {}
    windows = shutil.which("x86_64-w64-mingw32-gcc") is not None

    def build(name, fmi=2):
        platforms = "linux64,win64" if windows and name in WINDOWS_TOO else "linux64"
        key = (name, fmi)
        if key not in built:
            path, rename = {**NATIVE_MODELS, **MORE_NATIVE_MODELS}[name]

            def make(dest):
                subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", "--native",
                                str(path), "--fmi", str(fmi), "--platforms", platforms,
                                "--dest", str(dest)] + (["--name", rename] if rename else []),
                               check=True, env=env, capture_output=True)
            built[key] = built_once(tmp_path_factory, f"native{fmi}-{name}", make) / \
                f"{name}.fmu"
        return built[key]

    return build


@pytest.fixture(scope="session")
def native_fourbar(native_fmu):
    """The four-bar's re-derivation (models/fourbar.py) as a native FMU named FourBar."""
    return native_fmu("FourBar")


@pytest.fixture(scope="session")
def model_fmus(tmp_path_factory, derivation_cache):
    """The model files built by the command line into a fresh folder, with the session's
    derivation cache."""
    models = Path(__file__).resolve().parent.parent / "models"
    # the benchmarks whose derivation takes seconds, not minutes (NFourBar's N = 40 is a scene
    # of `make bench`; its tests build a small N)
    quick = ("pendulum", "andrews", "caraxis", "bricard")
    files = sorted(str(p) for p in [*models.glob("*.py"),
                                    *(models / "benchmarks" / f"{b}.py" for b in quick)])
    env = {**os.environ, "CVFMU_CACHE": str(derivation_cache)}
    dest = built_once(tmp_path_factory, "model_fmus", lambda folder: subprocess.run(
        [sys.executable, "-m", "cvfmu.cli", "build", *files, "--dest", str(folder)],
        check=True, env=env))
    return {p.stem: p for p in dest.glob("*.fmu")}


def run_scene(folder, name, fmus, results, **changes):
    """Run scenarios/<folder>/<name>.toml through fmpy: (summary by variant, CSV by variant);
    ``changes`` replace fields of the loaded scene (a shorter ``stop_time``)."""
    import dataclasses
    from pathlib import Path

    from cvfmu.scenes import runner, scenario

    path = Path(__file__).resolve().parent.parent / "scenarios" / folder / f"{name}.toml"
    s = dataclasses.replace(scenario.load(path, next(iter(fmus.values())).parent), **changes)
    summary = runner.run(s, results, progress=False)
    csvs = {v.name: np.genfromtxt(Path(results) / s.name / f"{v.name}.csv", delimiter=",",
                                  names=True) for v in s.variants}
    return {v["variant"]: v for v in summary["variants"]}, csvs
