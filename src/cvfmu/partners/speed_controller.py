"""A PI speed controller: holds a measured angular speed at a target with a torque.

With e = target - speed held over a step of length h, the integral I += e h and

    torque = clip(kp e + ki I, -torque_max, torque_max).

While the torque is saturated the integral is frozen if e would push it further
(conditional integration, the simplest anti-windup). For a plant of inertia J the
closed loop J s^2 + kp s + ki = 0 has a slow pole near -ki/kp when kp^2 >> 4 J ki, so the
error of a speed step falls to 1 % after about ln(100) kp / ki: :meth:`settling_time`.
The torque reaches the plant one step late, and kp h / J must stay well below one for the
sampled loop to be stable (the four-bar chain's J_min ~ 0.006 kg m^2 limits kp h to ~0.02).
"""
from __future__ import annotations

import dataclasses
import math

from ..engine.model import Signal, parameter
from .base import Partner


@dataclasses.dataclass
class SpeedControllerParameters:
    target: float = parameter(1.0, "rad/s", "target speed")
    kp: float = parameter(2.0, "N.m.s/rad", "proportional gain", minimum=0.0)
    ki: float = parameter(10.0, "N.m/rad", "integral gain", minimum=0.0)
    torque_max: float = parameter(10.0, "N.m", "largest |torque| applied", positive=True)


class SpeedController(Partner):
    name = "speed_controller"
    Parameters = SpeedControllerParameters
    inputs = (Signal("speed", "rad/s", "measured speed"),)
    outputs = (Signal("torque", "N.m", "torque to apply (from the previous step's speed)"),
               Signal("error", "rad/s", "target - speed at the start of the last step"))

    def __init__(self, params=None):
        super().__init__(params)
        self.integral = 0.0

    def settling_time(self) -> float:
        """Time for the error of a speed step to fall to 1 % (slow pole -ki/kp)."""
        p = self.params
        return math.log(100.0) * p.kp / p.ki if p.ki > 0 else math.inf

    def step(self, h):
        p = self.params
        error = p.target - self.input_values["speed"]
        unclipped = p.kp * error + p.ki * (self.integral + error * h)
        if abs(unclipped) <= p.torque_max or unclipped * error < 0:
            self.integral += error * h
        torque = p.kp * error + p.ki * self.integral
        self.output_values["torque"] = max(-p.torque_max, min(p.torque_max, torque))
        self.output_values["error"] = error

    def get_state(self):
        return {**super().get_state(), "integral": self.integral}

    def set_state(self, state):
        super().set_state(state)
        self.integral = float(state["integral"])
