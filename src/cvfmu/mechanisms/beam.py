"""The elastic beam driven over two fixed supports (the paper's Figs. 1-3, 6, 7; Eqs. 35-57).

A uniform Bernoulli-Euler beam B (length L, mass M = rho L, bending rigidity EJ) slides over
the supports N-bar-S and O-hat-S, a distance D apart on a line U at angle alpha to n1; an
actuator at O-hat-S drives it with a force F along the beam's tangent. Frame A is tangent to
the beam at its end B-bar (so the modes are clamped-free), at angle q_{v+3} to n1; B-bar is at
(q_{v+1}, q_{v+2}) in N; the deflection is y(xi) = sum_j phi_j(xi) q_j (Eq. 36) with v modes.

Speeds (Eqs. 37-40): u_j = q_j', u_{v+1}, u_{v+2} = v^{B-bar} . n1, n2, u_{v+3} = w^A . n3.
The contact coordinate x (from B-bar to O-hat-S along a1) is q_{v+4}, with Eq. (48) as its
kinematical equation. The constraints are Eqs. (45)-(46): no normal velocity of the beam's
material points at the supports, linearized in q_j, u_j as the paper does; they are in the
form u_k = C_k u (so G = [-C I], g = 0, and V = G u is Eq. 13's V_{v+2}, V_{v+3}).
F_r + F_r* are Eqs. (51)-(54) (checked in the tests against the beam's kinetic and potential
energy integrated over its length and Lagrange's equations).

Printed slips, corrected here: Eq. (48) reads cos q_{v+1}, sin q_{v+1} for q_{v+3}; Eq. (45)
has q_{n+3} for q_{v+3}; M = rho L (printed rho l); in Eq. (54) the gravity term is
-M g (L/2 cos q_{v+3} - sin q_{v+3} Z3), one bracket.

Effects a scene may switch on (all off cost nothing): ``gravity``, ``elasticity`` (n_modes
assumed modes; 0, a rigid beam, integrates no modal states), ``drive_force`` (F from t = 0+)
and ``structural_damping`` (modal viscous forces -2 zeta omega_j M u_j, omega_j the j-th
natural frequency of the free cantilever, beyond the paper).

State names keep the paper's v = 6 numbering for every number of modes: modal q1..q_v,
then q7, q8 (B-bar in N), q9 (the angle of a1), x; speeds u1..u_v, u7, u8, u9; V8, V9.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq, root

from ..errors import ParameterError
from ..engine.model import Mechanism, Signal, violation_measure, parameter, switch

MAX_MODES = 6
# lambda_j L of the clamped-free beam (roots of cos z cosh z = -1), the paper's table
TABLE_LAMBDA_L = (1.875104, 4.694091, 7.854757, 10.995541, 14.137168, 17.278760)
KGF = 9.81  # the paper's g: its "kg" values are kilogram-force at this g


class CantileverModes:
    """Clamped-free modes phi_j(xi) on [0, L], normalized so that int phi_j^2 dxi = L.

    phi = cosh z - cos z - sigma (sinh z - sin z), z = lambda xi, written with
    1 - sigma and e^-z so that the higher modes keep their accuracy near the free end.
    """

    def __init__(self, n: int, L: float):
        self.n, self.L = n, L
        self._cache = {}
        self.lambda_L = np.array([brentq(lambda z: math.cos(z) * math.cosh(z) + 1.0,
                                         z0 - 0.01, z0 + 0.01, xtol=1e-15)
                                  for z0 in TABLE_LAMBDA_L[:n]])
        lL = self.lambda_L
        self.lam = lL / L
        self.one_minus_sigma = (np.sin(lL) - np.cos(lL) - np.exp(-lL)) / (np.sinh(lL)
                                                                          + np.sin(lL))
        self.sigma = 1.0 - self.one_minus_sigma
        self.E = np.array([quad(lambda s: self._value(s)[j], 0, L, epsabs=1e-14, limit=200)[0]
                           for j in range(n)]) / L  # Eq. (50)
        self.F = np.array([quad(lambda s: s * self._value(s)[j], 0, L, epsabs=1e-14,
                                limit=200)[0] for j in range(n)]) / L ** 2

    def _value(self, xi):
        """phi without the cache (for quadrature over many points)."""
        z = self.lam * xi
        return (np.exp(-z) + self.one_minus_sigma * np.sinh(z) - np.cos(z)
                + self.sigma * np.sin(z))

    def at(self, xi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(phi, phi', phi'') of every mode at xi; the last few points are remembered,
        since one right-hand side asks for the same two support points many times."""
        key = float(xi) if np.isrealobj(xi) else None
        if key is not None and key in self._cache:
            return self._cache[key]
        z = self.lam * xi
        e, oms, sig = np.exp(-z), self.one_minus_sigma, self.sigma
        sh, ch, sn, cs = np.sinh(z), np.cosh(z), np.sin(z), np.cos(z)
        values = (e + oms * sh - cs + sig * sn,
                  self.lam * (-e + oms * ch + sn + sig * cs),
                  self.lam ** 2 * (e + oms * sh + cs - sig * sn))
        if key is not None:
            if len(self._cache) >= 8:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = values
        return values

    def phi(self, xi: float) -> np.ndarray:
        return self.at(xi)[0]

    def dphi(self, xi: float) -> np.ndarray:
        return self.at(xi)[1]

    def ddphi(self, xi: float) -> np.ndarray:
        return self.at(xi)[2]


