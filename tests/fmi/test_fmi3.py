"""FMI 3.0 FMUs (pythonfmu3) from the same slave code as the FMI 2.0 ones: same outputs to
1e-12 through fmpy; array start values and saved states through cvfmu's array setter,
which stands in for pythonfmu3's np.reshape(newshape=...) one that numpy 2.4 breaks."""
import math
import subprocess
import sys

import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave


# (model, FMI 2 start values, FMI 3 start values, inputs, stop time, step)
CASES = {
    "FourBar": ({"q1_0": 1.2, "torque": 0.02}, {"q_0": [1.2, 0.0, -math.pi / 3],
                                               "torque": 0.02}, 5.0, 0.1),
    "Tricycle": ({"u1_0": 5.0, "F": 1.0, "track_position": True},
                 {"u_0": [5.0, 6.1, 6.1], "F": 1.0, "track_position": True}, 10.0, 0.5),
    "Beam": ({}, {}, 0.13, 0.005),  # the end event is at 0.1293 s
    "SpeedController": ({"speed": 0.5, "kp": 3.0}, {"speed": 0.5, "kp": 3.0}, 1.0, 0.1),
}


@pytest.mark.parametrize("model", CASES)
def test_fmi3_and_fmi2_fmus_give_the_same_outputs(fmus, fmus3, model):
    start2, start3, stop, step = CASES[model]
    md2 = fmpy.read_model_description(str(fmus[model]))
    md3 = fmpy.read_model_description(str(fmus3[model]))
    assert md3.fmiVersion == "3.0" and md3.coSimulation.canGetAndSetFMUstate
    outputs = [v.name for v in md2.modelVariables if v.causality == "output"
               and v.type == "Real"]
    assert set(outputs) <= {v.name for v in md3.modelVariables}
    r2 = fmpy.simulate_fmu(str(fmus[model]), stop_time=stop, output_interval=step,
                           start_values=start2, output=outputs)
    r3 = fmpy.simulate_fmu(str(fmus3[model]), stop_time=stop, output_interval=step,
                           start_values=start3, output=outputs)
    assert len(r2) == len(r3) > 3
    for name in outputs:
        scale = max(1.0, float(np.max(np.abs(r2[name]))))
        assert np.max(np.abs(r3[name] - r2[name])) <= 1e-12 * scale, name


@pytest.mark.parametrize("model", ["FourBar", "SpeedController"])
def test_the_time_variable_follows_the_steps(fmus3, model):
    md = fmpy.read_model_description(str(fmus3[model]))
    assert next(v for v in md.modelVariables if v.name == "time").causality == "independent"
    slave, vr = _slave(fmus3[model])
    try:
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(4):
            slave.doStep(0.25 * k, 0.25)
        assert slave.getFloat64([vr["time"]]) == [pytest.approx(1.0, abs=1e-12)]
    finally:
        slave.terminate()
        slave.freeInstance()


def test_array_outputs_hold_the_coordinates_and_speeds(fmus3):
    r = fmpy.simulate_fmu(str(fmus3["FourBar"]), stop_time=1.0, output_interval=0.1,
                          start_values={"q_0": [1.2, 0.0, -math.pi / 3]},
                          output=["q", "u", "q1", "q2", "q3", "u1", "u2", "u3", "f1"])
    np.testing.assert_array_equal(r["q"], np.column_stack([r["q1"], r["q2"], r["q3"]]))
    np.testing.assert_array_equal(r["u"], np.column_stack([r["u1"], r["u2"], r["u3"]]))
    assert r["q"][0, 0] == 1.2  # the array start value arrived
    np.testing.assert_allclose(r["f1"], 0.6, atol=1e-9)  # and the loop was closed from it


