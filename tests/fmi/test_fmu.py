"""The FMUs as a host meets them: built, validated, driven through fmpy."""
import json
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from conftest import EPS
from fmu_host import Host

pytestmark = pytest.mark.integration
PAPER_TRICYCLE = {"paper_c31": True, "rtol": 1e-10, "atol": 1e-10}


@pytest.mark.parametrize("name", ["FourBar", "Tricycle", "Beam"])
def test_model_description_is_valid_and_declares_units(fmus, name):
    assert validate_fmu(str(fmus[name])) == []
    md = read_model_description(str(fmus[name]))
    units = {v.name: v.unit for v in md.modelVariables}
    assert {u.name for u in md.unitDefinitions} >= {"rad/s"}
    assert units["u1_0"] in ("rad/s", "m/s")
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(md.initialUnknowns) == len(outputs) > 5


def test_fourbar_figures_at_fmu_level(fmus):
    r = simulate_fmu(str(fmus["FourBar"]), stop_time=1000.0, output_interval=10.0,
                     output=["f1", "KE", "max_abs_V", "n_steps"])
    assert r["time"][-1] == 1000.0
    assert r["KE"][0] == pytest.approx(7 / 6 * 5.0 * 0.2 ** 3 * 0.1 ** 2, rel=1e-13)
    assert abs(r["f1"][-1] - 0.6) < 2e-7
    assert abs(r["KE"][-1] / r["KE"][0] - 1) < 2e-6
    # Eq. (13)'s V is amplified by 1/sin(q2 - q3) at the toggles; still rounding-level
    assert r["max_abs_V"][-1] < 1e-12
    projected = simulate_fmu(str(fmus["FourBar"]), stop_time=1000.0, output_interval=10.0,
                             start_values={"project_positions": True}, output=["f1"])
    assert np.max(np.abs(projected["f1"] - 0.6)) < 1e-12


def test_tricycle_figures_at_fmu_level(fmus):
    path = str(fmus["Tricycle"])
    none = simulate_fmu(path, stop_time=120.0, output_interval=1.0,
                        start_values={**PAPER_TRICYCLE, "method": "none"}, output=["V2", "V3"])
    expected_v0 = 6.1 - 0.5 * math.tan(0.1984) * 59.70
    assert none["V2"][0] == pytest.approx(expected_v0, abs=1e-15)
    assert np.max(np.abs(none["V2"] / expected_v0 - 1)) < 1e-9
    re = simulate_fmu(path, stop_time=120.0, output_interval=1.0,
                      start_values={**PAPER_TRICYCLE, "method": "reimpose"},
                      output=["u1", "u2", "u3", "V2", "V3", "n_steps"])
    u = np.max(np.abs(np.column_stack([re["u1"], re["u2"], re["u3"]])), axis=1)
    assert np.all(np.abs(re["V2"][1:]) <= 4 * EPS * u[1:])
    assert np.all(np.abs(re["V3"][1:]) <= 4 * EPS * u[1:])


@pytest.mark.parametrize("step", [1e-3, 1e-2, 0.1, 1.0, 10.0])
def test_same_result_for_communication_steps_from_1ms_to_10s(fmus, step):
    """Final state at 10 s within the integrator's tolerance of a 10 s single step."""
    names = ["q1", "q2", "q3", "u1", "u2", "u3"]
    ref = simulate_fmu(str(fmus["FourBar"]), stop_time=10.0, output_interval=10.0,
                       start_values={"rtol": 1e-10}, output=names)
    r = simulate_fmu(str(fmus["FourBar"]), stop_time=10.0, output_interval=step,
                     start_values={"rtol": 1e-10}, output=names + ["max_abs_V"])
    assert r["time"][-1] == pytest.approx(10.0, abs=1e-12)
    final = np.array([r[n][-1] for n in names])
    np.testing.assert_allclose(final, [ref[n][-1] for n in names], rtol=0, atol=1e-8)
    assert r["max_abs_V"][-1] < 1e-13


@pytest.mark.parametrize("integrator", ["kutta_merson", "RK45", "DOP853"])
def test_saved_state_restores_exactly(fmus, integrator):
    host = Host(fmus["FourBar"], start_values={"integrator": integrator})
    names = ["q1", "q2", "q3", "u1", "u2", "u3", "V2", "KE", "n_steps"]
    for _ in range(7):
        host.step(0.7)
    state = host.fmu.getFMUstate()
    serialized = host.fmu.serializeFMUstate(state)
    assert json.loads(bytes(serialized))  # plain numbers as JSON, no pickle
    t1 = host.t
    first = []
    for _ in range(20):
        host.step(0.35)
        first.append(host.get(*names))
    host.fmu.setFMUstate(host.fmu.deSerializeFMUstate(serialized))
    host.t = t1
    second = []
    for _ in range(20):
        host.step(0.35)
        second.append(host.get(*names))
    assert first == second
    host.fmu.freeFMUstate(state)
    host.close()


