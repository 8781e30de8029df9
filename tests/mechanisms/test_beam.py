"""The beam against independent figures: closed-form mode integrals, the kinetic and potential
energy integrated over the length with Lagrange's equations, the exact (unlinearized)
support kinematics, an energy balance, and the fold of the kgf-misread parameters."""
import math

import numpy as np
import pytest

import cvfmu
from cvfmu.errors import ParameterError
from cvfmu.mechanisms import Beam
from cvfmu.mechanisms.beam import CantileverModes
from conftest import run

XI, WEIGHTS = np.polynomial.legendre.leggauss(80)


def nodes(L):
    return (XI + 1) * L / 2, WEIGHTS * L / 2


def test_modes_are_the_normalized_clamped_free_modes():
    L = 1.3
    m = CantileverModes(6, L)
    np.testing.assert_allclose(m.lambda_L, [1.875104, 4.694091, 7.854757, 10.995541,
                                            14.137168, 17.278760], atol=1e-6)
    xi, w = nodes(L)
    Phi = np.array([m.phi(s) for s in xi])
    np.testing.assert_allclose(Phi.T @ (w[:, None] * Phi), L * np.eye(6), atol=1e-10)
    np.testing.assert_allclose(m.phi(0.0), 0, atol=1e-14)
    np.testing.assert_allclose(m.dphi(0.0), 0, atol=1e-12)
    assert np.all(np.abs(m.ddphi(L)) < 1e-8 * m.lam ** 2)  # free end: no moment
    np.testing.assert_allclose(np.abs(m.phi(L)), 2.0, rtol=1e-10)


def test_mode_integrals_match_their_closed_forms():
    m = CantileverModes(6, 1.0)
    np.testing.assert_allclose(m.E, 2 * m.sigma / m.lambda_L, rtol=1e-10)  # E_j = 2 s_j/(l_j L)
    np.testing.assert_allclose(m.F, 2 / m.lambda_L ** 2, rtol=1e-10)  # F_j = 2/(l_j L)^2


class LagrangeOracle:
    """M and f from T = 1/2 rho int |v_P|^2 dxi and V = gravity + strain, both by quadrature
    over the length, with Lagrange's equations by complex-step differentiation."""

    def __init__(self, beam: Beam):
        self.b, p = beam, beam.params
        self.v = beam.v
        self.xi, self.w = nodes(p.L)
        self.Phi = np.array([beam.modes.phi(s) for s in self.xi]).reshape(len(self.xi), self.v)
        self.Phi2 = np.array([beam.modes.ddphi(s) for s in self.xi]).reshape(len(self.xi), self.v)
        self.rho = p.M / p.L

    def T(self, q, u):
        v = self.v
        th = q[v + 2]
        y, ydot = self.Phi @ q[:v], self.Phi @ u[:v]
        c, s = np.cos(th), np.sin(th)
        along, across = -y * u[v + 2], self.xi * u[v + 2] + ydot  # a1, a2 components
        vx = u[v] + along * c - across * s
        vy = u[v + 1] + along * s + across * c
        return 0.5 * self.rho * np.sum(self.w * (vx * vx + vy * vy))

    def V(self, q):
        p, v = self.b.params, self.v
        y = self.Phi @ q[:v]
        height = q[v + 1] + self.xi * np.sin(q[v + 2]) + y * np.cos(q[v + 2])
        return (self.rho * p.g * np.sum(self.w * height)
                + 0.5 * p.EJ * np.sum(self.w * (self.Phi2 @ q[:v]) ** 2))

    def M(self, q):
        n = self.v + 3
        E = np.eye(n)
        Td = np.array([self.T(q, E[i]) for i in range(n)])
        return np.array([[self.T(q, E[i] + E[j]) - Td[i] - Td[j] for j in range(n)]
                         for i in range(n)])

    def f(self, q, u, x):
        h = 1e-30
        n = self.v + 3
        E = np.eye(n)
        dT_dq = np.array([self.T(q + 1j * h * E[i], u).imag / h for i in range(n)])
        dV_dq = np.array([self.V(q + 1j * h * E[i]).imag / h for i in range(n)])
        dp_dt = sum((self.M(q + 1j * h * E[i]) @ u).imag / h * u[i] for i in range(n))
        return -dV_dq + dT_dq - dp_dt + self.drive(q, x)

    def drive(self, q, x):
        """F b_T . v_P at xi = x, b_T = a1 + y'(x) a2, differentiated by the speeds."""
        b, v = self.b, self.v
        th = q[v + 2]
        y, dy = b.modes.phi(x) @ q[:v], b.modes.dphi(x) @ q[:v]
        a1, a2 = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        bT = a1 + dy * a2
        rows = []
        for r in range(v + 3):
            e = np.eye(v + 3)[r]
            vel = (np.array([e[v], e[v + 1]]) - y * e[v + 2] * a1
                   + (x * e[v + 2] + b.modes.phi(x) @ e[:v]) * a2)
            rows.append(b.params.F * bT @ vel)
        return np.array(rows)


