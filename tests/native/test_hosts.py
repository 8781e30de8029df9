"""The native FMUs in hosts people use, beside fmpy: ecos (ecospy) runs the four-bar chain
with the native FMI 3.0 FourBar, and fmu-manipulation-toolbox's fmucontainer wraps the chain
of FMI 2.0 FMUs into one container FMU that fmpy runs. Each is held to the FMI 2.0 chain run
by cvfmu's fmpy master (scenarios/chains/fourbar_pi: the native FourBar, the Python
SpeedController, a PI loop on the crank's speed)."""
import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from cvfmu.chains import engines, ssp as chains
from cvfmu.errors import EngineError
from tests.paths import ROOT

pytestmark = pytest.mark.integration
CHAIN = ROOT / "scenarios" / "chains" / "fourbar_pi"


def _packed(source, fourbar, controller, folder):
    folder.mkdir()
    shutil.copyfile(fourbar, folder / "FourBar.fmu")
    shutil.copyfile(controller, folder / "SpeedController.fmu")
    return chains.pack(source, folder, folder / "fourbar_pi.ssp")


def _assert_close(mine, reference, names):
    assert len(mine["time"]) == len(reference.time) > 100
    for name in names:
        assert np.max(np.abs(mine[name] - reference[name])) <= 1e-10, name
    assert np.ptp(reference["fourbar.u1"]) > 0.5  # the controller drove the crank


def test_ecos_runs_the_chain_with_the_native_fmi3_fourbar(native_fmu, fmus, tmp_path):
    """The FMI 3.0 FourBar has its start values as the arrays q_0 and u_0, which an SSP 1.0
    parameter binding cannot set: both chains run without the chain's q and u bindings
    (each FourBar starts from its defaults), the rest of the chain as it is."""
    source = tmp_path / "chain"
    source.mkdir()
    ssd = (CHAIN / "SystemStructure.ssd").read_text()
    (source / "SystemStructure.ssd").write_text(
        re.sub(r'\s*<ssv:Parameter name="[qu]\d_0">.*?</ssv:Parameter>', "", ssd))
    two = _packed(source, native_fmu("FourBar", 2), fmus["SpeedController"], tmp_path / "two")
    three = _packed(source, native_fmu("FourBar", 3), fmus["SpeedController"],
                    tmp_path / "three")
    chain = chains.load(two)  # (cvfmu's chains take FMI 2.0 FMUs: ecos loads the FMI 3.0 one)
    reference = engines.run(chain, "fmpy")
    try:
        mine = engines.run(dataclasses.replace(chain, path=three), "ecos")
    except EngineError as exc:
        pytest.skip(str(exc))  # ecospy or tbb missing (pip install 'cvfmu[chains]')
    assert mine.status == reference.status == "ok"
    _assert_close({"time": mine.time, **mine.values}, reference, reference.values)


def test_fmucontainers_container_of_the_fmi2_chain_runs_in_fmpy(native_fourbar, fmus,
                                                                 tmp_path):
    """The chain's FMUs, links and start values (its SSD's bindings) as one container FMU,
    every recorded output exposed as <component>_<variable>; fmpy runs it with its defaults
    (the model description validated)."""
    assembly = pytest.importorskip("fmu_manipulation_toolbox.assembly", reason=(
        "fmucontainer is the package fmu-manipulation-toolbox"))
    chain = chains.load(_packed(CHAIN, native_fourbar, fmus["SpeedController"],
                                tmp_path / "chain"))
    reference = engines.run(chain, "fmpy")
    work = tmp_path / "container"
    work.mkdir()
    node = assembly.AssemblyNode("fourbar_pi.fmu", step_size=chain.step, auto_link=False,
                                 auto_input=False, auto_output=False)
    files = {}
    for c in chain.components.values():
        files[c.name] = Path(c.source).name
        shutil.copyfile(c.fmu, work / files[c.name])
        node.add_fmu(files[c.name])
        for name, value in c.bindings.items():
            node.add_start_value(files[c.name], name,
                                 str(int(value)) if isinstance(value, bool) else repr(value))
    for link in chain.connections:
        node.add_link(files[link.start[0]], link.start[1], files[link.end[0]], link.end[1])
    for element, variable in chain.recorded():
        node.add_output(files[element], variable, f"{element}_{variable}")
    node.make_fmu(work)
    result = simulate_fmu(str(work / "fourbar_pi.fmu"), stop_time=chain.stop_time,
                          output_interval=chain.step)
    assert result["time"][0] == 0.0  # fmpy records the start too: the chain's steps follow
    mine = {"time": result["time"][1:],
            **{k: result[k.replace(".", "_")][1:] for k in reference.values}}
    np.testing.assert_allclose(mine["time"], reference.time, rtol=0, atol=1e-12)
    _assert_close(mine, reference, reference.values)
