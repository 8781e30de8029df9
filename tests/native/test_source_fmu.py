"""Source FMUs: a native FMU's ``sources/`` compiles outside cvfmu, in an empty folder, with
a plain ``cc -shared sources/*.c -lm`` or with fmpy's ``build_platform_binary`` (which reads
the FMI 2.0 source-file list or the FMI 3.0 ``sources/buildDescription.xml``), and the result
runs as the shipped binary does.

The shipped binary rounds the triangular solves' updates as this machine's BLAS does
(``CVFMU_FUSED_TRSM``, probed at build time; FMI 3.0's build description carries the value);
a plain compile without the definition fuses them. With the definition the rebuilt binary
equals the shipped one bit for bit; without, to rounding (1e-12 relative over the four-bar's
100 s)."""
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

pytestmark = pytest.mark.integration
NAMES = ["q1", "q2", "q3", "u1", "KE"]
FOLDERS = {2: "linux64", 3: "x86_64-linux"}


def _unzipped_without_binaries(fmu, folder):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    shutil.rmtree(folder / "binaries")
    return folder


def _zipped(folder, fmu):
    shutil.make_archive(str(fmu.with_suffix("")), "zip", folder)
    return fmu.with_suffix(".zip").rename(fmu)


def _run(fmu):
    return simulate_fmu(str(fmu), stop_time=100.0, output_interval=0.1, output=NAMES)


@pytest.fixture(scope="module")
def shipped(native_fmu):
    """FMI version -> (the FourBar FMU, its run through fmpy)."""
    built = {fmi: native_fmu("FourBar", fmi) for fmi in FOLDERS}
    return {fmi: (fmu, _run(fmu)) for fmi, fmu in built.items()}


def _definitions(fmu, fmi):
    """The definitions the shipped binary was compiled with, as a source-FMU user finds them:
    FMI 3.0's build description, or for FMI 2.0 (whose source-file list has no place for
    them) cvfmu's probe of this machine."""
    if fmi == 3:
        (files,) = read_model_description(str(fmu)).buildConfigurations[0].sourceFileSets
        return {d.name: d.value for d in files.preprocessorDefinitions}
    from cvfmu.native.build import trsm_fused

    return {"CVFMU_FUSED_TRSM": str(int(trsm_fused()))}


@pytest.mark.parametrize("fmi", sorted(FOLDERS))
def test_the_source_list_names_every_c_file_shipped(shipped, fmi):
    fmu, _ = shipped[fmi]
    with zipfile.ZipFile(fmu) as archive:
        shipped_c = {Path(n).name for n in archive.namelist()
                     if n.startswith("sources/") and n.endswith(".c")}
    (files,) = read_model_description(str(fmu)).buildConfigurations[0].sourceFileSets
    assert set(files.sourceFiles) == shipped_c and "model.c" in shipped_c


@pytest.mark.parametrize("fmi", sorted(FOLDERS))
def test_plain_cc_builds_the_sources_in_an_empty_folder(shipped, fmi, tmp_path):
    """``cc -shared sources/*.c -lm`` and nothing else, in a folder cvfmu never saw: equal
    to the shipped binary to rounding; with the shipped binary's definition (FMI 2.0, whose
    model description cannot carry it), bit for bit."""
    fmu, reference = shipped[fmi]
    compiler = shutil.which("cc") or shutil.which("gcc")
    results = {}
    builds = {"plain": []}
    if fmi == 2:  # (FMI 3.0's definitions: fmpy's build of its build description, below)
        builds["defined"] = [f"-D{k}={v}" for k, v in _definitions(fmu, fmi).items()]
    for label, flags in builds.items():
        folder = _unzipped_without_binaries(fmu, tmp_path / label)
        (folder / "binaries" / FOLDERS[fmi]).mkdir(parents=True)
        target = f"binaries/{FOLDERS[fmi]}/FourBar.so"
        subprocess.run(" ".join([compiler, "-shared", *flags, "sources/*.c", "-lm", "-o",
                                 target]), shell=True, cwd=folder, check=True)
        results[label] = _run(_zipped(folder, tmp_path / f"{label}.fmu"))
    for n in NAMES:
        scale = np.max(np.abs(reference[n]))
        assert np.max(np.abs(results["plain"][n] - reference[n])) <= 1e-12 * scale, n
        if "defined" in results:
            np.testing.assert_array_equal(results["defined"][n], reference[n])
    assert np.ptp(reference["q1"]) > 1.0  # the crank turned: the run did something


def test_fmpys_build_compiles_the_fmi3_source_fmu_from_its_build_description(shipped,
                                                                             tmp_path):
    from fmpy.build import build_platform_binary

    fmu, reference = shipped[3]
    # the build description carries the definition the shipped binaries were compiled with
    assert _definitions(fmu, 3) == _definitions(shipped[2][0], 2)
    folder = _unzipped_without_binaries(fmu, tmp_path / "fmu")
    build_platform_binary(folder,
                          cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    assert (folder / "binaries" / "x86_64-linux" / "FourBar.so").exists()
    rebuilt = _run(_zipped(folder, tmp_path / "rebuilt.fmu"))
    for n in NAMES:
        np.testing.assert_array_equal(rebuilt[n], reference[n])
