"""The partner blocks a chain needs: the PI controller's discrete law and the driver's
closed-form lateral error by hand, and their FMUs' handling of bad input."""
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from cvfmu.partners import PathDriver, SpeedController
from fmu_host import Host


@pytest.mark.parametrize("zeta", [0.5, 1.0, 2.0])
def test_predicted_error_solves_the_designed_law(zeta):
    driver = PathDriver(PathDriver.Parameters(omega=1.3, zeta=zeta))
    t, dt = np.linspace(0.0, 6.0, 6001), 1e-3
    e = driver.predicted_error(t, e0=-0.7, de0=0.4)
    de, d2e = np.gradient(e, dt), np.gradient(np.gradient(e, dt), dt)
    residual = d2e + 2 * zeta * 1.3 * de + 1.3 ** 2 * e
    assert np.max(np.abs(residual[5:-5])) < 1e-4
    assert e[0] == pytest.approx(-0.7) and (e[1] - e[0]) / dt == pytest.approx(0.4, abs=1e-2)


def test_pi_controller_steps_by_hand():
    c = SpeedController(SpeedController.Parameters(target=2.0, kp=1.5, ki=4.0, torque_max=3.1))
    c.input_values["speed"] = 1.0  # error 1 held
    h, torques = 0.1, []
    for _ in range(5):
        c.step(h)
        torques.append(c.output_values["torque"])
    # kp e + ki e h k = 1.5 + 0.4 k, clipped at 3.1 from k = 4 on, the integral frozen there
    assert torques == pytest.approx([1.9, 2.3, 2.7, 3.1, 3.1], abs=1e-12)
    assert c.integral == pytest.approx(0.4)  # 1.5 + 4 * 0.4 = 3.1: no wind-up beyond
    c.input_values["speed"] = 2.5  # error -0.5: the frozen integral unwinds at once
    c.step(h)
    assert c.output_values["torque"] == pytest.approx(-0.75 + 4.0 * 0.35)
    assert c.settling_time() == pytest.approx(math.log(100) * 1.5 / 4.0)


def test_driver_steers_by_the_feedback_linearization(fmus):
    host = Host(fmus["PathDriver"], start_values={"lane_y": 1.0, "v_target": 5.0, "L": 1.0,
                                                  "omega": 1.0, "zeta": 0.9, "k_speed": 5.0})
    for name, value in (("x", 3.0), ("y", 0.2), ("heading", 0.05), ("speed", 4.8)):
        host.set(name, value)
    host.step(0.01)
    q4, force, error = host.get("q4", "F", "lateral_error")
    e = 0.2 - 0.5 * math.sin(0.05) - 1.0
    demand = -(2 * 0.9 * 4.8 * math.sin(0.05) + e)
    assert error == pytest.approx(e, rel=1e-14)
    assert q4 == pytest.approx(math.atan(demand / (4.8 ** 2 * math.cos(0.05))), rel=1e-14)
    assert force == pytest.approx(5.0 * 0.2, rel=1e-14)
    host.close()


@pytest.mark.parametrize("model, start_values, words", [
    ("SpeedController", {"torque_max": -1.0}, ["parameter `torque_max`", "got -1", "positive"]),
    ("PathDriver", {"steer_max": 2.0}, ["parameter `steer_max`", "got 2", "(0, 1.5]"]),
])
def test_partner_with_a_bad_parameter_refuses_every_step_and_frees_cleanly(fmus, model,
                                                                           start_values, words):
    host = Host(fmus[model], instance="bad", start_values=start_values)
    with pytest.raises(FMICallException, match="discard"):
        host.step(0.1)
    text = " ".join(m for status, m in host.log if status == 3)
    assert all(w in text for w in words), text
    assert host.get("n_refused") == [1]
    host.close()


def test_partner_refuses_a_non_finite_input_and_goes_on_after_a_finite_one(fmus):
    host = Host(fmus["SpeedController"])
    host.step(0.1)
    host.set("speed", math.nan)
    with pytest.raises(FMICallException):
        host.fmu.doStep(currentCommunicationPoint=host.t, communicationStepSize=0.1)
    assert any("speed" in m and "nan" in m for _, m in host.log)
    host.set("speed", 0.5)
    host.step(0.1)
    assert host.get("error") == [pytest.approx(0.5)]
    host.close()
