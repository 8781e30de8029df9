"""Each FMU runs its own code in a shared host process: FMI 2.0 and 3.0 builds and a build
from a changed copy of the package, loaded in either order and alive side by side."""
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tests.paths import ROOT


pytestmark = pytest.mark.integration
SRC = ROOT / "src" / "cvfmu"
F1 = 'out["f1"] = float(self.lengths @ np.cos(q))'

RUN_ALL = """
import json, sys, fmpy
out = []
for path, name in json.loads(sys.argv[1]):
    r = fmpy.simulate_fmu(path, stop_time=0.02 if "Beam" in path else 1.0, output=[name])
    out.append(float(r[name][-1]))
print(json.dumps(out))
"""

SIDE_BY_SIDE = """
import json, sys, fmpy
from fmpy.fmi2 import FMU2Slave
units = []
for path in sys.argv[1:]:
    md = fmpy.read_model_description(path)
    unit = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                     modelIdentifier=md.coSimulation.modelIdentifier, instanceName=path)
    unit.instantiate()
    unit.setupExperiment(startTime=0.0)
    unit.enterInitializationMode()
    unit.exitInitializationMode()
    f1 = [v.valueReference for v in md.modelVariables if v.name == "f1"][0]
    units.append((unit, f1))
for k in range(10):  # stepped in turn, both alive
    for unit, _ in units:
        unit.doStep(currentCommunicationPoint=0.1 * k, communicationStepSize=0.1)
print(json.dumps([unit.getReal([f1])[0] for unit, f1 in units]))
for unit, _ in units:
    unit.terminate()
    unit.freeInstance()
"""

CYCLES = """
import sys, fmpy
from fmpy.fmi2 import FMU2Slave

def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024

growth = {}
cycles = int(sys.argv[1])
for path in sys.argv[2:]:
    md = fmpy.read_model_description(path)
    folder = fmpy.extract(path)
    before = None
    for k in range(cycles):
        unit = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                         modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"i{k}")
        unit.instantiate()
        unit.setupExperiment(startTime=0.0)
        unit.enterInitializationMode()
        unit.exitInitializationMode()
        unit.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        unit.terminate()
        unit.freeInstance()
        if k == 9:
            before = rss_mb()  # after the first imports settle
    growth[md.modelName] = rss_mb() - before
print(growth)
"""


@pytest.fixture(scope="module")
def builds(fmus, fmus3, model_fmus, tmp_path_factory):
    """The checkout's FMI 2.0 and 3.0 FMUs, and a FourBar built from a copy of the package
    whose f1 output is off by 1 m."""
    fmi3 = fmus3
    copy = tmp_path_factory.mktemp("changed")
    shutil.copytree(SRC, copy / "cvfmu", ignore=shutil.ignore_patterns("__pycache__"))
    fourbar = copy / "cvfmu" / "mechanisms" / "fourbar.py"
    text = fourbar.read_text()
    assert F1 in text
    fourbar.write_text(text.replace(F1, F1 + " + 1.0"))
    subprocess.run([sys.executable, "-m", "cvfmu.cli", "build", "--dest", str(copy / "fmus"),
                    "--chains", ""], check=True, cwd=copy, capture_output=True,
                   env={"PYTHONPATH": str(copy), "PATH": "/usr/bin:/bin"})
    return fmus, fmi3, copy / "fmus" / "FourBar.fmu", model_fmus["SliderCrank"]


def _run(script, *args):
    done = subprocess.run([sys.executable, "-c", script, *args], capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]  # a crash of the host fails here
    return done.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize("order", ["forward", "reverse"])
def test_every_fmu_runs_its_own_code_in_one_process(builds, order):
    import json

    fmus, fmi3, changed, crank = builds
    # a model FMU after the built-in ones needs modules they never imported
    plan = [(fmus["FourBar"], "f1"), (fmus["Tricycle"], "u1"), (fmus["Beam"], "energy"),
            (crank, "x_slider"), (fmi3["FourBar"], "f1"), (fmi3["Tricycle"], "u1"),
            (fmi3["Beam"], "energy"), (fmus["SpeedController"], "torque"),
            (fmus["PathDriver"], "q4"), (changed, "f1")]
    if order == "reverse":
        plan.reverse()
    values = dict(zip([str(p) for p, _ in plan],
                      json.loads(_run(RUN_ALL, json.dumps([(str(p), n) for p, n in plan])))))
    assert values[str(changed)] == pytest.approx(1.6, abs=1e-9)  # its change, and only there
    for path in (fmus["FourBar"], fmi3["FourBar"]):
        assert values[str(path)] == pytest.approx(0.6, abs=1e-9)
    assert values[str(fmus["Tricycle"])] == pytest.approx(values[str(fmi3["Tricycle"])],
                                                          rel=1e-12)


