"""Native FMUs (`cvfmu build --native`): the same algorithms in C as the Python FMUs, so the
same variables, the same steps and right-hand sides and the same outputs to rounding; hosts
with no Python at all; bad input refused with FMI statuses, never a crash."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import NATIVE_MODELS
from cvfmu.native.build import compiler
from tests.paths import ROOT

MODELS = ROOT / "models"
HAVE_TOOLS = bool(compiler() and shutil.which("cmake"))  # what cvfmu build --native needs
pytestmark = [pytest.mark.integration,
              pytest.mark.skipif(not HAVE_TOOLS, reason="no C compiler or cmake on this "
                                 "machine: native FMUs cannot be built here")]
@pytest.fixture(scope="module")
def native(native_fmu):
    """The native FMUs of the comparisons (tests/conftest.py's NATIVE_MODELS), by name."""
    return {name: native_fmu(name) for name in NATIVE_MODELS}


def _python_fmu(name, fmus, model_fmus):
    """The Python FMU of the same equations (the four-bar's re-derivation, FourBarSym)."""
    return model_fmus["FourBarSym"] if name == "FourBar" else model_fmus[name]


def _run(fmu, stop, step, start, names):
    return simulate_fmu(str(fmu), stop_time=stop, output_interval=step, start_values=start,
                        output=names + ["n_steps", "n_rhs"])


CASES = [  # name, stop time, communication step, start values, outputs compared
    ("Pendulum", 10.0, 0.1, {"rtol": 1e-9, "atol": 1e-11}, ["x", "y", "vx", "vy", "energy"]),
    ("SliderCrank", 4.0, 0.05, {"torque": 0.5}, ["theta", "phi", "x", "omega", "v", "KE"]),
    ("FourBar", 10.0, 0.1, {"rtol": 1e-9, "atol": 1e-11}, ["q1", "q2", "q3", "u1", "KE"]),
    ("TricycleSym", 4.0, 0.1, {}, ["x", "y", "u1", "u2", "u3"]),
]


# RK23, a third-order pair, takes 10^5 steps over the slider-crank's and the tricycle's runs
# (a minute each): it is held step for step on the pendulum and the four-bar, and on every
# method through the harness (tests/native/test_native_runtime.py)
SLOW_FOR_RK23 = ("SliderCrank", "TricycleSym")
STEP_FOR_STEP = [(*case, integrator) for integrator in ("kutta_merson", "DOP853", "RK23")
                 for case in CASES if not (integrator == "RK23" and case[0] in SLOW_FOR_RK23)]


@pytest.mark.parametrize("name, stop, step, start, names, integrator", STEP_FOR_STEP,
                         ids=[f"{c[0]}-{c[-1]}" for c in STEP_FOR_STEP])
def test_native_equals_python_step_for_step(native, fmus, model_fmus, name, stop, step, start,
                                            names, integrator):
    """Same algorithm, same steps: n_steps and n_rhs equal at every communication point,
    the outputs equal to rounding over the run: 1e-11 relative of max(1, |x|), or where the
    motion itself amplifies rounding (the slider-crank driven to 170 rad/s), no more than ten
    times what the Python FMU moves when its start moves by one ulp. numpy's BLAS sums the
    stages in another order than the C loops. Where that rounding flips one accept/reject
    decision (the tricycle), the counts differ by the stages of one rejected step."""
    start = {**start, "integrator": integrator, "project_positions": name != "TricycleSym"}
    python_fmu = _python_fmu(name, fmus, model_fmus)
    mine = _run(native[name], stop, step, start, names)
    python = _run(python_fmu, stop, step, start, names)
    assert len(mine) == len(python) and mine["time"][-1] == pytest.approx(stop)
    stages = {"kutta_merson": 5, "DOP853": 12, "RK23": 3}[integrator]
    assert np.max(np.abs(mine["n_rhs"] - python["n_rhs"])) <= stages
    assert np.max(np.abs(mine["n_steps"] - python["n_steps"])) <= 1
    if name != "TricycleSym":
        np.testing.assert_array_equal(mine["n_rhs"], python["n_rhs"])
    nudged = None
    for n in names:
        scale = np.maximum(1.0, np.abs(python[n]))
        difference = np.max(np.abs(mine[n] - python[n]) / scale)
        if difference < 1e-11:
            continue
        if nudged is None:  # the yardstick: the Python FMU from a start one ulp away
            first = next(k for k in names if python[k][0] != 0.0)  # a start that has ulps
            value = python[first][0]
            nudged = _run(python_fmu, stop, step,
                          {**start, f"{first}_0": np.nextafter(value, np.inf)}, names)
        sensitivity = np.max(np.abs(nudged[n] - python[n]) / scale)
        assert difference <= 10 * sensitivity, (n, difference, sensitivity)


def test_a_steered_native_tricycle_imposes_each_new_angle_as_python_does(native, model_fmus):
    """The steering moves the constraints: both FMUs impose each new q4 at the instant it is
    set (Simulation._impose_now, its C twin in cvfmu_sim_advance_to), so they agree to
    rounding through a steered run."""
    # from the model's start angle 0.1984 rad: from q4 = 0 the start is a straight line whose
    # error estimates are rounding, and the two initial step sizes part on it (one step more
    # in the native FMU, values equal to rounding)
    signal = np.array([(t, 0.1984 + 0.2 * np.sin(t), 10.0) for t in np.arange(0.0, 3.01, 0.1)],
                      dtype=[("time", float), ("q4", float), ("F", float)])
    def run(fmu, integrator):
        return simulate_fmu(str(fmu), stop_time=3.0, output_interval=0.1, input=signal,
                            start_values={"integrator": integrator, "rtol": 1e-10,
                                          "atol": 1e-12, "consistent_start": True},
                            output=["x", "y", "u1", "projection_energy", "n_steps"])

    runs = [run(fmu, "DOP853") for fmu in (native["TricycleSym"], model_fmus["TricycleSym"])]
    np.testing.assert_array_equal(runs[0]["n_steps"], runs[1]["n_steps"])
    for name in ("x", "y", "u1", "projection_energy"):
        scale = np.maximum(1.0, np.abs(runs[1][name]))
        assert np.max(np.abs(runs[0][name] - runs[1][name]) / scale) < 1e-9, name
    # the native runtime on its own: another integrator's steps give the same motion (imposed
    # only after each first internal step, the ends would part by metres)
    other = run(native["TricycleSym"], "kutta_merson")
    assert max(abs(other["x"][-1] - runs[0]["x"][-1]), abs(other["y"][-1] - runs[0]["y"][-1])) \
        < 1e-6


@pytest.mark.parametrize("method", ["none", "baumgarte"])
def test_the_other_methods_equal_python_too(native, model_fmus, method):
    start = {"method": method, "integrator": "DOP853", "rtol": 1e-9, "atol": 1e-11}
    if method == "baumgarte":
        start.update(alpha1=5.0, beta1=5.0)
    names = ["x", "y", "energy", "max_residual"]
    mine = _run(native["Pendulum"], 10.0, 0.1, start, names)
    python = _run(model_fmus["Pendulum"], 10.0, 0.1, start, names)
    np.testing.assert_array_equal(mine["n_rhs"], python["n_rhs"])
    for n in names[:3]:   # x, y in m; the energy in J, of the size m g L = 9.81 J
        assert np.max(np.abs(mine[n] - python[n])) < 1e-11, n


def test_the_native_fmu_has_the_python_fmus_variables_and_no_python(native, fmus):
    ours = read_model_description(str(native["FourBar"]))
    theirs = read_model_description(str(fmus["FourBar"]))
    # units included: KE is in J in both (one unit per quantity)
    assert ([(v.name, v.valueReference, v.type, v.causality, v.unit)
             for v in ours.modelVariables]
            == [(v.name, v.valueReference, v.type, v.causality, v.unit)
                for v in theirs.modelVariables])
    assert validate_fmu(str(native["FourBar"])) == []
    with zipfile.ZipFile(native["FourBar"]) as archive:
        names = archive.namelist()
        binary = archive.read("binaries/linux64/FourBar.so")
    assert {"sources/model.c", "sources/cvfmu_fmi2.c", "sources/cvfmu_sim.c"} <= set(names)
    assert not [n for n in names if n.endswith(".py")]
    assert b"Py_Initialize" not in binary and b"libpython" not in binary
    assert set(ours.buildConfigurations[0].sourceFileSets[0].sourceFiles) == {
        "cvfmu_fmi2.c", "cvfmu_fmi_messages.c", "cvfmu_fmi_states.c", "cvfmu_fmi_unit.c",
        "cvfmu_fmi_values.c",
        "cvfmu_linalg.c",
        "cvfmu_messages.c", "cvfmu_methods.c",
        "cvfmu_metric.c", "cvfmu_options.c", "cvfmu_paths.c", "cvfmu_rk.c", "cvfmu_saved_state.c",
        "cvfmu_sim.c", "cvfmu_sparse.c", "cvfmu_sparse_setup.c", "cvfmu_start.c", "cvfmu_violation.c", "model.c",
        "fmu_table.c"}


def test_the_sources_compile_elsewhere_with_fmpys_build(native, tmp_path):
    """What another platform's user does: unzip, build the binary from sources/ with fmpy."""
    from fmpy.build import build_platform_binary

    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(native["Pendulum"]) as archive:
        archive.extractall(unzipped)
    (unzipped / "binaries" / "linux64" / "Pendulum.so").unlink()
    build_platform_binary(unzipped, cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    rebuilt = tmp_path / "Pendulum.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", unzipped)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    a = simulate_fmu(str(rebuilt), stop_time=2.0, output=["x"])
    b = simulate_fmu(str(native["Pendulum"]), stop_time=2.0, output=["x"])
    assert np.max(np.abs(a["x"] - b["x"])) < 1e-12


@pytest.mark.parametrize("start, expected", [
    ({"L": -1.0}, "parameter `L` must be positive [m], got -1"),
    ({"method": "bogus"}, "parameter `method` must be one of none, baumgarte, reimpose, got 'bogus'"),
    ({"x_0": float("nan")}, "parameter `x_0` must be finite, got nan"),
])
def test_bad_input_through_fmpy_defaults_is_an_exception_and_a_message(native, start,
                                                                         expected, capfd):
    """fmpy with its defaults (no debug logging) prints the FMU's error and raises; the
    process goes on."""
    with pytest.raises(Exception, match="failed with status 3"):
        simulate_fmu(str(native["Pendulum"]), stop_time=1.0, start_values=start)
    assert expected in capfd.readouterr().out


def test_a_nan_input_between_steps_is_refused_and_the_run_goes_on(native):
    from fmu_host import Host

    host = Host(native["SliderCrank"], start_values={"torque": 0.1})
    host.step(0.1)
    with pytest.raises(Exception, match="fmi2SetReal failed with status 3"):
        host.set("torque", float("nan"))
    assert any("input `torque` must be finite, got nan" in m for _, m in host.log)
    host.step(0.1)      # the old torque holds
    (t_steps,) = host.get("n_steps")
    host.close()
    assert t_steps > 0


def test_saved_states_replay_the_same_motion(native):
    """fmi2GetFMUstate / SetFMUstate and their serialized form: stepping on from a restored
    state gives bit for bit what stepping on from the original gave."""
    from fmu_host import Host

    host = Host(native["FourBar"], start_values={"integrator": "DOP853"})
    for _ in range(5):
        host.step(0.2)
    state = host.fmu.getFMUstate()
    blob = host.fmu.serializeFMUstate(state)
    for _ in range(5):
        host.step(0.2)
    first = host.get("q1", "u1", "n_rhs")
    host.fmu.setFMUstate(host.fmu.deSerializeFMUstate(blob))
    host.t = 1.0
    for _ in range(5):
        host.step(0.2)
    again = host.get("q1", "u1", "n_rhs")
    host.close()
    # the same motion; a restored run restarts its integrator (as the Python FMU does),
    # which evaluates f at the restored state once more
    assert again[:2] == first[:2] and again[2] == first[2] + 1


def test_the_native_fourbar_stands_in_for_the_built_in_one_in_the_same_process(native, fmus):
    """The built-in FourBar (hand-written equations, Python) and the native one (the
    re-derivation, C) in one process, in both orders: the same motion to 1e-10 over 30 s
    (the equations agree to rounding, not bit for bit)."""
    start = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12}
    python = simulate_fmu(str(fmus["FourBar"]), stop_time=30.0, start_values=start,
                          output=["q1", "u1", "KE"])
    mine = simulate_fmu(str(native["FourBar"]), stop_time=30.0, start_values=start,
                        output=["q1", "u1", "KE"])
    again = simulate_fmu(str(fmus["FourBar"]), stop_time=30.0, start_values=start,
                         output=["q1", "u1", "KE"])
    for n in ("q1", "u1", "KE"):
        assert np.max(np.abs(mine[n] - python[n]) / np.maximum(1, np.abs(python[n]))) < 1e-10
    np.testing.assert_array_equal(again["q1"], python["q1"])


