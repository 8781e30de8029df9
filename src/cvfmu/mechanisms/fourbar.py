"""The planar four-bar linkage of the paper (Fig. 5, Eqs. 26-30).

Uniform links A, B, C of lengths lA, lB, lC and mass per unit length rho; D (length lD)
is the frame. q1, q2, q3 are the angles of A, B, C from n1, and u_r = q_r'. With the
end point C^ of C freed, the three links form an open chain pinned at the origin, and
its kinetic energy is T = 1/2 sum_ij c_ij cos(q_i - q_j) u_i u_j with

    c_ii = m_i l_i^2 / 3 + l_i^2 sum_{k>i} m_k,
    c_ij = l_i l_j (m_j / 2 + sum_{k>j} m_k)      (i < j),   m_k = rho l_k,

so Lagrange's equations give M_ij = c_ij cos(q_i - q_j) and
f_i = Q_i - sum_j c_ij sin(q_i - q_j) u_j^2 (Eq. 26 for the paper's lengths).

Effects a scene may switch on (all off cost nothing): ``gravity`` along -n2 with the plane
vertical (f_i -= g l_i (m_i/2 + sum_{k>i} m_k) cos q_i), ``joint_damping`` (a viscous torque
c w at each of the four pins, w the pin's relative angular speed), ``crank_torque`` (the
input torque on A).

The loop closes through the holonomic constraints (C^ at the far pin of D)

    Phi = [lA cos q1 + lB cos q2 + lC cos q3 - lD,  lA sin q1 + lB sin q2 + lC sin q3],

so G = Phi_q, g = 0 and gamma = -G' u. The paper's form u_k = C_k1 u1 (Eqs. 27-28)
divides by sin(q2 - q3), which vanishes at the toggle positions; G does not.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import root

from ..errors import ParameterError
from ..engine.model import Mechanism, Signal, violation_measure, parameter, switch


@dataclasses.dataclass
class FourBarParameters:
    """The paper's data: l = 0.2 m, lA = l, lB = 2l, lC = l, lD = 3l, rho = 5 kg/m."""

    lA: float = parameter(0.2, "m", "length of the crank A", positive=True)
    lB: float = parameter(0.4, "m", "length of the coupler B", positive=True)
    lC: float = parameter(0.2, "m", "length of the rocker C", positive=True)
    lD: float = parameter(0.6, "m", "length of the frame D", positive=True)
    rho: float = parameter(5.0, "kg/m", "mass per unit length of the links", positive=True)
    g: float = parameter(9.81, "m/s2", "gravitational acceleration along -n2 (with gravity)",
                         minimum=0.0)
    c_joint: float = parameter(1e-3, "N.m.s/rad", "viscous damping at each pin (with "
                               "joint_damping)", minimum=0.0)
    gravity: bool = switch(False, "effect gravity: the plane is vertical, g along -n2",
                           effect="gravity")
    joint_damping: bool = switch(False, "effect joint_damping: viscous torques at the pins",
                                 effect="joint_damping")
    crank_torque: bool = switch(True, "effect crank_torque: the input torque acts on A",
                                effect="crank_torque")


