"""The mechanisms: the paper's three built in, by registry name, and any symbolic model."""
from pathlib import Path

from ..engine.model import Mechanism, registered
from .beam import Beam
from .fourbar import FourBar
from .tricycle import Tricycle

MECHANISMS = {cls.name: cls for cls in (FourBar, Tricycle, Beam)}


def mechanism_class(spec) -> type:
    """The mechanism class for ``spec``: a built-in name (``fourbar``), a Mechanism
    subclass, a :class:`cvfmu.symbolic.Model` or the path of a model file (``*.py``)."""
    if isinstance(spec, type) and issubclass(spec, Mechanism):
        return spec
    if isinstance(spec, str) and spec in MECHANISMS:
        return MECHANISMS[spec]
    symbolic = f"{__name__.rsplit('.', 1)[0]}.symbolic.model"  # the package, by any name
    if isinstance(spec, Path) or (isinstance(spec, str) and spec.endswith(".py")) \
            or type(spec).__module__ == symbolic:
        from ..symbolic import compile_model  # sympy is needed only here, to derive

        return compile_model(spec)[0]
    return registered(MECHANISMS, "mechanism", spec)
