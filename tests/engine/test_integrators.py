"""Kutta-Merson's tableau and order; every integrator with the post-step hook."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.integrate._ivp.rk import rk_step

from cvfmu.engine.integrators import INTEGRATORS, KuttaMerson
from conftest import run
from cvfmu.mechanisms import FourBar

KM = KuttaMerson


def test_tableau_properties():
    assert KM.B.sum() == pytest.approx(1.0, abs=1e-15)
    assert KM.B_hat.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(KM.A.sum(axis=1), KM.C, atol=1e-15)
    # 4th-order conditions of the propagated solution
    c, A, b = KM.C, KM.A, KM.B
    assert b @ c == pytest.approx(1 / 2)
    assert b @ c ** 2 == pytest.approx(1 / 3)
    assert b @ (A @ c) == pytest.approx(1 / 6)
    assert b @ c ** 3 == pytest.approx(1 / 4)
    assert b @ (c * (A @ c)) == pytest.approx(1 / 8)
    assert b @ (A @ c ** 2) == pytest.approx(1 / 12)
    assert b @ (A @ (A @ c)) == pytest.approx(1 / 24)
    # Merson's error estimate (h/30)(2k1 - 9k3 + 8k4 - k5)
    np.testing.assert_allclose(KM.E[:5] * 30, [-2, 0, 9, -8, 1], atol=1e-13)


def fixed_step_error(n_steps):
    """Global error at t = 2 of y' = y cos t, y(0) = 1 (exact: exp(sin t))."""
    fun = lambda t, y: y * np.cos(t)
    h = 2.0 / n_steps
    t, y = 0.0, np.array([1.0])
    f = fun(t, y)
    K = np.empty((KM.n_stages + 1, 1))
    for _ in range(n_steps):
        y, f = rk_step(fun, t, y, f, h, KM.A, KM.B, KM.C, K)
        t += h
    return abs(y[0] - np.exp(np.sin(2.0)))


def test_converges_with_order_four():
    errors = [fixed_step_error(n) for n in (20, 40, 80, 160)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 4) < 0.15), orders


def test_adaptive_solution_meets_its_tolerance():
    sol = solve_ivp(lambda t, y: y * np.cos(t), (0, 10), [1.0], method=KM, rtol=1e-9,
                    atol=1e-12)
    assert sol.success
    assert abs(sol.y[0, -1] - np.exp(np.sin(10.0))) < 1e-7


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
def test_every_integrator_reimposes_after_every_step(integrator):
    r = run("fourbar", 60.0, integrator=integrator, rtol=1e-8, atol=1e-10)
    assert r.info["status"] == "ok", r.info["message"]
    fb = FourBar()
    residual = [np.max(np.abs(fb.constraints(0, np.array([a, b, c]), (0.0,))[0] @ np.array([d, e, f])))
                for a, b, c, d, e, f in zip(*(r[k] for k in ("q1", "q2", "q3", "u1", "u2", "u3")))]
    assert max(residual[1:]) < 1e-15
    assert abs(r["KE"][-1] / r["KE"][0] - 1) < 1e-5
    assert r.info["n_rhs"] > r.info["n_steps"] > 10


def hooked_fixed_step_error(name, n_steps):
    """Global error at t = 2 of y' = y cos t, y(0) = 1 (exact: exp(sin t)) of the registered
    (hooked) solver held to n_steps equal steps: a tolerance so loose that every step is
    accepted, the step capped at h = 2 / n_steps (a power of two over n_steps: the times are
    exact, no short last step)."""
    fun = lambda t, y: y * np.cos(t)
    h = 2.0 / n_steps
    solver = INTEGRATORS[name](fun, 0.0, np.array([1.0]), 2.0, rtol=1e3, atol=1e3,
                               first_step=h, max_step=h)
    steps = 0
    while solver.status == "running":
        solver.step()
        steps += 1
    assert solver.status == "finished" and solver.t == 2.0 and steps == n_steps
    return abs(solver.y[0] - np.exp(np.sin(2.0)))


def test_rk23_converges_with_order_three():
    """Bogacki-Shampine 3(2) as registered (the class whose tableau the native runtime
    prints): halving the step divides the global error by 8 (order 3; the 2nd-order
    companion would give 4, an order-4 propagation 16)."""
    errors = np.array([hooked_fixed_step_error("RK23", n) for n in (32, 64, 128, 256)])
    ratios = errors[:-1] / errors[1:]
    assert np.all(np.abs(ratios - 8) < 0.6), ratios
    assert errors[-1] > 1e-10  # far above rounding: the ratios are the method's


def test_the_explicit_pairs_are_the_registrys_runge_kutta_classes():
    from scipy.integrate._ivp.rk import RungeKutta

    from cvfmu.engine.integrators import EXPLICIT, real_stability_limit

    assert EXPLICIT == ("kutta_merson", "RK45", "DOP853", "RK23")
    assert all(issubclass(INTEGRATORS[name], RungeKutta) for name in EXPLICIT)
    # R(z) = 1 + z + z^2/2 + z^3/6 for every 3-stage order-3 method: |R(-x)| <= 1 up to
    # x = 2.5127 (Hairer & Wanner II, Fig. 2.1)
    assert real_stability_limit("RK23") == pytest.approx(2.5127, abs=1e-4)
    assert real_stability_limit("Radau") == np.inf