def random_state(beam, rng, scale=0.02):
    v, p = beam.v, beam.params
    q = np.concatenate([rng.normal(scale=scale, size=v) / (1 + np.arange(v)) ** 2,
                        rng.normal(size=2), [rng.uniform(-0.5, 0.5)],
                        [rng.uniform(p.D, p.L)]])
    u = np.concatenate([rng.normal(scale=scale, size=v), rng.normal(size=3)])
    return q, u


@pytest.mark.parametrize("n_modes, seed", [(6, 0), (6, 1), (3, 2), (1, 3)])
def test_mass_matrix_and_forces_match_lagrange(n_modes, seed):
    beam = Beam(Beam.Parameters(n_modes=n_modes))
    oracle = LagrangeOracle(beam)
    rng = np.random.default_rng(seed)
    q, u = random_state(beam, rng)
    M = beam.mass_matrix(0.0, q, ())
    np.testing.assert_allclose(M, oracle.M(q[:-1]), rtol=0, atol=1e-8 * np.abs(M).max())
    f = beam.forces(0.0, q, u, ())
    f_oracle = oracle.f(q[:-1], u, q[-1])
    np.testing.assert_allclose(f, f_oracle, rtol=0, atol=1e-8 * np.abs(f_oracle).max())


def exact_constraints(beam, q, u):
    """The unlinearized normal velocities of the material points at the supports, and the
    exact x' = -(v_B . a1 - y theta')."""
    v, p = beam.v, beam.params
    qm, um, th, x = q[:v], u[:v], q[v + 2], q[v + 3]
    c, s = math.cos(th), math.sin(th)
    Ua1, Ua2 = u[v] * c + u[v + 1] * s, -u[v] * s + u[v + 1] * c
    normal = []
    for xi in (x - p.D, x):
        y, dy, ydot = beam.modes.phi(xi) @ qm, beam.modes.dphi(xi) @ qm, beam.modes.phi(xi) @ um
        normal.append(-math.sin(dy) * (Ua1 - y * u[v + 2])
                      + math.cos(dy) * (Ua2 + xi * u[v + 2] + ydot))
    xdot = -(Ua1 - (beam.modes.phi(x) @ qm) * u[v + 2])
    return np.array(normal), xdot


def test_linearized_constraints_and_contact_kinematics_agree_to_second_order():
    """Eqs. (45), (46), (48) against the exact kinematics: the difference shrinks like eps^2
    as the modal amplitudes shrink like eps, so every first-order term is right."""
    beam = Beam(Beam.Parameters(n_modes=4))
    v = beam.v
    rng = np.random.default_rng(5)
    q, u = random_state(beam, rng, scale=1.0)
    q[v + 2] = 0.3
    errors = []
    for eps in (1e-2, 5e-3):
        qe, ue = q.copy(), u.copy()
        qe[:v] *= eps
        ue[:v] *= eps
        G, _ = beam.constraints(0.0, qe, ())
        ue[v + 1], ue[v + 2] = 0.0, 0.0
        ue[[v + 1, v + 2]] = -G[:, :v + 1] @ ue[:v + 1]  # on the linearized constraints
        normal, xdot = exact_constraints(beam, qe, ue)
        errors.append((np.max(np.abs(normal)), abs(beam.qdot(0.0, qe, ue, ())[-1] - xdot)))
    ratios = np.array(errors[0]) / np.array(errors[1])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (errors, ratios)


