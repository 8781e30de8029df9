"""The tricycle against hand derivations: Eq. (33) geometry, Eq. (34) corrected, Kane's Eq. (8)."""
import math

import numpy as np
import pytest

from cvfmu.mechanisms import Tricycle
from cvfmu.engine.methods import impose
from conftest import EPS, run

PAPER = {"paper_c31": True}
U0 = np.array([59.70, 6.1, 6.1])
Q4 = 0.1984
TOL = dict(rtol=1e-10, atol=1e-10)


def test_geometric_coefficients_follow_from_the_wheel_positions():
    """No side slip at A-bar (x = -L/2) and at the steered A-hat (x = +L/2), solved by hand."""
    tri = Tricycle(Tricycle.Parameters(L=2.0))
    G, _ = tri.constraints(0.0, np.zeros(0), tri.input_start())
    u1 = 3.0
    u = np.array([u1, 0.5 * math.tan(Q4) * u1, math.tan(Q4) / 2.0 * u1])
    v_rear_a2 = u[1] - 1.0 * u[2]
    v_front_d2 = -u[0] * math.sin(Q4) + (u[1] + 1.0 * u[2]) * math.cos(Q4)
    assert abs(v_rear_a2) < 1e-15 and abs(v_front_d2) < 1e-14
    assert np.max(np.abs(G @ u)) < 1e-15


def test_printed_form_gives_the_paper_initial_violation():
    r = run("tricycle", 1.0, method="none", parameters=PAPER, output_interval=1.0)
    expected = 6.1 - 0.5 * math.tan(Q4) * 59.70  # Eq. (13) with the printed C21 = C31
    assert expected == pytest.approx(0.0988119, abs=1e-7)
    assert r["V2"][0] == pytest.approx(expected, abs=1e-15)
    assert r["V3"][0] == pytest.approx(expected, abs=1e-15)


def test_none_keeps_the_violation_constant():
    """With G constant, Eq. (12) makes V' = 0: the second approach carries V unchanged."""
    r = run("tricycle", 120.0, method="none", parameters=PAPER, **TOL)
    assert r.info["status"] == "ok"
    for name in ("V2", "V3"):
        assert np.max(np.abs(r[name] / r[name][0] - 1)) < 1e-9


def test_corrected_eq34_is_the_imposition():
    tri = Tricycle(Tricycle.Parameters(paper_c31=True))
    p = tri.params
    c21, c31 = tri.coefficients(tri.input_start())
    u1 = (p.mA * U0[0] + c21 * p.mA * U0[1] + c31 * p.IA * U0[2]) / (
        p.mA * (1 + c21 ** 2) + c31 ** 2 * p.IA)
    G, g = tri.constraints(0.0, np.zeros(0), tri.input_start())
    u = impose(tri.mass_matrix(0.0, np.zeros(0), tri.input_start()), G, g, U0)
    np.testing.assert_allclose(u, [u1, c21 * u1, c31 * u1], rtol=1e-14)


def test_reimpose_holds_the_constraints_and_the_exact_straight_line():
    r = run("tricycle", 120.0, method="reimpose", parameters=PAPER, **TOL)
    assert r.info["status"] == "ok"
    u = np.column_stack([r["u1"], r["u2"], r["u3"]])
    V = np.column_stack([r["V2"], r["V3"]])
    bound = 4 * EPS * np.max(np.abs(u), axis=1)
    assert np.all(np.max(np.abs(V[1:]), axis=1) <= bound[1:])
    # Kane's Eq. (8) with u2 = C21 u1, u3 = C31 u1: (mA (1 + C21^2) + IA C31^2) u1' = F
    tri = Tricycle(Tricycle.Parameters(paper_c31=True))
    c21, c31 = tri.coefficients(tri.input_start())
    slope = 10.0 / (0.01 * (1 + c21 ** 2) + 0.25 * c31 ** 2)
    t, u1 = r["time"][1:], r["u1"][1:]
    # rounding: the gyroscopic forces mA u2 u3 (~1e6 N at the end) cancel to leave F = 10 N
    np.testing.assert_allclose(u1, u1[0] + slope * (t - t[0]), rtol=1e-10)
    assert len(t) >= 3


def test_baumgarte_needs_many_more_steps_and_leaves_a_violation():
    """Kutta-Merson runs Baumgarte's (500, 5) on its stability limit (h ~ 3.5e-3 s), where the
    violation does not decay further but sits at amplified rounding noise: its value at one
    instant ranges over 6e-9 .. 2e-6, so the level is checked over the last 20 s."""
    base = run("tricycle", 120.0, method="reimpose", parameters=PAPER, **TOL)
    baum = run("tricycle", 120.0, method="baumgarte", alpha=(500.0, 5.0), parameters=PAPER,
               output_interval=1.0, **TOL)
    assert baum.info["status"] == "ok"
    level = np.abs(baum["V2"][-20:])
    assert 1e-7 < level.max() < 1e-5
    assert np.all(level < 1e-5) and np.abs(baum["V2"][0]) > 0.09  # from 0.0988 down to it
    assert baum.info["n_steps"] >= 100 * base.info["n_steps"]


