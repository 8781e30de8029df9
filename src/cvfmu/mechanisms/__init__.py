"""The mechanisms of the paper, one module of physics each, by registry name."""
from ..errors import ParameterError
from .beam import Beam
from .fourbar import FourBar
from .tricycle import Tricycle

MECHANISMS = {cls.name: cls for cls in (FourBar, Tricycle, Beam)}


def mechanism_class(name: str):
    """The mechanism class registered under ``name``."""
    try:
        return MECHANISMS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"`mechanism` must be one of {', '.join(MECHANISMS)}, "
                             f"got {name!r}") from None
