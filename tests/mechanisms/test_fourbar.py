"""The four-bar against independent figures: hand derivation, sympy, the paper's Eq. (30)."""
import math

import numpy as np
import pytest
import sympy as sp

from cvfmu.mechanisms import FourBar
from cvfmu.engine.methods import impose
from conftest import run

L = 0.2
RHO = 5.0
J = RHO * L ** 3
Q0 = np.radians([60.0, 0.0, -60.0])
NO_TORQUE = (0.0,)  # the input values w: the crank torque


def test_initial_kinetic_energy_is_seven_sixths_rho_l3_u1_squared():
    r = run("fourbar", 1.0, output_interval=1.0)
    expected = 7 / 6 * J * 0.1 ** 2
    assert expected == pytest.approx(4.6667e-4, abs=5e-9)
    assert r["KE"][0] == pytest.approx(expected, rel=1e-13)


def test_paper_coefficients_at_start():
    fb = FourBar()
    G, _ = fb.constraints(0.0, Q0, NO_TORQUE)
    C = -np.linalg.solve(G[:, 1:], G[:, :1])
    assert C[0, 0] == pytest.approx(-0.5, abs=1e-14)  # C21, Eq. (27)
    assert C[1, 0] == pytest.approx(1.0, abs=1e-14)  # C31, Eq. (28)


@pytest.fixture(scope="module")
def lagrange_oracle():
    """M and f of the open three-rod chain from its kinetic energy, integrated along each
    rod, and Lagrange's equations by differentiation (no use of the code's c_ij)."""
    q = sp.symbols("q1:4")
    u = sp.symbols("u1:4")
    lengths = sp.symbols("lA lB lC", positive=True)
    rho, s, torque = sp.symbols("rho s torque")
    T = 0
    for k in range(3):
        # velocity of the point at distance s along rod k
        vx = sum(-lengths[j] * sp.sin(q[j]) * u[j] for j in range(k)) - s * sp.sin(q[k]) * u[k]
        vy = sum(lengths[j] * sp.cos(q[j]) * u[j] for j in range(k)) + s * sp.cos(q[k]) * u[k]
        T += sp.integrate(rho * (vx ** 2 + vy ** 2) / 2, (s, 0, lengths[k]))
    T = sp.simplify(T)
    p = sp.Matrix([sp.diff(T, ui) for ui in u])
    M = p.jacobian(u)
    Q = sp.Matrix([torque, 0, 0])
    f = Q - p.jacobian(q) * sp.Matrix(u) + sp.Matrix([sp.diff(T, qi) for qi in q])
    args = (q, u, lengths, rho, torque)
    return sp.lambdify(args, M, "numpy"), sp.lambdify(args, f, "numpy")


@pytest.mark.parametrize("seed", range(5))
def test_mass_matrix_and_forces_match_lagrange(lagrange_oracle, seed):
    M_of, f_of = lagrange_oracle
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.1, 1.0, 3)
    rho = rng.uniform(0.5, 10.0)
    torque = rng.normal()
    q, u = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
    fb = FourBar(FourBar.Parameters(*lengths, lD=1.0, rho=rho))
    args = (q, u, lengths, rho, torque)
    np.testing.assert_allclose(fb.mass_matrix(0.0, q, NO_TORQUE), np.array(M_of(*args), float),
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fb.forces(0.0, q, u, (torque,)), np.array(f_of(*args), float).ravel(),
                               rtol=1e-10, atol=1e-12)


def test_gamma_is_minus_gdot_u():
    """gamma = -G' u, with G' taken by central differences along q' = u."""
    rng = np.random.default_rng(7)
    fb = FourBar()
    q, u = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3)
    h = 1e-6
    Gdot = (fb.constraints(0, q + h * u, NO_TORQUE)[0] - fb.constraints(0, q - h * u, NO_TORQUE)[0]) / (2 * h)
    np.testing.assert_allclose(fb.gamma(0.0, q, u, NO_TORQUE), -Gdot @ u, rtol=1e-8, atol=1e-10)