class FourBar(Mechanism):
    name = "fourbar"
    Parameters = FourBarParameters
    inputs = (Signal("torque", "N.m", "torque on the crank A about n3"),)
    consistent_start_default = True  # the paper gives q1, q2, q3 and u1 only

    coordinates = (Signal("q1", "rad", "angle of the crank A", math.radians(60)),
                   Signal("q2", "rad", "angle of the coupler B", 0.0),
                   Signal("q3", "rad", "angle of the rocker C", math.radians(-60)))
    speeds = (Signal("u1", "rad/s", "angular speed of A", -0.1),
              Signal("u2", "rad/s", "angular speed of B", 0.05),
              Signal("u3", "rad/s", "angular speed of C", -0.1))
    violations = (violation_measure(2, "rad/s", "u2 - C21 u1, Eq. (13)"),
                  violation_measure(3, "rad/s", "u3 - C31 u1, Eq. (13)"))
    dependent = (1, 2)
    extra_outputs = (Signal("f1", "m", "lA cos q1 + lB cos q2 + lC cos q3 (equals lD)"),
                     Signal("KE", "J", "kinetic energy"),
                     Signal("energy", "J", "kinetic + gravity potential energy"))
    # relative angular speeds at the pins O, A-B, B-C and C-hat: w = J u
    PIN_RATES = np.array([[1.0, 0, 0], [-1, 1, 0], [0, -1, 1], [0, 0, 1]])

    def __init__(self, params=None):
        super().__init__(params)
        p = self.params
        self.lengths = np.array([p.lA, p.lB, p.lC])
        masses = p.rho * self.lengths
        c = np.empty((3, 3))
        for i in range(3):
            for j in range(i, 3):
                outboard = masses[j + 1:].sum()
                if i == j:
                    c[i, i] = self.lengths[i] ** 2 * (masses[i] / 3 + outboard)
                else:
                    c[i, j] = c[j, i] = self.lengths[i] * self.lengths[j] * (masses[j] / 2
                                                                           + outboard)
        self.c = c
        outboard = np.array([masses[i + 1:].sum() for i in range(3)])
        self.gravity_coefficients = p.g * self.lengths * (masses / 2 + outboard)
        self.damping_matrix = p.c_joint * self.PIN_RATES.T @ self.PIN_RATES

    def mass_matrix(self, t, q, w):
        return self.c * np.cos(q[:, None] - q[None, :])

    def forces(self, t, q, u, w):
        p = self.params
        f = -(self.c * np.sin(q[:, None] - q[None, :])) @ (u * u)
        if p.crank_torque:
            f[0] += w[0]  # the torque
        if p.gravity:
            f -= self.gravity_coefficients * np.cos(q)
        if p.joint_damping:
            f -= self.damping_matrix @ u
        return f

    effect_of_input = {"torque": "crank_torque"}

    def qdot(self, t, q, u, w):
        return u

    def constraints(self, t, q, w):
        G = np.vstack([-self.lengths * np.sin(q), self.lengths * np.cos(q)])
        return G, np.zeros(2)

    def gamma(self, t, q, u, w):
        u2 = u * u
        return np.array([self.lengths @ (np.cos(q) * u2), self.lengths @ (np.sin(q) * u2)])

    def holonomic(self, t, q, w):
        Phi = np.array([self.lengths @ np.cos(q) - self.params.lD, self.lengths @ np.sin(q)])
        return Phi, self.constraints(t, q, w)[0]

    def outputs(self, t, q, u, w, wanted=None):
        out = {}
        if wanted is None or "f1" in wanted:
            out["f1"] = float(self.lengths @ np.cos(q))
        if wanted is None or {"KE", "energy"} & wanted:
            out["KE"] = float(0.5 * u @ self.mass_matrix(t, q, w) @ u)
            height = self.gravity_coefficients @ np.sin(q) if self.params.gravity else 0.0
            out["energy"] = out["KE"] + float(height)
        return out

    def consistent_start(self, q, u, w):
        """Close the loop from q1 (q2, q3 as the initial guess), then u2, u3 from u1."""
        q1 = q[0]
        p = self.params
        lengths = {"lA": p.lA, "lB": p.lB, "lC": p.lC, "lD": p.lD}
        longest = max(lengths, key=lengths.get)
        others = sum(v for k, v in lengths.items() if k != longest)
        if lengths[longest] > others:
            rest = " + ".join(k for k in lengths if k != longest)
            raise ParameterError(f"the four-bar cannot close in any position: {longest} = "
                                 f"{lengths[longest]:g} m > {rest} = {others:g} m")
        # the coupler and rocker must span the crank tip's distance to the pin D
        reach = math.hypot(p.lD - p.lA * math.cos(q1), p.lA * math.sin(q1))
        if not abs(p.lB - p.lC) <= reach <= p.lB + p.lC:
            raise ParameterError(f"the four-bar cannot close at q1_0 = {q1:.6g} rad: the crank "
                                 f"tip is {reach:.6g} m from the pin D, the coupler and rocker "
                                 f"span {abs(p.lB - p.lC):g} to {p.lB + p.lC:g} m")

        def closure(q23):
            return self.holonomic(0.0, np.array([q1, *q23]), w)[0]

        sol = root(closure, q[1:], tol=1e-14)
        if np.max(np.abs(closure(sol.x))) > 1e-12:
            raise ParameterError(f"the four-bar's closure did not converge from q1_0 = "
                                 f"{q1:.6g} rad, q2_0 = {q[1]:.6g} rad, q3_0 = {q[2]:.6g} rad: "
                                 f"{sol.message.strip()}")
        q = np.array([q1, *sol.x])
        G, g = self.constraints(0.0, q, w)
        u = u.copy()
        u[1:] = np.linalg.solve(G[:, 1:], g - G[:, 0] * u[0])
        return q, u