@dataclasses.dataclass
class BeamParameters:
    """The paper's data, its kgf read at g = 9.81 m/s^2: EJ = 0.084 kgf m^2, F = 0.36 kgf."""

    n_modes: int = parameter(6, "", "effect elasticity: number of assumed modes v (0: a rigid "
                             "beam)", minimum=0, maximum=MAX_MODES, integer=True,
                             effect="elasticity")
    EJ: float = parameter(0.084 * KGF, "N.m2", "bending rigidity", positive=True)
    M: float = parameter(0.036, "kg", "mass of the beam (rho L)", positive=True)
    L: float = parameter(1.0, "m", "length of the beam", positive=True)
    D: float = parameter(0.2, "m", "distance between the supports", positive=True)
    alpha: float = parameter(0.2, "rad", "angle of the supports' line U to n1", minimum=-1.5,
                             maximum=1.5)
    F: float = parameter(0.36 * KGF, "N", "drive force along the tangent at O-hat-S, t > 0")
    g: float = parameter(9.81, "m/s2", "gravitational acceleration along -n2", minimum=0.0)
    zeta: float = parameter(0.02, "1", "modal damping ratio (with structural_damping)",
                            minimum=0.0)
    gravity: bool = switch(True, "effect gravity: the weight of the beam along -n2",
                           effect="gravity")
    drive_force: bool = switch(True, "effect drive_force: the actuator's force F for t > 0",
                               effect="drive_force")
    structural_damping: bool = switch(False, "effect structural_damping: modal viscous "
                                      "damping zeta", effect="structural_damping")