def eq30(fb, q, u):
    """The paper's Eq. (30): u1+ = sum_r m_r u_r / (m1 + C21 m2 + C31 m3), u_r+ = C_r1 u1+."""
    s12, s13, s23 = math.sin(q[0] - q[1]), math.sin(q[0] - q[2]), math.sin(q[1] - q[2])
    p = fb.params
    c21 = -p.lA * s13 / (p.lB * s23)  # Eq. (27) for general lengths
    c31 = p.lA * s12 / (p.lC * s23)  # Eq. (28)
    M = fb.mass_matrix(0.0, q, NO_TORQUE)
    m_hat = M[0] + c21 * M[1] + c31 * M[2]
    u1 = m_hat @ u / (m_hat[0] + c21 * m_hat[1] + c31 * m_hat[2])
    return np.array([u1, c21 * u1, c31 * u1])


@pytest.mark.parametrize("seed", range(10))
def test_g_form_reimposition_equals_eq30(seed):
    rng = np.random.default_rng(seed)
    fb = FourBar()
    q, _ = fb.consistent_start(np.array([rng.uniform(0.3, 1.3), 0.2, -0.8]), np.zeros(3),
                               NO_TORQUE)
    u = rng.normal(scale=0.1, size=3)
    G, g = fb.constraints(0.0, q, NO_TORQUE)
    u_new = impose(fb.mass_matrix(0.0, q, NO_TORQUE), G, g, u)
    np.testing.assert_allclose(u_new, eq30(fb, q, u), rtol=0, atol=1e-14)


def test_g_form_reimposition_is_finite_at_a_toggle_position():
    fb = FourBar()
    # q2 = q3: B and C collinear, so Eqs. (27)-(28) divide by zero; G keeps full rank
    q = np.array([math.pi / 3, 0.0, 0.0])
    G, g = fb.constraints(0.0, q, NO_TORQUE)
    assert np.linalg.matrix_rank(G) == 2
    u = np.array([0.1, -0.05, 0.02])
    with pytest.raises(ZeroDivisionError):
        eq30(fb, q, u)
    u_new = impose(fb.mass_matrix(0.0, q, NO_TORQUE), G, g, u)
    assert np.all(np.isfinite(u_new))
    assert np.max(np.abs(G @ u_new - g)) < 1e-16


def test_reimpose_1000s_holds_constraints_and_invariants(fourbar_reimpose_1000):
    r = fourbar_reimpose_1000
    assert r.info["status"] == "ok"
    fb = FourBar()
    q = np.column_stack([r["q1"], r["q2"], r["q3"]])
    u = np.column_stack([r["u1"], r["u2"], r["u3"]])
    g_residual = np.array([np.max(np.abs(fb.constraints(0, qi, NO_TORQUE)[0] @ ui)) for qi, ui in zip(q, u)])
    assert np.max(g_residual[1:]) <= 1e-15  # every step after the first
    # Eq. (13)'s V divides by sin(q2 - q3): bounded by rounding away from the toggles
    away = np.abs(np.sin(r["q2"] - r["q3"])) > 1e-2
    assert np.max(np.abs(np.column_stack([r["V2"], r["V3"]])[away])) <= 1e-15
    assert len(r) > 5000 and np.all(np.isfinite(r["V2"]))
    assert abs(r["f1"][-1] - 0.6) < 2e-7
    assert abs(r["KE"][-1] / r["KE"][0] - 1) < 2e-6


def test_position_projection_keeps_the_loop_closed():
    r = run("fourbar", 1000.0, project_positions=True, output_interval=10.0)
    assert np.max(np.abs(r["f1"] - 0.6)) < 1e-12
    assert abs(r["KE"][-1] / r["KE"][0] - 1) < 2e-6


def test_baumgarte_sign():
    """V' + 2 alpha V = 0: alpha = +0.2 damps; the printed alpha = -0.2 grows like e^(0.4 t)."""
    none = run("fourbar", 100.0, method="none", output_interval=1.0)
    damped = run("fourbar", 100.0, method="baumgarte", alpha=0.2, output_interval=1.0)
    printed = run("fourbar", 100.0, method="baumgarte", alpha=-0.2, output_interval=1.0)
    assert damped.info["max_abs_V"] < 0.1 * none.info["max_abs_V"]
    assert printed.info["max_abs_V"] > 1e3 * none.info["max_abs_V"]
