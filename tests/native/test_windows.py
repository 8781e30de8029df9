"""Windows binaries beside the Linux ones (`cvfmu build --native --platforms linux64,win64`),
cross-compiled with MinGW-w64 and checked by running them: the tests' C hosts
(tests/c_host/fmi2_host.c and fmi3_host.c), cross-compiled the same way, load the DLL under
Wine and step the four-bar 100 s; the same hosts compiled for Linux step the Linux binary of
the same FMU. The two C libraries' sin and cos differ in the last bits (msvcrt's against glibc's),
so the outputs agree to rounding, 1e-12 relative, not bit for bit.

Runs where MinGW-w64 and Wine are installed (`.ci/run` installs them with apt-get); skips
elsewhere, saying which is missing."""
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from tests.fmi.test_c_host import SOURCE

pytestmark = pytest.mark.integration
MINGW = "x86_64-w64-mingw32-gcc"
HEADERS = Path(fmpy.__file__).parent / "c-code"
NAMES = ["q1", "q2", "q3", "u1", "KE"]
#: the DLLs a win64 binary may import: Windows itself and its C runtime (msvcrt or the UCRT)
ALLOWED_IMPORTS = ("kernel32.dll", "msvcrt.dll", "ucrtbase.dll", "api-ms-win-crt-")


def _wine():
    """Debian's wine64 is not on PATH: its binary lives in /usr/lib/wine."""
    return shutil.which("wine64") or next(
        (p for p in ("/usr/lib/wine/wine64", "/usr/lib/x86_64-linux-gnu/wine/wine64")
         if os.access(p, os.X_OK)), None)


@pytest.fixture(scope="module")
def mingw(native_toolchain):
    if not shutil.which(MINGW):
        pytest.skip(f"no MinGW-w64 ({MINGW}) on this machine: the win64 binaries are not "
                    f"built (Debian: apt-get install gcc-mingw-w64-x86-64)")


@pytest.fixture(scope="module")
def wine(mingw, tmp_path_factory):
    """(the wine64 binary, its environment with a prefix of its own); the prefix's server is
    stopped afterwards."""
    binary = _wine()
    if not binary:
        pytest.skip("no Wine (wine64) on this machine to run the win64 binaries "
                    "(Debian: apt-get install wine64)")
    env = {**os.environ, "WINEDEBUG": "-all",
           "WINEPREFIX": str(tmp_path_factory.mktemp("wineprefix"))}
    yield binary, env
    server = Path(binary).with_name("wineserver")
    if server.exists():
        subprocess.run([str(server), "-k"], env=env, capture_output=True, timeout=60)


def _is_pe32_plus(path):
    """PE32+ from the bytes: 'MZ', the PE signature at e_lfanew, optional-header magic 0x20b."""
    data = Path(path).read_bytes()
    at = int.from_bytes(data[0x3C:0x40], "little")
    return (data[:2] == b"MZ" and data[at:at + 4] == b"PE\0\0"
            and int.from_bytes(data[at + 24:at + 26], "little") == 0x20B)


def _imports(path):
    dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(path)], check=True,
                          capture_output=True, text=True).stdout
    return [line.split(":", 1)[1].strip() for line in dump.splitlines()
            if line.strip().startswith("DLL Name:")]


@pytest.mark.parametrize("fmi, folder", [(2, "win64"), (3, "x86_64-windows")])
def test_the_win64_dll_is_pe32_plus_and_imports_only_the_c_runtime_and_kernel32(
        native_fmu, mingw, tmp_path, fmi, folder):
    fmu = native_fmu("FourBar", fmi)  # (with its win64 binary: conftest.WINDOWS_TOO)
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
    dll = tmp_path / "binaries" / folder / "FourBar.dll"
    linux = {2: "linux64", 3: "x86_64-linux"}[fmi]
    assert (tmp_path / "binaries" / linux / "FourBar.so").exists()
    assert _is_pe32_plus(dll)
    if shutil.which("file"):
        assert "PE32+" in subprocess.run(["file", str(dll)], capture_output=True,
                                         text=True).stdout
    imports = _imports(dll)
    assert imports and all(d.lower().startswith(ALLOWED_IMPORTS) for d in imports), imports
    assert {"kernel32.dll"} <= {d.lower() for d in imports}
    dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], check=True,
                          capture_output=True, text=True).stdout
    assert f"fmi{fmi}DoStep" in dump and f"fmi{5 - fmi}DoStep" not in dump


@pytest.fixture(scope="module")
def hosts(mingw, tmp_path_factory):
    """FMI version -> the C host for Linux and for Windows, each from one source."""
    folder = tmp_path_factory.mktemp("hosts")
    compiler = shutil.which("cc") or shutil.which("gcc")
    built = {}
    for fmi, source in ((2, SOURCE), (3, SOURCE.with_name("fmi3_host.c"))):
        linux, windows = folder / source.stem, folder / f"{source.stem}.exe"
        subprocess.run([compiler, "-O1", "-Wall", "-Werror", f"-I{HEADERS}", "-o", str(linux),
                        str(source), "-ldl"], check=True)
        # MinGW's own printf: %.17g printed as glibc prints it
        subprocess.run([MINGW, "-O1", "-Wall", "-Werror", "-D__USE_MINGW_ANSI_STDIO=1",
                        f"-I{HEADERS}", "-o", str(windows), str(source)], check=True)
        built[fmi] = linux, windows
    return built


@pytest.mark.parametrize("fmi, integrator", [(2, "kutta_merson"), (2, "DOP853"),
                                             (3, "kutta_merson"), (3, "DOP853")])
def test_the_win64_dll_under_wine_runs_the_fourbar_as_the_linux64_binary(
        native_fmu, hosts, wine, tmp_path, fmi, integrator):
    """FMI 2.0: binaries/win64 against binaries/linux64 through tests/c_host/fmi2_host.c;
    FMI 3.0: binaries/x86_64-windows against binaries/x86_64-linux through fmi3_host.c."""
    fmu = native_fmu("FourBar", fmi)  # (with its win64 binary: conftest.WINDOWS_TOO)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    arguments = [md.coSimulation.modelIdentifier, md.guid, "0.1", "1000",
                 f"text:{vr['integrator']}={integrator}", *[f"get:{vr[n]}" for n in NAMES]]
    linux_host, windows_host = hosts[fmi]
    on_linux = subprocess.run([str(linux_host), str(folder), *arguments], capture_output=True,
                              text=True, timeout=300)
    binary, env = wine
    on_windows = subprocess.run([binary, str(windows_host), f"Z:{folder}", *arguments],
                                env=env, capture_output=True, text=True, timeout=300)
    assert on_linux.returncode == 0, on_linux.stderr[-2000:]
    assert on_windows.returncode == 0, on_windows.stderr[-2000:]
    a = np.loadtxt(on_linux.stdout.splitlines(), delimiter=",")
    b = np.loadtxt(on_windows.stdout.splitlines(), delimiter=",")
    assert a.shape == b.shape == (1001, len(NAMES) + 1)
    np.testing.assert_array_equal(a[:, 0], b[:, 0])
    for k, name in enumerate(NAMES, start=1):
        scale = np.max(np.abs(a[:, k]))
        assert np.max(np.abs(a[:, k] - b[:, k])) <= 1e-12 * scale, name
    assert np.ptp(a[:, 1]) > 1.0  # the crank turned