def test_failed_step_is_reported_and_leaves_the_state_as_it_was(fmus):
    host = Host(fmus["Tricycle"], start_values={"steer_input": True})
    host.step(0.5)
    before = host.get("u1", "u2", "u3", "n_steps")
    host.set("q4", 1.55)  # beyond the documented limit q4_limit = 1.5 rad
    with pytest.raises(FMICallException) as info:
        host.fmu.doStep(currentCommunicationPoint=host.t, communicationStepSize=0.5)
    assert "discard" in str(info.value).lower()
    assert any("q4" in message and "1.55" in message for _, message in host.log)
    assert host.get("u1", "u2", "u3", "n_steps") == before
    host.set("q4", 0.3)  # the host recovers: a valid input, and the FMU goes on
    host.step(0.5)
    assert host.get("n_steps")[0] > before[3]
    host.close()


@pytest.mark.parametrize("start_values, words", [
    ({"lA": -1.0}, ["parameter `lA`", "got -1", "positive [m]"]),
    ({"method": "magic"}, ["method", "magic", "reimpose"]),
    ({"rtol": math.nan}, ["rtol", "nan"]),
    ({"integrator": "Euler"}, ["integrator", "Euler"]),
])
def test_invalid_parameter_gives_fmi_error_and_log_not_a_crash(fmus, start_values, words):
    host = Host(fmus["FourBar"], instance="bad", start_values=start_values)
    errors = [m for status, m in host.log if status == 3]  # logged with fmi2Error
    with pytest.raises(FMICallException) as info:
        host.step(0.1)  # every step is refused
    assert "discard" in str(info.value).lower()
    text = " ".join(errors)
    for word in words:
        assert word in text
    host.close()  # the instance is still sound: it frees cleanly


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_non_finite_input_is_refused_naming_it(fmus, value):
    host = Host(fmus["FourBar"])
    host.step(1.0)
    before = host.get("q1", "u1", "torque", "n_steps")
    host.set("torque", value)
    assert any(status == 3 and "torque" in m and str(value) in m for status, m in host.log)
    with pytest.raises(FMICallException):
        host.fmu.doStep(currentCommunicationPoint=host.t, communicationStepSize=1.0)
    assert host.get("q1", "u1", "torque", "n_steps") == before  # nothing moved
    host.set("torque", 0.0)  # a finite value: the FMU goes on from where it was
    host.step(1.0)
    assert host.get("n_steps")[0] > before[3]
    host.close()


def test_two_fmus_side_by_side_in_libcosim_agree_with_fmpy(fmus):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(step_size=int(0.1e9))
    fb = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["FourBar"].resolve()),
                                                   instance_name="fourbar"))
    tri = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus["Tricycle"].resolve()),
                                                    instance_name="tricycle"))
    refs = {}
    for index in (fb, tri):
        refs[index] = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    execution.real_initial_value(fb, refs[fb]["lA"], 0.2)
    execution.real_initial_value(fb, refs[fb]["u1_0"], -0.2)
    execution.string_initial_value(fb, refs[fb]["integrator"], "DOP853")
    execution.boolean_initial_value(tri, refs[tri]["paper_c31"], True)
    execution.real_initial_value(tri, refs[tri]["F"], 5.0)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    assert execution.simulate_until(target_time=int(5e9))
    names_fb, names_tri = ["q1", "u1", "KE"], ["u1", "u3", "V2"]
    got_fb = observer.last_real_values(fb, [refs[fb][n] for n in names_fb])
    got_tri = observer.last_real_values(tri, [refs[tri][n] for n in names_tri])
    ref_fb = simulate_fmu(str(fmus["FourBar"]), stop_time=5.0, output_interval=0.1,
                          start_values={"lA": 0.2, "u1_0": -0.2, "integrator": "DOP853"},
                          output=names_fb)
    ref_tri = simulate_fmu(str(fmus["Tricycle"]), stop_time=5.0, output_interval=0.1,
                           start_values={"paper_c31": True},
                           input=np.array([(0.0, 5.0, 0.1984), (5.0, 5.0, 0.1984)],
                                          dtype=[("time", float), ("F", float), ("q4", float)]),
                           output=names_tri)
    np.testing.assert_allclose(got_fb, [ref_fb[n][-1] for n in names_fb], rtol=1e-12)
    np.testing.assert_allclose(got_tri[:2], [ref_tri[n][-1] for n in names_tri[:2]], rtol=1e-12)
    # V2 is rounding noise in both hosts (their step grids differ in the last bit)
    assert abs(got_tri[2]) < 4 * EPS * got_tri[0] and abs(ref_tri["V2"][-1]) < 4 * EPS * got_tri[0]
    assert got_fb[1] != pytest.approx(-0.1)  # the start value set in libcosim was applied


