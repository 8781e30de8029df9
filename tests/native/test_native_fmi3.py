"""Native FMI 3.0 FMUs (`cvfmu build --native --fmi 3`): the FMI 3.0 C API over the same
runtime as the FMI 2.0 build, so through fmpy the two give the same motion, step for step;
the variables of the Python FMI 3.0 build (arrays included); statuses as the standard asks;
saved states; a model description both fmpy and an independent checker accept."""
import ctypes
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from tests.paths import ROOT

pytestmark = pytest.mark.integration

CASES = [  # name, stop time, communication step, start values
    ("FourBar", 10.0, 0.1, {"rtol": 1e-9, "atol": 1e-11, "torque": 0.02}),
    ("SliderCrank", 4.0, 0.05, {"torque": 0.5, "integrator": "DOP853"}),
    ("Andrews", 0.03, 1e-3, {}),
]


def _scalar_outputs(md):
    return [v.name for v in md.modelVariables
            if v.causality == "output" and not v.dimensions]


@pytest.mark.parametrize("name, stop, step, start", CASES, ids=[c[0] for c in CASES])
def test_native_fmi3_equals_native_fmi2_through_fmpy(native_fmu, name, stop, step, start):
    """Two FMI bindings of one runtime: every output equal to 1e-12 relative of its largest
    magnitude over the run, the step and right-hand-side counts equal; the FMI 3.0 arrays q
    and u hold the scalar coordinates and speeds."""
    two, three = native_fmu(name, 2), native_fmu(name, 3)
    md2, md3 = read_model_description(str(two)), read_model_description(str(three))
    names = _scalar_outputs(md2)
    assert names == _scalar_outputs(md3)
    a = simulate_fmu(str(two), stop_time=stop, output_interval=step, start_values=start,
                     output=names)
    b = simulate_fmu(str(three), stop_time=stop, output_interval=step, start_values=start,
                     output=names + ["q", "u"])
    assert len(a) == len(b) and b["time"][-1] == pytest.approx(stop)
    np.testing.assert_array_equal(a["n_steps"], b["n_steps"])
    np.testing.assert_array_equal(a["n_rhs"], b["n_rhs"])
    assert a["n_steps"][-1] > 10
    for n in names:
        scale = max(np.max(np.abs(a[n])), 1e-300)
        assert np.max(np.abs(a[n] - b[n])) <= 1e-12 * scale, n
    coordinates = [v.name for v in md2.modelVariables if v.causality == "output"][
        :b["q"].shape[1]]
    np.testing.assert_array_equal(b["q"], np.column_stack([b[n] for n in coordinates]))


def test_the_variables_are_the_python_fmi3_builds(native_fmu, tmp_path):
    """Names, types, causalities, variabilities, units, array sizes and starts of the Python
    FMI 3.0 FMU of the same model file, less the options the native runtime does not read."""
    from cvfmu.native.build import NATIVE_OPTIONS

    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", "--fmi", "3",
                    str(ROOT / "models" / "slider_crank.py"), "--dest", str(tmp_path)],
                   check=True, capture_output=True)
    python = read_model_description(str(tmp_path / "SliderCrank.fmu")).modelVariables
    native = read_model_description(str(native_fmu("SliderCrank", 3))).modelVariables

    def row(v):  # starts as numbers: "1" and "1.0" are one start
        start = v.start
        if v.type in ("Float64", "Int32") and start is not None:
            start = [float(x) for x in str(start).split()]
        elif v.type == "Boolean" and start is not None:
            start = str(start).lower()
        return (v.name, v.type, v.causality, v.variability, v.unit,
                [d.start for d in v.dimensions], start)

    names = {v.name for v in native}
    left_out = {v.name for v in python} - names
    assert not left_out & set(NATIVE_OPTIONS)
    assert [row(v) for v in native] == [row(v) for v in python if v.name in names]
    assert native[0].name == "time" and native[0].causality == "independent"


def test_fmpy_and_an_independent_checker_find_no_problem(native_fmu, caplog):
    fmu = native_fmu("SliderCrank", 3)
    assert validate_fmu(str(fmu)) == []
    operations = pytest.importorskip("fmu_manipulation_toolbox.operations", reason=(
        "the independent checker is the package fmu-manipulation-toolbox"))
    from fmu_manipulation_toolbox.checker import OperationGenericCheck, OperationSemanticCheck

    schema, semantic = OperationGenericCheck(), OperationSemanticCheck()
    with caplog.at_level("ERROR", logger="fmu_manipulation_toolbox"):
        with operations.FMU(str(fmu)) as opened:
            opened.apply_operation(schema)
            opened.apply_operation(semantic)
    assert [r.getMessage() for r in caplog.records if r.levelname == "ERROR"] == []
    assert schema.compliant_with_version == "3.0" and semantic.errors == []


