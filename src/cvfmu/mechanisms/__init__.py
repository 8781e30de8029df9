"""The mechanisms of the paper, one module of physics each, by registry name."""
from ..model import registered
from .beam import Beam
from .fourbar import FourBar
from .tricycle import Tricycle

MECHANISMS = {cls.name: cls for cls in (FourBar, Tricycle, Beam)}


def mechanism_class(name: str):
    """The mechanism class registered under ``name``."""
    return registered(MECHANISMS, "mechanism", name)