def _slave(path, name="instance"):
    md = fmpy.read_model_description(str(path))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def replay_after_restore(path) -> None:
    """Set u_0 (an array), step, save, step, restore, step again: the replay must be bit for
    bit. Run in a child process, since a fatal status in pythonfmu3 can take its host down."""
    slave, vr = _slave(path)
    try:
        slave.enterInitializationMode()
        slave.setFloat64([vr["u_0"]], [-0.3, 0.0, 0.0])
        slave.exitInitializationMode()
        t, h = 0.0, 0.1
        for _ in range(5):
            slave.doStep(t, h)
            t += h
        assert slave.getFloat64([vr["u_0"]], 3) == [-0.3, 0.0, 0.0]
        state, saved_t = slave.getFMUState(), t
        first = []
        for _ in range(5):
            slave.doStep(t, h)
            t += h
            first.append(slave.getFloat64([vr["q"]], 3))
        slave.setFMUState(state)
        again, t = [], saved_t
        for _ in range(5):
            slave.doStep(t, h)
            t += h
            again.append(slave.getFloat64([vr["q"]], 3))
        assert again == first, (again, first)
        slave.setFloat64([vr["torque"]], [0.01])  # a scalar setter next to the arrays
        slave.doStep(t, h)
        assert slave.getFloat64([vr["u1"]])[0] != first[-1][0]
    finally:
        slave.terminate()
        slave.freeInstance()


def test_array_start_values_and_saved_states_pass_through_the_array_setter(fmus3):
    """Fails (a fatal status, or a crash of the child) if the array setter is pythonfmu3's
    np.reshape(newshape=) one."""
    out = subprocess.run([sys.executable, __file__, str(fmus3["FourBar"])],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "replayed"


def test_pythonfmu3s_default_array_setter_needs_the_workaround():
    """The reason for cvfmu's setter: with numpy >= 2.4 pythonfmu3's own raises. If this
    starts passing without raising, pythonfmu3 (or numpy) fixed it and the setter can go."""
    from pythonfmu3 import Dimension, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64

    class Probe(Fmi3Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.a = np.zeros(3)
            self.register_variable(Float64("a", causality=Fmi3Causality.parameter,
                                           variability=Fmi3Variability.tunable,
                                           dimensions=[Dimension(start="3")]))

    probe = Probe(instance_name="probe")
    vr = next(k for k, v in probe.vars.items() if v.name == "a")
    if tuple(int(x) for x in np.__version__.split(".")[:2]) >= (2, 4):
        with pytest.raises(TypeError, match="newshape"):
            probe.set_float64([vr], [1.0, 2.0, 3.0])
    from cvfmu.fmi.fmi3 import MechanismSlave3

    class FourBar3(MechanismSlave3):
        mechanism = "fourbar"

    slave = FourBar3(instance_name="probe")
    vr = next(k for k, v in slave.vars.items() if v.name == "q_0")
    slave.set_float64([vr], [1.0, 2.0, 3.0])
    assert slave.get_float64([vr]) == [1.0, 2.0, 3.0]


def test_a_chain_of_fmi3_fmus_is_refused_naming_each_component(fmus3, tmp_path):
    from cvfmu.chains import ssp as chains
    from tests.chains.test_chains import make_chain

    ssp = make_chain(fmus3, tmp_path, "fourbar_pi")
    with pytest.raises(chains.ChainError) as info:
        chains.load(ssp)
    problems = info.value.problems
    assert len(problems) == 2
    for component in ("fourbar", "controller"):
        assert any(str(ssp) in p and f"component {component}" in p and "FMI 3.0" in p
                   for p in problems)


if __name__ == "__main__":
    replay_after_restore(sys.argv[1])
    print("replayed")


def test_fmi3_fmus_declare_their_effects_and_violations_like_the_fmi2_ones(fmus, fmus3):
    from cvfmu.fmi import annotation

    for name in ("FourBar", "Tricycle", "Beam"):
        assert annotation.read(fmus3[name]) == annotation.read(fmus[name]), name
    assert annotation.read(fmus3["FourBar"])["violations"] == ["V2", "V3"]
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus3["FourBar"])) == []
