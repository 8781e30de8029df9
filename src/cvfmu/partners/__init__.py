"""Partner units a co-simulation chain needs around a mechanism: controllers and drivers.

A partner is a discrete-time block: parameters, inputs and outputs as :class:`Signal`s, and
``step(h)`` that reads the inputs held over a communication step of length h and sets the
outputs at its end. Outputs never depend on the inputs of the same instant (no direct
feedthrough), so any master's ordering (Jacobi or Gauss-Seidel) sees the same values.
"""
from ..engine.model import registered
from .path_driver import PathDriver
from .speed_controller import SpeedController

PARTNERS = {cls.name: cls for cls in (SpeedController, PathDriver)}


def partner_class(name: str):
    """The partner class registered under ``name``."""
    return registered(PARTNERS, "partner", name)