def test_position_is_integrated_only_when_asked_and_runs_on_the_steering_circle():
    plain = run("tricycle", 1.0, output_interval=1.0)
    assert "x" not in plain.dtype.names
    r = run("tricycle", 1.0, parameters={"track_position": True}, output_interval=0.01, **TOL)
    # With no side slip and q4 fixed, A turns about a fixed centre on the rear axle line,
    # at (-L/2, L/tan q4) in the a1, a2 axes of A: that centre must not move.
    L = 1.0
    rel = np.array([-L / 2, L / math.tan(Q4)])
    c, s = np.cos(r["heading"]), np.sin(r["heading"])
    centre = np.column_stack([r["x"] + c * rel[0] - s * rel[1], r["y"] + s * rel[0] + c * rel[1]])
    spread = np.max(np.abs(centre[2:] - centre[2]), axis=0)
    assert np.all(spread < 1e-7 * np.hypot(*rel)), spread
    assert r["heading"][-1] > 2 * math.pi  # at least one full turn, so the test has teeth


@pytest.mark.integration
def test_a_steered_run_does_not_depend_on_the_integrators_steps(fmus):
    """q4 moves the constraints: each new steering angle is imposed at the instant it is set
    (before the step integrates), so integrators of different step sequences give one motion.
    Imposed only after the first internal step, they ended metres apart."""
    import fmpy

    signal = np.array([(t, 0.3 * math.sin(0.5 * t)) for t in np.arange(0.0, 2.01, 0.05)],
                      dtype=[("time", float), ("q4", float)])
    ends = {}
    for integrator in ("kutta_merson", "DOP853", "RK45"):
        r = fmpy.simulate_fmu(str(fmus["Tricycle"]), stop_time=2.0, output_interval=0.05,
                              input=signal, output=["x", "y", "u1"],
                              start_values={"steer_input": True, "track_position": True,
                                            "consistent_start": True, "integrator": integrator,
                                            "rtol": 1e-10, "atol": 1e-12})
        ends[integrator] = np.array([r["x"][-1], r["y"][-1]])
    # (imposed after the first internal step instead, they ended 1 to 6 m apart in x)
    for integrator in ("DOP853", "RK45"):
        assert np.max(np.abs(ends[integrator] - ends["kutta_merson"])) < 1e-6, integrator


@pytest.mark.integration
def test_consistent_start_completes_the_dependent_speeds_from_u1(fmus):
    """u2 = tan(q4)/2 u1 and u3 = tan(q4)/L u1 (the no-slip geometry above) at t = 0."""
    from fmu_host import Host

    host = Host(fmus["Tricycle"], start_values={"consistent_start": True, "u1_0": 2.0,
                                                "L": 1.5})
    u1, u2, u3, V2, V3 = host.get("u1", "u2", "u3", "V2", "V3")
    host.close()
    assert (u1, V2, V3) == (2.0, 0.0, 0.0)
    assert u2 == pytest.approx(math.tan(Q4) / 2 * 2.0, rel=1e-15)
    assert u3 == pytest.approx(math.tan(Q4) / 1.5 * 2.0, rel=1e-15)


@pytest.mark.integration
def test_a_steering_input_without_steer_input_is_said_unused_once(fmus):
    """Without steer_input the tricycle keeps q4 at its start: a host that sets it is told
    (a Warning naming the input and the effect, once), and the motion is the unsteered one."""
    from fmu_host import Host

    runs = {}
    for steer in (0.3, None):
        host = Host(fmus["Tricycle"], start_values={"track_position": True})
        for k in range(4):
            if steer is not None:
                host.set("q4", steer * (k + 1))
            host.step(0.25)
        runs[steer] = (host.get("heading")[0], [m for s, m in host.log if s == 1])
        host.close()
    heading, warnings = runs[0.3]
    assert heading == runs[None][0]
    told = [m for m in warnings if "input `q4`" in m]
    assert len(told) == 1 and "steer_input" in told[0] and "is not used" in told[0]


def test_the_api_refuses_a_varying_steering_the_tricycle_would_not_read():
    import cvfmu

    with pytest.raises(cvfmu.ParameterError, match="switch on steer_input"):
        cvfmu.simulate("tricycle", 1.0, output_interval=0.1,
                       inputs={"q4": lambda t: 0.1 * t})


@pytest.mark.integration
def test_a_steering_angle_set_before_the_first_step_belongs_to_the_start(fmus):
    """A host that sets q4 after initialization, before its first doStep (libcosim and ecos
    set inputs before every step), gets the start of the host that set it during
    initialization: the consistent start is made again with it."""
    from fmu_host import Host

    start = {"steer_input": True, "track_position": True, "consistent_start": True,
             "integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12}
    ends = []
    for during_initialization in (True, False):
        host = Host(fmus["Tricycle"], start_values={**start, "q4": 0.5}
                    if during_initialization else start)
        for _ in range(20):
            host.set("q4", 0.5)
            host.step(0.1)
        ends.append(host.get("x", "y", "V2", "V3"))
        host.close()
    assert ends[0] == pytest.approx(ends[1], rel=1e-12, abs=1e-12)


def test_a_failed_step_keeps_the_new_input_for_its_retry():
    """A step that fails after an input changed is retried with that change still pending:
    the retry imposes it, as the first attempt would have."""
    from cvfmu import Simulation
    from cvfmu.errors import StepFailure

    def steered():
        sim = Simulation(Tricycle(Tricycle.Parameters(steer_input=True, track_position=True)),
                         integrator="DOP853", rtol=1e-10, atol=1e-12, consistent_start=True)
        sim.advance_to(0.1)
        sim.set_input("q4", 0.5)
        return sim

    clean, failing = steered(), steered()
    step, calls = failing._step, []

    def fail_once(solver):
        if not calls:
            calls.append(1)
            raise StepFailure("injected")
        step(solver)

    failing._step = fail_once
    with pytest.raises(StepFailure):
        failing.advance_to(1.0)
    failing.advance_to(1.0)
    clean.advance_to(1.0)
    assert failing.outputs()["x"] == pytest.approx(clean.outputs()["x"], rel=1e-13)
