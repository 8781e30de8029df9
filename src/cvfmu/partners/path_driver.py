"""A driver that steers a no-side-slip vehicle onto a path: a lane or a circle.

The rear-axle point R of a vehicle with wheelbase L, heading psi, forward speed v and
steering angle delta moves by R' = v (cos psi, sin psi), psi' = v tan(delta) / L. The driver
places the lateral error e on the linear law

    e'' + 2 zeta omega e' + omega^2 e = 0

by exact feedback linearization (v held constant).

* Lane (radius = 0), the line y = lane_y: e = y_R - lane_y, e' = v sin psi and
  e'' = v^2 cos(psi) tan(delta) / L, so
  tan(delta) = -L (2 zeta omega v sin psi + omega^2 e) / (v^2 cos psi).
* Circle (radius > 0, counter-clockwise) about (0, lane_y + radius), so it touches
  y = lane_y at x = 0: with r = |R - centre|, phi the polar angle of R and the heading error
  chi = psi - phi - pi/2, e = radius - r, e' = v sin chi and
  e'' = v cos(chi) (v tan(delta) / L - v cos(chi) / r), so
  tan(delta) = L ((-2 zeta omega v sin chi - omega^2 e) / (v^2 cos chi) + cos(chi) / r).
  On the circle this is the kinematic steering angle atan(L / radius).

So the design predicts e(t) in closed form (:meth:`predicted_error`); the steering angle is
clipped to |delta| <= steer_max and held over each communication step. The speed is held by
F = k_speed (v_target - v). The driver reads the mass centre A* and gets R from
y_R = y - (L/2) sin psi (R lies L/2 behind A*, as in the tricycle).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..engine.model import Signal, parameter
from .base import Partner


@dataclasses.dataclass
class PathDriverParameters:
    L: float = parameter(1.0, "m", "wheelbase: rear axle to front wheel", positive=True)
    lane_y: float = parameter(1.0, "m", "lateral position of the target lane (for a circle: "
                              "of its point nearest the start)")
    radius: float = parameter(0.0, "m", "0: follow the lane y = lane_y; > 0: the circle of "
                              "this radius about (0, lane_y + radius), counter-clockwise",
                              minimum=0.0)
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
               Signal("lateral_error", "m", "lateral error e at the start of the last step "
                      "(y_R - lane_y, or radius - r)"))

    def step(self, h):
        p, i = self.params, self.input_values
        psi, v = i["heading"], i["speed"]
        x_r = i["x"] - 0.5 * p.L * math.cos(psi)
        y_r = i["y"] - 0.5 * p.L * math.sin(psi)
        if p.radius > 0:
            dx, dy = x_r, y_r - (p.lane_y + p.radius)
            r = math.hypot(dx, dy)
            chi = psi - math.atan2(dy, dx) - 0.5 * math.pi
            error, curvature = p.radius - r, math.cos(chi) / r
        else:
            chi, error, curvature = psi, y_r - p.lane_y, 0.0
        if v > 1e-9:
            demand = -(2 * p.zeta * p.omega * v * math.sin(chi) + p.omega ** 2 * error)
            steer = math.atan(p.L * (demand / (v * v * math.cos(chi)) + curvature))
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
