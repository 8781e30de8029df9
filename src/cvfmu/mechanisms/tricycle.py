"""The tricycle of the paper (Fig. 5, Eqs. 31-34): simple nonholonomic constraints.

Body A (mass mA, central moment of inertia IA about n3) on three massless wheels; the
rear wheels at A-bar, the steered front wheel D at A-hat, a distance L apart, with the
mass center A* midway. Speeds: v^{A*} = u1 a1 + u2 a2, w^A = u3 n3. Unconstrained
(Eq. 31): mA (u1' - u2 u3) = F, mA (u2' + u1 u3) = 0, IA u3' = 0.

No side slip (Eq. 32): v^{A-bar} . a2 = u2 - (L/2) u3 = 0 and
v^{A-hat} . d2 = -u1 sin q4 + (u2 + (L/2) u3) cos q4 = 0, hence (Eq. 33)

    u2 = C21 u1,  C21 = tan(q4) / 2;     u3 = C31 u1,  C31 = tan(q4) / L.

The paper prints C31 = 0.5 tan(q4) / L, which is what gives its V(0) = 0.09881;
``paper_c31`` reproduces the printed form. G = [-C I], g = 0; q4 is held constant over a
step, so gamma = 0. The position (x, y) of A* and the heading of a1 in N are integrated
only with ``track_position`` (the paper integrates the speeds alone).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError
from ..engine.model import Mechanism, Signal, violation_measure, parameter, switch


@dataclasses.dataclass
class TricycleParameters:
    """The paper's data: mA = 0.01 kg, IA = 0.25 kg m^2, L = 1 m."""

    mA: float = parameter(0.01, "kg", "mass of the body A", positive=True)
    IA: float = parameter(0.25, "kg.m2", "central moment of inertia of A about n3",
                          positive=True)
    L: float = parameter(1.0, "m", "distance from the rear axle A-bar to the front wheel A-hat",
                         positive=True)
    q4_limit: float = parameter(1.5, "rad", "largest steering angle |q4| accepted (tan q4 "
                                "blows up at pi/2)", positive=True, maximum=1.56)
    paper_c31: bool = switch(False, "use the printed C31 = 0.5 tan(q4)/L instead of tan(q4)/L")
    track_position: bool = switch(False, "effect track_position: also integrate the position "
                                  "and heading of A in N", effect="track_position")
    steer_input: bool = switch(False, "effect steer_input: the host steers through q4 during "
                               "the run (else q4 keeps its start value)", effect="steer_input")
    drive_force: bool = switch(True, "effect drive_force: the input F drives A", effect="drive_force")


class Tricycle(Mechanism):
    name = "tricycle"
    Parameters = TricycleParameters
    inputs = (Signal("F", "N", "drive force F . a1 at A-bar", 10.0),
              Signal("q4", "rad", "steering angle of the front wheel", 0.1984))

    speeds = (Signal("u1", "m/s", "v^A* . a1", 59.70),
              Signal("u2", "m/s", "v^A* . a2", 6.1),
              Signal("u3", "rad/s", "w^A . n3", 6.1))
    violations = (violation_measure(2, "m/s", "u2 - C21 u1, Eq. (13)"),
                  violation_measure(3, "rad/s", "u3 - C31 u1, Eq. (13)"))
    dependent = (1, 2)

    def __init__(self, params=None):
        super().__init__(params)
        self.M = np.diag([self.params.mA, self.params.mA, self.params.IA])
        self.zeros = np.zeros(2)

    @property
    def coordinates(self):
        if not self.params.track_position:
            return ()
        return (Signal("x", "m", "n1 coordinate of A* in N"),
                Signal("y", "m", "n2 coordinate of A* in N"),
                Signal("heading", "rad", "angle from n1 to a1"))

    def coefficients(self, w) -> tuple[float, float]:
        """(C21, C31) of Eq. (33) at the steering angle q4 = w[1]."""
        tan_q4 = math.tan(w[1])
        c31 = (0.5 if self.params.paper_c31 else 1.0) * tan_q4 / self.params.L
        return 0.5 * tan_q4, c31

    def mass_matrix(self, t, q, w):
        return self.M

    def forces(self, t, q, u, w):
        mA = self.params.mA
        f = np.array([mA * u[1] * u[2], -mA * u[0] * u[2], 0.0])
        if self.params.drive_force:
            f[0] += w[0]  # F
        return f

    def qdot(self, t, q, u, w):
        if not self.params.track_position:
            return q[:0]
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([u[0] * c - u[1] * s, u[0] * s + u[1] * c, u[2]])

    def constraints(self, t, q, w):
        c21, c31 = self.coefficients(w)
        return np.array([[-c21, 1.0, 0.0], [-c31, 0.0, 1.0]]), self.zeros

    def gamma(self, t, q, u, w):
        return self.zeros

    effect_of_input = {"F": "drive_force", "q4": "steer_input"}

    def check_inputs(self, w):
        super().check_inputs(w)
        q4 = w[1]
        if abs(q4) > self.params.q4_limit:
            raise ParameterError(f"input `q4` must satisfy |q4| <= q4_limit = "
                                 f"{self.params.q4_limit} rad (tan q4 is singular at pi/2), "
                                 f"got {q4!r}")