def test_two_builds_of_one_fmu_alive_at_once(builds):
    import json

    fmus, _, changed, _ = builds
    checkout, other = json.loads(_run(SIDE_BY_SIDE, str(fmus["FourBar"]), str(changed)))
    assert checkout == pytest.approx(0.6, abs=1e-9)
    assert other == pytest.approx(1.6, abs=1e-9)


# 200 cycles of each FMU (a minute of one core) is the long original (make bench); make test
# counts 60 and holds the same bound per cycle: 20 MB of resident memory over the 190 cycles
# after the first 10, i.e. 20 * 50 / 190 = 5.3 MB over 50.
@pytest.mark.parametrize("cycles", [pytest.param(200, marks=pytest.mark.long, id="200"),
                                    pytest.param(60, id="60")])
def test_200_instantiations_of_each_fmu_keep_the_memory(fmus, cycles):
    import ast

    growth = ast.literal_eval(_run(CYCLES, str(cycles), *[str(p) for p in fmus.values()]))
    assert set(growth) == set(fmus)
    counted = cycles - 10  # after the first imports settle
    assert max(growth.values()) < 20.0 * counted / 190, growth  # MB of resident memory


TWO_BUILDS = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
    version="1.0" name="two_builds">
  <ssd:System name="two_builds">
    <ssd:Elements>
      <ssd:Component name="checkout" type="application/x-fmu-sharedlibrary"
                     source="resources/FourBar.fmu">
        <ssd:Connectors>
          <ssd:Connector name="torque" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u1" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="f1" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:Component name="changed" type="application/x-fmu-sharedlibrary"
                     source="resources/FourBarChanged.fmu">
        <ssd:Connectors>
          <ssd:Connector name="torque" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u1" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="f1" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="checkout" startConnector="u1" endElement="changed"
                      endConnector="torque"/>
      <ssd:Connection startElement="changed" startConnector="u1" endElement="checkout"
                      endConnector="torque"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="1.0">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


@pytest.mark.parametrize("engine", ["fmpy", "libcosim", "ecos"])
def test_two_builds_of_one_fmu_in_one_chain(builds, tmp_path, engine):
    """FourBar from the checkout and from the changed copy, coupled in one chain: each keeps
    its own f1 (the loop closes at lD = 0.6 m; the changed copy adds 1 m)."""
    from cvfmu.chains import ssp as chains, engines

    fmus, _, changed, _ = builds
    folder = tmp_path / "fmus"
    folder.mkdir()
    shutil.copyfile(fmus["FourBar"], folder / "FourBar.fmu")
    shutil.copyfile(changed, folder / "FourBarChanged.fmu")
    (tmp_path / "two_builds").mkdir()
    (tmp_path / "two_builds" / chains.SSD).write_text(TWO_BUILDS)
    result = engines.run(chains.load(chains.pack(tmp_path / "two_builds", folder)), engine)
    assert result.status == "ok"
    assert np.allclose(result["checkout.f1"], 0.6, atol=1e-9)
    assert np.allclose(result["changed.f1"], 1.6, atol=1e-9)


BUILD_AFTER_RUN = """
import sys, zipfile, fmpy
fmpy.simulate_fmu(sys.argv[1], stop_time=0.1)  # puts the FMU's own pythonfmu on sys.path
from cvfmu.errors import CvfmuError
from cvfmu.fmi.build import BUILT_IN, build_unit
name, (kind, target, experiment) = next(iter(BUILT_IN.items()))
try:
    fmu = build_unit(name, kind, target, experiment, sys.argv[2])
    print([n for n in zipfile.ZipFile(fmu).namelist() if n.startswith("binaries/")])
except CvfmuError as exc:
    print(str(exc))
"""


def test_a_build_after_a_python_fmu_ran_in_the_process_is_refused_not_left_without_binaries(
        fmus, tmp_path):
    """A Python FMU carries pythonfmu without its binaries and puts that copy first on
    sys.path; a build from it made an FMU without binaries/, which no host can load. It is
    refused, saying why and what to do."""
    said = _run(BUILD_AFTER_RUN, str(fmus["FourBar"]), str(tmp_path / "out"))
    assert said.startswith("cannot build an FMU in this process: pythonfmu was imported from")
    assert "build in a fresh process" in said
    assert not (tmp_path / "out" / "FourBar.fmu").exists()
