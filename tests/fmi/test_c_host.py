"""A host that is not Python: a minimal FMI 2.0 host in C (tests/c_host/fmi2_host.c),
compiled here, loads FourBar.fmu with the environment `cvfmu host-env` prints and must give
what fmpy gives, to 1e-12."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from cvfmu.fmi.host_env import c_host_environment
from tests.paths import TESTS

SOURCE = TESTS / "c_host" / "fmi2_host.c"
NAMES = ["q1", "q2", "q3", "u1", "u2", "u3", "V2", "V3", "KE", "max_abs_V"]
STEP, N, TORQUE = 0.05, 100, 0.02


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    folder = tmp_path_factory.mktemp("c_host")
    headers = Path(fmpy.__file__).parent / "c-code"  # fmpy ships the FMI 2.0 headers
    compiler = shutil.which("cc") or shutil.which("gcc")
    if not compiler:
        pytest.skip("no C compiler (cc or gcc) on this machine to build the test host")
    subprocess.run([compiler, "-O1", "-Wall", "-Werror", f"-I{headers}", "-o",
                    str(folder / "fmi2_host"), str(SOURCE), "-ldl"], check=True)
    return folder / "fmi2_host"


def host_command(c_host, fmu, folder):
    md = fmpy.read_model_description(str(fmu))
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return [str(c_host), str(folder), md.coSimulation.modelIdentifier, md.guid, str(STEP),
            str(N), f"set:{vr['torque']}={TORQUE}", *[f"get:{vr[n]}" for n in NAMES]]


def test_c_host_and_fmpy_agree_on_fourbar(fmus, c_host, tmp_path):
    out = subprocess.run(host_command(c_host, fmus["FourBar"], tmp_path / "fmu"),
                         env=c_host_environment(), capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    from_c = np.loadtxt(out.stdout.splitlines(), delimiter=",")
    reference = fmpy.simulate_fmu(str(fmus["FourBar"]), stop_time=STEP * N,
                                  output_interval=STEP, output=NAMES,
                                  start_values={"torque": TORQUE})
    assert from_c.shape == (N + 1, len(NAMES) + 1)
    np.testing.assert_allclose(from_c[:, 0], reference["time"], rtol=0, atol=1e-12)
    for k, name in enumerate(NAMES, start=1):
        scale = max(1.0, np.max(np.abs(reference[name])))
        assert np.max(np.abs(from_c[:, k] - reference[name])) <= 1e-12 * scale, name
    assert np.ptp(from_c[:, 4]) > 1e-3  # the torque moved the crank: the run did something


def test_without_preloaded_libpython_the_c_host_cannot_load_the_fmu(fmus, c_host, tmp_path):
    """Why the environment is needed: the FMU's binary leaves Python's symbols undefined."""
    env = c_host_environment()
    env.pop("LD_PRELOAD")
    out = subprocess.run(host_command(c_host, fmus["FourBar"], tmp_path / "fmu"), env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "undefined symbol" in out.stderr and "Py" in out.stderr


def test_a_bad_parameter_through_the_c_host_is_named_and_refused_without_a_crash(fmus, c_host,
                                                                                  tmp_path):
    md = fmpy.read_model_description(str(fmus["FourBar"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    command = host_command(c_host, fmus["FourBar"], tmp_path / "fmu")
    command.insert(6, f"set:{vr['lA']}=-1")
    out = subprocess.run(command, env=c_host_environment(), capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 2, out.stderr[-2000:]  # the FMU reported it: not a signal
    assert "parameter `lA` must be positive [m], got -1" in out.stderr
