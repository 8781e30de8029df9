"""A new option or output is one Python declaration, in both runtimes.

The native runtime's values come from one table printed from the Python declarations
(cvfmu.native.build.fmu_table: each row where its value lives, its type, when it is set,
what it must be), so that get, set, the defaults and the saved FMU state of the native FMU
serve a variable nothing in C names. Shown with a throwaway option (declared by a method,
as cvfmu.engine.methods declares its options) and a throwaway output (a counter, declared in
cvfmu.engine.simulation.COUNTERS; `h`, the integrator's next step size, which both runtimes
keep): the Python FMU's core and a native FMU built while they are declared both have them.
"""
import dataclasses

import pytest

from tests.paths import ROOT
from cvfmu.engine import methods, simulation
from cvfmu.engine.options import Option
from cvfmu.fmi import core

from fmu_host import Host

PENDULUM = ROOT / "models" / "benchmarks" / "pendulum.py"
THROWAWAY = Option("throwaway", float, 0.5, "an option of no effect, declared by the test",
                   positive=True)
STEP_SIZE = (float, "the integrator's next step size (declared by the test)", "s")


@pytest.fixture
def declared(monkeypatch):
    """The two declarations, as if written in the source: the option among the `eliminate`
    method's, the output among the counters. cvfmu.engine.simulation makes its Options
    class from the declarations when imported; it is made again here for the new one."""
    monkeypatch.setattr(methods.Eliminate, "options", methods.Eliminate.options + (THROWAWAY,))
    monkeypatch.setitem(simulation.COUNTERS, "h", STEP_SIZE)
    options = dataclasses.make_dataclass(
        "Options", [(o.name, object, dataclasses.field(default=o.default))
                    for o in simulation.all_options()],
        frozen=True, namespace={"__post_init__": simulation._check_options})
    monkeypatch.setattr(simulation, "Options", options)
    monkeypatch.setattr(core, "Options", options)


def test_the_python_fmu_has_the_throwaway_option_and_output(declared):
    log = []
    fmu = core.MechanismCore(PENDULUM, "Pendulum", lambda level, text: log.append(text))
    variables = {v.name: v for v in fmu.interface}
    assert variables["throwaway"].causality == "parameter"
    assert variables["h"].causality == "output" and variables["h"].unit == "s"
    assert fmu.values["throwaway"] == 0.5
    fmu.setter(variables["throwaway"])(2.5)
    saved = fmu.get_state()
    fmu.setter(variables["throwaway"])(1.25)
    fmu.set_state(saved)
    assert fmu.values["throwaway"] == 2.5
    fmu.exit_initialization_mode()
    assert fmu.do_step(0.0, 0.1), log
    assert fmu.values["h"] > 0


def test_the_native_fmu_has_them_with_no_c_file_touched(declared, native_toolchain, tmp_path,
                                                        monkeypatch, derivation_cache):
    from cvfmu.native.build import build_native_fmu

    monkeypatch.setenv("CVFMU_CACHE", str(derivation_cache))
    fmu = build_native_fmu(PENDULUM, tmp_path)
    host = Host(fmu, start_values=None)
    assert host.vars["throwaway"].causality == "parameter"
    assert float(host.vars["throwaway"].start) == 0.5
    assert host.vars["h"].causality == "output" and host.vars["h"].unit == "s"
    host.fmu.setupExperiment(startTime=0.0)
    host.fmu.enterInitializationMode()
    assert host.get("throwaway") == [0.5]
    host.set("throwaway", 2.5)
    saved = host.fmu.getFMUstate()
    host.set("throwaway", 1.25)
    assert host.get("throwaway") == [1.25]
    host.fmu.setFMUstate(saved)   # the option's value is part of the saved state
    assert host.get("throwaway") == [2.5]
    with pytest.raises(Exception):
        host.set("throwaway", -1.0)
    assert any("parameter `throwaway` must be positive, got -1" in m for _, m in host.log)
    assert host.get("throwaway") == [2.5]
    host.fmu.exitInitializationMode()
    host.step(0.1)
    h = host.get("h")[0]
    assert h > 0
    running = host.fmu.getFMUstate()
    host.step(0.1)
    assert host.get("h")[0] > 0
    host.fmu.setFMUstate(running)   # the output comes back with the run
    assert host.get("h") == [h]
    with pytest.raises(Exception):
        host.set("throwaway", 3.0)
    assert any("variable throwaway cannot be set after initialization" in m
               for _, m in host.log)