class Beam(Mechanism):
    name = "beam"
    Parameters = BeamParameters
    violations = (violation_measure(8, "m/s", "u_{v+2} - C u, Eq. (45)"),
                  violation_measure(9, "rad/s", "u_{v+3} - C u, Eq. (46)"))
    extra_outputs = (Signal("z0", "m", "distance of B-bar from the supports' line U"),
                     Signal("zL", "m", "distance of B-hat from the supports' line U"),
                     Signal("energy", "J", "kinetic + gravity + strain energy"),
                     Signal("F0", "N", "holding force of the static start"))
    WORK = Signal("W_F", "J", "work done by the drive force since t = 0")
    DISSIPATED = Signal("W_damping", "J", "energy dissipated by structural damping since t = 0")

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        if p.D >= p.L:
            raise ParameterError(f"parameter `D` must be less than L = {p.L} m, "
                                 f"got {p.D!r}")
        self.v = v = int(p.n_modes)
        self.modes = CantileverModes(v, p.L)
        self.stiffness = p.EJ * p.L * self.modes.lam ** 4  # EJ L lambda_j^4
        # modal damping 2 zeta omega_j M, omega_j = lambda_j^2 sqrt(EJ / rho)
        self.damping = 2 * p.zeta * self.modes.lam ** 2 * math.sqrt(p.EJ * p.L / p.M) * p.M
        self.quadratures = (((self.WORK,) if p.drive_force else ())
                            + ((self.DISSIPATED,) if p.structural_damping and v else ()))
        self.iX, self.iY, self.ith, self.ix = v, v + 1, v + 2, v + 3
        self.coordinates = tuple(Signal(f"q{j + 1}", "m", f"modal coordinate {j + 1}")
                                 for j in range(v)) + (
            Signal("q7", "m", "n1 coordinate of B-bar"),
            Signal("q8", "m", "n2 coordinate of B-bar"),
            Signal("q9", "rad", "angle from n1 to a1, the tangent at B-bar"),
            Signal("x", "m", "a1 distance from B-bar to the support O-hat-S"))
        self.speeds = tuple(Signal(f"u{j + 1}", "m/s", f"modal speed {j + 1}")
                            for j in range(v)) + (
            Signal("u7", "m/s", "v^{B-bar} . n1"), Signal("u8", "m/s", "v^{B-bar} . n2"),
            Signal("u9", "rad/s", "w^A . n3"))
        self.dependent = (v + 1, v + 2)
        self._start = None

    # -- geometry at the supports --------------------------------------------------------------
    def _at(self, q):
        """Mode values at the supports and the deflection quantities of Eqs. (45)-(48)."""
        x = q[self.ix]
        a = x - self.params.D
        m, qm = self.modes, q[:self.v]
        P, dP = m.phi(a), m.dphi(a)
        Q, dQ = m.phi(x), m.dphi(x)
        return x, a, P, dP, Q, dQ, qm

    def mass_matrix(self, t, q, w=()):
        v, Mb, L = self.v, self.params.M, self.params.L
        m, qm = self.modes, q[:v]
        s, c = math.sin(q[self.ith]), math.cos(q[self.ith])
        Z3, Z6 = m.E @ qm, qm @ qm
        M = np.zeros((v + 3, v + 3))
        M[range(v), range(v)] = Mb
        M[:v, v] = M[v, :v] = -Mb * s * m.E
        M[:v, v + 1] = M[v + 1, :v] = Mb * c * m.E
        M[:v, v + 2] = M[v + 2, :v] = Mb * L * m.F
        M[v, v] = M[v + 1, v + 1] = Mb
        M[v, v + 2] = M[v + 2, v] = -Mb * (c * Z3 + s * L / 2)
        M[v + 1, v + 2] = M[v + 2, v + 1] = Mb * (c * L / 2 - s * Z3)
        M[v + 2, v + 2] = Mb * (Z6 + L ** 2 / 3)
        return M

    def drive_forces(self, q, force: float) -> np.ndarray:
        """Generalized active forces of F b_T at P-hat, b_T = a1 + y'(x) a2 (Eqs. 49, 51-54)."""
        x, a, P, dP, Q, dQ, qm = self._at(q)
        s, c = math.sin(q[self.ith]), math.cos(q[self.ith])
        yx, dyx = Q @ qm, dQ @ qm
        return force * np.concatenate([Q * dyx, [c - dyx * s, s + dyx * c, x * dyx - yx]])

    def static_forces(self, q, force: float, g: float | None = None) -> np.ndarray:
        """f at u = 0: gravity, strain and a force along the tangent at P-hat (Eqs. 51-54)."""
        v, p = self.v, self.params
        m, qm = self.modes, q[:v]
        f = self.drive_forces(q, force) if force else np.zeros(v + 3)
        f[:v] -= self.stiffness * qm
        g = (p.g if p.gravity else 0.0) if g is None else g
        if g:
            s, c = math.sin(q[self.ith]), math.cos(q[self.ith])
            Mg = p.M * g
            f[:v] -= c * m.E * Mg
            f[v + 1] -= Mg
            f[v + 2] -= Mg * (p.L / 2 * c - s * (m.E @ qm))
        return f

    def forces(self, t, q, u, w=()):
        v, Mb, L = self.v, self.params.M, self.params.L
        m, qm, um = self.modes, q[:v], u[:v]
        s, c = math.sin(q[self.ith]), math.cos(q[self.ith])
        w = u[v + 2]
        Z3, Z4, Z5 = m.E @ qm, m.E @ um, qm @ um
        f = self.static_forces(q, self.params.F if self.params.drive_force else 0.0)
        if self.params.structural_damping:
            f[:v] -= self.damping * um
        f[:v] += Mb * w * w * qm
        f[v] += Mb * (L / 2 * w * w * c + 2 * w * c * Z4 - w * w * s * Z3)
        f[v + 1] += Mb * (L / 2 * w * w * s + 2 * w * s * Z4 + w * w * c * Z3)
        f[v + 2] += -2 * Mb * w * Z5
        return f

    def qdot(self, t, q, u, w=()):
        x, a, P, dP, Q, dQ, qm = self._at(q)
        v = self.v
        s, c = math.sin(q[self.ith]), math.cos(q[self.ith])
        u7, u8, u9 = u[v], u[v + 1], u[v + 2]
        xdot = (-u7 * c - u8 * s + (dQ @ qm) * (u7 * s - u8 * c)
                + ((Q @ qm) - x * (dQ @ qm)) * u9)  # Eq. (48), q_{v+3} for q_{v+1}
        return np.concatenate([u, [xdot]])

    def constraints(self, t, q, w=()):
        x, a, P, dP, Q, dQ, qm = self._at(q)
        v, D = self.v, self.params.D
        c = math.cos(q[self.ith])
        W = x * (dP @ qm) - a * (dQ @ qm)
        G = np.zeros((2, v + 3))
        G[0, :v] = (x * P - a * Q) / (D * c)  # Eq. (45)
        G[0, v] = -math.tan(q[self.ith]) - W / (D * c * c)
        G[0, v + 1] = 1.0
        G[1, :v] = -(P - Q) / D  # Eq. (46)
        G[1, v] = ((dP - dQ) @ qm) / (D * c)
        G[1, v + 2] = 1.0
        return G, np.zeros(2)

    def gamma(self, t, q, u, w=()):
        """-G' u, with G' taken along q' = A u + b at the current u."""
        x, a, P, dP, Q, dQ, qm = self._at(q)
        v, D = self.v, self.params.D
        m, um = self.modes, u[:v]
        th = q[self.ith]
        c, tn = math.cos(th), math.tan(th)
        w, u7 = u[v + 2], u[v]
        xdot = self.qdot(t, q, u)[self.ix]
        dya, dyx = dP @ qm, dQ @ qm
        dya_dt = xdot * (m.ddphi(a) @ qm) + dP @ um
        dyx_dt = xdot * (m.ddphi(x) @ qm) + dQ @ um
        W = x * dya - a * dyx
        W_dt = xdot * dya + x * dya_dt - xdot * dyx - a * dyx_dt
        S = x * P - a * Q
        S_dt = xdot * (P - Q + x * dP - a * dQ)
        row8 = (um @ (S_dt / c + S * tn * w / c) / D
                - u7 * (w / c ** 2 + (W_dt / c ** 2 + 2 * W * tn * w / c ** 2) / D))
        row9 = (-(um @ (dP - dQ)) * xdot / D
                + u7 * ((dya_dt - dyx_dt) / c + (dya - dyx) * tn * w / c) / D)
        return -np.array([row8, row9])

    # -- energy, outputs, start -------------------------------------------------------------
    def potential_energy(self, q) -> float:
        p, qm = self.params, q[:self.v]
        th = q[self.ith]
        gravity = p.M * p.g * (q[self.iY] + p.L / 2 * math.sin(th)
                               + (self.modes.E @ qm) * math.cos(th)) if p.gravity else 0.0
        return gravity + 0.5 * self.stiffness @ (qm * qm)

    def quadrature_rates(self, t, q, u, w=()):
        p, um = self.params, u[:self.v]
        rates = []
        if p.drive_force:
            rates.append(self.drive_forces(q, p.F) @ u)
        if p.structural_damping and self.v:
            rates.append(self.damping @ (um * um))
        return np.array(rates)

    def outputs(self, t, q, u, w=(), wanted=None):
        p, qm = self.params, q[:self.v]
        th = q[self.ith]
        out = {}
        normal = np.array([-math.sin(p.alpha), math.cos(p.alpha)])  # U passes through O
        if wanted is None or "z0" in wanted:
            out["z0"] = float(normal @ q[[self.iX, self.iY]])
        if wanted is None or "zL" in wanted:
            yL = self.modes.phi(p.L) @ qm
            tip = np.array([q[self.iX] + p.L * math.cos(th) - yL * math.sin(th),
                            q[self.iY] + p.L * math.sin(th) + yL * math.cos(th)])
            out["zL"] = float(normal @ tip)
        if wanted is None or "energy" in wanted:
            kinetic = 0.5 * u @ self.mass_matrix(t, q) @ u
            out["energy"] = float(kinetic + self.potential_energy(q))
        if wanted is None or "F0" in wanted:
            out["F0"] = self.static_start()[1]
        return out

    def terminal_event(self, t, q, u, w=()) -> float:
        """x - D: zero when B-bar reaches N-bar-S, where the run ends."""
        return q[self.ix] - self.params.D

    def consistent_start(self, q, u, w=()):
        return self.static_start()[0], np.zeros(self.v + 3)

    consistent_start_default = True

    def static_start(self) -> tuple[np.ndarray, float]:
        """q(0) and the holding force F(0) of static equilibrium under gravity (Eqs. 55-57).

        Solved by continuation in g from 0: where the static branch folds before the given
        g there is no equilibrium, and a ParameterError says at which g it folded.
        """
        if self._start is None:
            self._start = self._solve_static()
        return self._start

    def _static_residual(self, z, g):
        """Residual of the static equations in z = (q_1..q_v, X, Y, theta - alpha, F0):
        the angle is solved for as its difference from alpha, so that finite-difference
        Jacobians take absolute steps even where alpha is tiny."""
        v, p = self.v, self.params
        x0 = p.L  # B-hat at O-hat-S
        qm, X, Y, th, F0 = z[:v], z[v], z[v + 1], p.alpha + z[v + 2], z[v + 3]
        q = np.concatenate([z[:v + 2], [th, x0]])
        y0 = self.modes.phi(x0) @ qm
        ya = self.modes.phi(x0 - p.D) @ qm
        f = self.static_forces(q, F0, g if p.gravity else 0.0)
        G, _ = self.constraints(0.0, q)
        ind = list(range(v + 1))
        kane = f[ind] - G[:, ind].T @ f[[v + 1, v + 2]]  # Eq. (8) with C = -G_I
        geometry = [X - (x0 * (math.cos(p.alpha) - math.cos(th)) + y0 * math.sin(th)),  # (55)
                    Y - (x0 * (math.sin(p.alpha) - math.sin(th)) - y0 * math.cos(th)),  # (56)
                    th - (p.alpha - (y0 - ya) / p.D)]  # (57)
        return np.concatenate([kane, geometry])

    def _solve_static(self):
        v, p = self.v, self.params
        z = np.zeros(v + 4)  # the straight beam along U, at rest, holds at g = 0
        last_good = 0.0
        for g in np.linspace(0.0, p.g, 41):
            solved = self._continue_static(z, g)
            if solved is None:
                fold = self._locate_fold(z, last_good, g)
                raise ParameterError(
                    f"the beam has no static equilibrium for g = {p.g} m/s^2 with EJ = {p.EJ} "
                    f"N.m^2, M = {p.M} kg, L = {p.L} m, D = {p.D} m: the linearized static "
                    f"branch folds at g = {fold:.3g} m/s^2 (EJ in N.m^2, not kgf.m^2?)")
            z, last_good = solved, g
        q0 = np.concatenate([z[:v + 2], [p.alpha + z[v + 2], p.L]])
        return q0, float(z[v + 3])

    def _continue_static(self, z, g):
        """The static solution at g continued from z, or None where the branch is lost."""
        sol = root(self._static_residual, z, args=(g,), method="hybr", tol=1e-14)
        residual = np.max(np.abs(self._static_residual(sol.x, g)))
        jump = np.max(np.abs(sol.x[:self.v + 3] - z[:self.v + 3]))
        return sol.x if residual <= 1e-10 and jump <= 0.1 * self.params.L else None

    def _locate_fold(self, z, g_good, g_bad, iterations=20):
        """Bisect for the largest g the branch reaches, continuing from the last solution."""
        for _ in range(iterations):
            g_mid = 0.5 * (g_good + g_bad)
            solved = self._continue_static(z, g_mid)
            if solved is None:
                g_bad = g_mid
            else:
                z, g_good = solved, g_mid
        return g_good