def test_gamma_is_minus_gdot_u():
    beam = Beam(Beam.Parameters(n_modes=6))
    rng = np.random.default_rng(9)
    q, u = random_state(beam, rng)
    qdot = beam.qdot(0.0, q, u, ())
    h = 1e-6
    Gdot = (beam.constraints(0, q + h * qdot, ())[0] - beam.constraints(0, q - h * qdot, ())[0]) / (2 * h)
    np.testing.assert_allclose(beam.gamma(0.0, q, u, ()), -Gdot @ u, rtol=1e-7, atol=1e-9)


def test_static_start_of_a_rigid_beam_holds_its_weight_along_the_incline():
    """n_modes = 0: the rigid beam lies along U, and F(0) carries M g sin(alpha)."""
    beam = Beam(Beam.Parameters(n_modes=0))
    q0, F0 = beam.static_start()
    p = beam.params
    assert q0[2] == pytest.approx(p.alpha, abs=1e-14)
    assert F0 == pytest.approx(p.M * p.g * math.sin(p.alpha), rel=1e-12)


def test_static_start_satisfies_the_equilibrium_and_eqs_55_57():
    beam = Beam()
    q0, F0 = beam.static_start()
    v = beam.v
    z = np.concatenate([q0[:v + 2], [q0[v + 2] - beam.params.alpha, F0]])
    assert np.max(np.abs(beam._static_residual(z, beam.params.g))) < 1e-10
    assert 0 < F0 < beam.params.F  # holds the beam; the drive then accelerates it


def test_paper_values_read_as_newtons_have_no_static_equilibrium():
    with pytest.raises(ParameterError) as info:
        cvfmu.simulate("beam", 0.2, parameters={"EJ": 0.084})
    text = str(info.value)
    assert "no static equilibrium" in text and "0.084" in text
    fold = float(text.split("folds at g = ")[1].split()[0])
    assert fold == pytest.approx(5.69, abs=0.01), text


@pytest.fixture(scope="module")
def beam_run():
    return run("beam", 1.0, method="reimpose", output_interval=0.002,
               parameters={"n_modes": 4})


def test_run_ends_when_b_bar_reaches_the_first_support(beam_run):
    r = beam_run
    assert r.info["status"] == "ok"
    assert r["stopped"][-1] == 1.0
    t_event = r.info["t_event"]
    assert r["time"][-1] == t_event and 0.05 < t_event < 0.5
    speed = abs(np.gradient(r["x"], r["time"])[-2])
    assert abs(r["x"][-1] - 0.2) <= 1e-9 * speed  # located to 1e-9 s


def test_energy_balance_with_reimpose(beam_run):
    """Constraint forces do no work: E(t) - E(0) = W_F(t) - (energy the impositions removed)."""
    r = beam_run
    balance = r["energy"] - r["energy"][0] - r["W_F"] + r["projection_energy"]
    assert np.max(np.abs(balance)) < 1e-6 * np.max(np.abs(r["W_F"]))
    assert r["W_F"][-1] > 1.0  # the drive did real work (F 3.5 N over 0.8 m)
    # the impositions remove kinetic energy only (zero to rounding: -1e-13 of the work)
    assert -1e-13 * r["W_F"][-1] <= r["projection_energy"][-1] < 1e-6 * r["W_F"][-1]
    assert r.info["max_abs_V"] < 1e-12