def test_beam_fmu_stops_at_its_event_and_balances_energy(fmus):
    r = simulate_fmu(str(fmus["Beam"]), stop_time=0.5, output_interval=0.002,
                     start_values={"n_modes": 3},
                     output=["x", "energy", "W_F", "projection_energy", "stopped", "t_event",
                             "max_abs_V", "q1", "q4"])
    assert r["stopped"][-1] and not r["stopped"][0]
    assert 0.05 < r["t_event"][-1] < r["time"][-1] + 1e-12 < 0.5
    assert abs(r["x"][-1] - 0.2) < 1e-8
    balance = r["energy"] - r["energy"][0] - r["W_F"] + r["projection_energy"]
    assert np.max(np.abs(balance)) < 1e-6 * r["W_F"][-1]
    assert r["max_abs_V"][-1] < 1e-12
    assert np.all(r["q4"] == 0.0) and np.any(r["q1"] != 0.0)  # modes beyond n_modes stay 0


def test_beam_fmu_refuses_parameters_without_static_equilibrium(fmus):
    host = Host(fmus["Beam"], instance="newtons", start_values={"EJ": 0.084})
    with pytest.raises(FMICallException):
        host.step(0.001)
    assert any(status == 3 and "no static equilibrium" in m and "5.69" in m
               for status, m in host.log)
    host.close()


def test_steps_that_vary_from_call_to_call(fmus):
    """A master that changes its step at every call, 1e-4 s to 3 s, with a rollback midway."""
    import cvfmu

    rng = np.random.default_rng(11)
    steps = 10 ** rng.uniform(-4, 0.5, size=60)
    host = Host(fmus["FourBar"], start_values={"rtol": 1e-10})
    for h in steps[:30]:
        host.step(h)
    saved, t_saved = host.fmu.getFMUstate(), host.t
    for h in steps[30:]:
        host.step(h)
    first = host.get("q1", "u1")
    host.fmu.setFMUstate(saved)
    host.t = t_saved
    for h in steps[30:]:
        host.step(h)
    assert host.get("q1", "u1") == first  # the rollback replays exactly
    ref = cvfmu.simulate("fourbar", host.t, rtol=1e-10, output_interval=host.t)
    np.testing.assert_allclose(first, [ref["q1"][-1], ref["u1"][-1]], rtol=0, atol=1e-8)
    assert host.get("max_residual")[0] < 1e-16
    host.close()


def test_a_fixed_parameter_set_after_initialization_is_refused_not_half_applied(fmus):
    host = Host(fmus["FourBar"])
    host.step(1.0)
    host.set("lA", 0.5)
    refusals = [m for status, m in host.log if status == 3 and "`lA` is fixed" in m]
    assert refusals and "0.5 refused, it stays 0.2" in refusals[0]
    assert host.get("lA") == [0.2]  # what is read is what the motion uses
    host.step(1.0)
    assert host.get("f1")[0] == pytest.approx(0.6, abs=1e-9)  # lD = 0.6: the loop unchanged
    host.close()


def test_do_step_before_initialization_is_refused_not_fatal(fmus):
    host = Host(fmus["FourBar"], start_values=None)  # instantiated, never initialized
    with pytest.raises(FMICallException) as info:
        host.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    assert "discard" in str(info.value).lower()
    assert any(status == 3 and "before initialization" in m for status, m in host.log)
    host.initialize({})  # the instance is sound: it initializes and steps afterwards
    host.step(0.1)
    assert host.get("n_steps")[0] > 0
    host.close()


def test_the_model_description_says_ranges_and_base_units(fmus):
    """An FMU says what it accepts: each parameter's range as min/max (a positive length has
    min 0; the value 0 itself is refused by the check), and each unit's SI base units."""
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(fmus["FourBar"])).modelVariables}
    assert float(variables["lA"].min) == 0.0 and variables["lA"].max is None
    assert float(variables["rtol"].min) == float(variables["atol"].min) == 0.0  # tolerances
    beam = {v.name: v for v in read_model_description(str(fmus["Beam"])).modelVariables}
    assert (int(beam["n_modes"].min), int(beam["n_modes"].max)) == (0, 6)
    md = read_model_description(str(fmus["Tricycle"]))
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (units["J"].kg, units["J"].m, units["J"].s) == (1, 2, -2)
    assert (units["m/s"].m, units["m/s"].s) == (1, -1)