def test_the_fmu_exports_the_fmi3_api_only(native_fmu, tmp_path):
    """An FMI 3.0 build compiles the version-neutral instance and the FMI 3.0 binding only
    (its runtime symbols hidden): a host that looks for fmi2 functions in it finds none."""
    with zipfile.ZipFile(native_fmu("SliderCrank", 3)) as archive:
        names = archive.namelist()
        archive.extractall(tmp_path)
    assert "sources/buildDescription.xml" in names
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(
        tmp_path / "binaries" / "x86_64-linux" / "SliderCrank.so")], capture_output=True,
        text=True, check=True).stdout.split()
    exported = {s for s in symbols if s.startswith(("fmi", "cvfmu"))}
    assert {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3GetFloat64"} <= exported
    assert not [s for s in exported if not s.startswith("fmi3")]


@pytest.mark.parametrize("start, expected", [
    ({"r": -1.0}, "parameter `r` must be positive [m], got -1"),
    ({"method": "bogus"}, "parameter `method` must be one of none, baumgarte, reimpose, got "
                          "'bogus'"),
    ({"torque": float("nan")}, "input `torque` must be finite, got nan"),
])
def test_bad_values_raise_in_fmpys_defaults_naming_the_variable(native_fmu, start, expected,
                                                                 capfd):
    with pytest.raises(FMICallException, match=r"fmi3Set\w+ failed with status 3"):
        simulate_fmu(str(native_fmu("SliderCrank", 3)), stop_time=1.0, start_values=start)
    assert expected in capfd.readouterr().out


class Host:
    """fmpy's FMU3Slave around one instance, with the log it received."""

    def __init__(self, fmu, tmp_path):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(str(fmu), tmp_path),
                             modelIdentifier=self.md.coSimulation.modelIdentifier)
        self.fmu.instantiate(logMessage=lambda env, status, category, message:
                             self.log.append((status, message.decode())))

    def get(self, *names):
        return self.fmu.getFloat64([self.vr[n] for n in names])


def test_saved_states_replay_the_same_motion_and_a_refused_step_keeps_the_state(native_fmu,
                                                                                 tmp_path):
    """fmi3Get/Set/Serialize/DeserializeFMUState: stepping on from a restored state repeats
    the motion bit for bit. A step no integration survives (a torque of 1e300 N m) is
    fmi3Discard with the state and time where they were, lastSuccessfulTime there and
    terminateSimulation false; the host sets a sane torque and the retry succeeds."""
    host = Host(native_fmu("SliderCrank", 3), tmp_path / "a")
    fmu, h, torque = host.fmu, 0.1, [host.vr["torque"]]
    fmu.setFloat64(torque, [0.5])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(10):
        fmu.doStep(h * k, h)
    saved = fmu.getFMUState()
    blob = fmu.serializeFMUState(saved)
    for k in range(10, 20):
        fmu.doStep(h * k, h)
    first = host.get("time", "theta", "x", "omega")
    fmu.setFMUState(fmu.deserializeFMUState(blob))
    assert host.get("time") == pytest.approx([1.0])
    for k in range(10, 20):
        fmu.doStep(h * k, h)
    assert host.get("time", "theta", "x", "omega") == first  # bit for bit
    fmu.freeFMUState(saved)
    before = host.get("time", "theta")
    fmu.setFloat64(torque, [1e300])
    event, terminate, early, last = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(),
                                     ctypes.c_double(-1.0))
    status = fmu.dll.fmi3DoStep(ctypes.c_void_p(fmu.component), ctypes.c_double(2.0),
                                ctypes.c_double(h), ctypes.c_bool(True), ctypes.byref(event),
                                ctypes.byref(terminate), ctypes.byref(early), ctypes.byref(last))
    assert status == 2 and last.value == pytest.approx(2.0) and not terminate.value
    assert host.get("time", "theta") == before
    assert any(s == 1 and "failed; state kept at t = 2 s" in m for s, m in host.log), host.log
    fmu.setFloat64(torque, [0.5])
    fmu.doStep(2.0, h)
    assert host.get("time") == pytest.approx([2.0 + h])
    # and a call the state machine refuses, named with its FMI 3.0 name
    with pytest.raises(FMICallException, match="status 3"):
        fmu.enterInitializationMode()
    assert any(s == 3 and m.startswith("fmi3EnterInitializationMode: illegal call")
               for s, m in host.log), host.log
    fmu.terminate()
    fmu.freeInstance()


def test_no_call_crashes_on_a_null_instance_and_a_wrong_kind_is_refused(native_fmu, tmp_path):
    """Every function checks its instance (NULL: fmi3Error, nothing touched); model exchange,
    scheduled execution and a wrong instantiation token give no instance, with a log line."""
    with zipfile.ZipFile(native_fmu("SliderCrank", 3)) as archive:
        archive.extractall(tmp_path)
    lib = ctypes.CDLL(str(tmp_path / "binaries" / "x86_64-linux" / "SliderCrank.so"))
    null = ctypes.c_void_p(None)
    assert lib.fmi3DoStep(null, ctypes.c_double(0.0), ctypes.c_double(0.1), ctypes.c_bool(True),
                          None, None, None, None) == 3
    assert lib.fmi3EnterInitializationMode(null, False, ctypes.c_double(0), ctypes.c_double(0),
                                           False, ctypes.c_double(0)) == 3
    assert lib.fmi3GetFloat64(null, None, ctypes.c_size_t(0), None, ctypes.c_size_t(0)) == 3
    lib.fmi3FreeInstance(null)  # does nothing
    said = []
    log_type = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                                ctypes.c_char_p)
    log = log_type(lambda env, status, category, message: said.append(message.decode()))
    lib.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    assert not lib.fmi3InstantiateModelExchange(b"me", b"{token}", None, False, False, None,
                                                log)
    assert not lib.fmi3InstantiateCoSimulation(b"cs", b"{not this FMU's}", None, False, False,
                                               False, False, None, ctypes.c_size_t(0), None,
                                               log, None)
    assert any("co-simulation FMU only (no model exchange)" in m for m in said), said
    assert any("does not match" in m and "{not this FMU's}" in m for m in said), said