def test_the_c_host_runs_the_native_fourbar_without_preloading_python(native, tmp_path):
    """No LD_PRELOAD, no Python in the environment: the binary needs libc and libm only."""
    import os

    from tests.fmi.test_c_host import NAMES, N, STEP, TORQUE, SOURCE

    headers = Path(fmpy.__file__).parent / "c-code"
    compiler = shutil.which("cc") or shutil.which("gcc")
    host = tmp_path / "fmi2_host"
    subprocess.run([compiler, "-O1", f"-I{headers}", "-o", str(host), str(SOURCE), "-ldl"],
                   check=True)
    md = read_model_description(str(native["FourBar"]))
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(native["FourBar"]) as archive:
        archive.extractall(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME",
                                                            "PYTHONPATH")}
    out = subprocess.run([str(host), str(folder), "FourBar", md.guid, str(STEP), str(N),
                          f"set:{vr['torque']}={TORQUE}", *[f"get:{vr[n]}" for n in NAMES]],
                         env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    from_c = np.loadtxt(out.stdout.splitlines(), delimiter=",")
    reference = simulate_fmu(str(native["FourBar"]), stop_time=STEP * N, output_interval=STEP,
                             output=NAMES, start_values={"torque": TORQUE})
    for k, name in enumerate(NAMES, start=1):
        if name == "max_abs_V":  # rounding-level sums: fmpy's times are k h, the host's sums
            assert max(from_c[-1, k], reference[name][-1]) < 1e-13
            continue
        assert np.max(np.abs(from_c[:, k] - reference[name])) <= 1e-12, name
    libraries = subprocess.run(["ldd", str(folder / "binaries" / "linux64" / "FourBar.so")],
                               capture_output=True, text=True).stdout
    assert "python" not in libraries.lower()


def test_the_native_fourbar_drives_the_pi_chain_in_every_engine(native, fmus, tmp_path):
    """scenarios/chains/fourbar_pi with the native FourBar beside the Python SpeedController:
    fmpy, libcosim and ecos run it, and each gives what the chain of Python FMUs gives."""
    from cvfmu.chains import ssp as chains, engines

    folders = {}
    for kind, fourbar in (("native", native["FourBar"]), ("python", fmus["FourBar"])):
        folder = tmp_path / kind
        folder.mkdir()
        shutil.copyfile(fourbar, folder / "FourBar.fmu")
        shutil.copyfile(fmus["SpeedController"], folder / "SpeedController.fmu")
        folders[kind] = chains.pack(ROOT / "scenarios" / "chains" / "fourbar_pi", folder,
                                    folder / "fourbar_pi.ssp")
    python = engines.run(chains.load(folders["python"]), "fmpy")
    for engine in engines.ENGINES:
        mine = engines.run(chains.load(folders["native"]), engine)
        assert mine.status == "ok", (engine, mine.status)
        for signal in ("fourbar.u1", "fourbar.q1"):
            assert np.max(np.abs(mine[signal] - python[signal])) < 1e-8, (engine, signal)
        assert mine["fourbar.max_abs_V"][-1] < 1e-12


def test_a_scene_run_first_leaves_fmpys_default_logger_alive(native, model_fmus, tmp_path):
    """fmpy's logging proxy keeps one global target, the last custom logger; cvfmu's scene
    runs use one. A native FMU that then logs an error through fmpy's default callbacks must
    find a logger that still exists (in a process of its own: the failure was a crash)."""
    script = tmp_path / "after_a_scene.py"
    script.write_text(
        "import gc\nfrom pathlib import Path\nfrom fmpy import simulate_fmu\n"
        "from cvfmu.scenes import runner, scenario\n"
        f"s = scenario.load(Path({str(ROOT / 'scenarios' / 'benchmarks' / 'caraxis.toml')!r}),"
        f" {str(model_fmus['CarAxis'].parent)!r})\n"
        f"runner.run(s, Path({str(tmp_path / 'results')!r}), progress=False)\n"
        "gc.collect()\n"
        "try:\n"
        f"    simulate_fmu({str(native['Pendulum'])!r}, stop_time=1.0,"
        " start_values={'L': -1.0})\n"
        "except Exception as exc:\n"
        "    print('refused:', exc)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "parameter `L` must be positive [m], got -1" in out.stdout and "refused:" in out.stdout
