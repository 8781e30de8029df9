"""A driver that changes lane: steers a no-side-slip vehicle from y = 0 onto y = lane_y.

The rear-axle point R of a vehicle with wheelbase L, heading psi, forward speed v and
steering angle delta moves by y_R' = v sin psi, psi' = v tan(delta) / L. The driver
places the lateral error e = y_R - lane_y on the linear law

    e'' + 2 zeta omega e' + omega^2 e = 0

by exact feedback linearization (v held constant): since e'' = v^2 cos(psi) tan(delta) / L,

    tan(delta) = -L (2 zeta omega v sin psi + omega^2 e) / (v^2 cos psi).

So the design predicts e(t) in closed form (:meth:`predicted_error`); the steering angle is
clipped to |delta| <= steer_max and held over each communication step. The speed is held by
F = k_speed (v_target - v). The driver reads the mass centre A* and gets R from
y_R = y - (L/2) sin psi (R lies L/2 behind A*, as in the tricycle).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..model import Signal, parameter
from .base import Partner


@dataclasses.dataclass
class PathDriverParameters:
    L: float = parameter(1.0, "m", "wheelbase: rear axle to front wheel", positive=True)
    lane_y: float = parameter(1.0, "m", "lateral position of the target lane")
    v_target: float = parameter(5.0, "m/s", "forward speed to hold", positive=True)
    omega: float = parameter(1.0, "rad/s", "natural frequency of the lateral error",
                             positive=True)
    zeta: float = parameter(0.9, "1", "damping ratio of the lateral error", positive=True)
    k_speed: float = parameter(5.0, "N.s/m", "speed gain: F = k_speed (v_target - v)",
                               minimum=0.0)
    steer_max: float = parameter(0.5, "rad", "largest |steering angle| commanded",
                                 positive=True, maximum=1.5)


class PathDriver(Partner):
    name = "path_driver"
    Parameters = PathDriverParameters
    inputs = (Signal("x", "m", "n1 coordinate of the mass centre"),
              Signal("y", "m", "n2 coordinate of the mass centre"),
              Signal("heading", "rad", "angle from n1 to the vehicle's axis"),
              Signal("speed", "m/s", "forward speed", 5.0))
    outputs = (Signal("F", "N", "drive force"),
               Signal("q4", "rad", "steering angle"),
               Signal("lateral_error", "m", "y_R - lane_y at the start of the last step"))

    def step(self, h):
        p, i = self.params, self.input_values
        psi, v = i["heading"], i["speed"]
        error = i["y"] - 0.5 * p.L * math.sin(psi) - p.lane_y
        if v > 1e-9:
            demand = -(2 * p.zeta * p.omega * v * math.sin(psi) + p.omega ** 2 * error)
            steer = math.atan(p.L * demand / (v * v * math.cos(psi)))
        else:  # at rest the steering has no effect on the path: keep it straight
            steer = 0.0
        self.output_values["q4"] = max(-p.steer_max, min(p.steer_max, steer))
        self.output_values["F"] = p.k_speed * (p.v_target - v)
        self.output_values["lateral_error"] = error

    def predicted_error(self, t, e0: float, de0: float = 0.0) -> np.ndarray:
        """e(t) of the design's law from e(0) = e0, e'(0) = de0 (underdamped or not)."""
        p = self.params
        t = np.asarray(t, dtype=float)
        a = p.zeta * p.omega
        if p.zeta < 1:
            wd = p.omega * math.sqrt(1 - p.zeta ** 2)
            return np.exp(-a * t) * (e0 * np.cos(wd * t) + (de0 + a * e0) / wd * np.sin(wd * t))
        if p.zeta == 1:
            return np.exp(-a * t) * (e0 + (de0 + a * e0) * t)
        r = p.omega * math.sqrt(p.zeta ** 2 - 1)
        s1, s2 = -a + r, -a - r
        c1 = (de0 - s2 * e0) / (s1 - s2)
        return c1 * np.exp(s1 * t) + (e0 - c1) * np.exp(s2 * t)
