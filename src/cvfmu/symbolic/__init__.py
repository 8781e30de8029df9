"""Symbolic models: any mechanism described with sympy becomes a cvfmu mechanism and FMU.

Describe the mechanism with ``sympy.physics.mechanics`` (a ``System``) or with explicit
expressions, declare its parameters, inputs, outputs and effects, and hand the
:class:`Model` to :func:`cvfmu.simulate` or ``cvfmu build path/to/model.py``. The
equations are derived once (:mod:`.model`) and cached by content (:mod:`.cache`), printed
from that one derivation as numpy code (:mod:`.codegen`) or C (:mod:`cvfmu.native.ccode`),
and run as generated code (:mod:`cvfmu.symbolic.generated`): an FMU never needs sympy.
"""
from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .declarations import Effect, Input, Output, Parameter
from .model import Model, ModelError

__all__ = ["Model", "ModelError", "Parameter", "Input", "Output", "Effect", "compile_model",
           "load_model_file"]

_counter = itertools.count()


def load_model_file(path) -> Model:
    """The ``model`` a Python file defines (the file may live anywhere on disk)."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model file {path} does not exist")
    spec = importlib.util.spec_from_file_location(f"_cvfmu_model_{next(_counter)}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None
    except SyntaxError as exc:
        raise ModelError(f"{path}:{exc.lineno}: SyntaxError: {exc.msg}") from None
    except Exception as exc:  # noqa: BLE001 - the model file's own mistake, said in its terms
        raise ModelError(f"{path}:{_line_in(exc, path)}: {type(exc).__name__}: {exc}") from None
    model = getattr(module, "model", None)
    if not isinstance(model, Model):
        raise ModelError(f"{path}: a model file must define `model = cvfmu.symbolic.Model...`"
                         f", found {type(model).__name__ if model is not None else 'none'}")
    return model


def _line_in(exc: BaseException, path: Path) -> int | str:
    """The line of the model file where ``exc`` was raised or passed through last (the
    file's own frame, not sympy's or cvfmu's)."""
    import traceback

    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if Path(f.filename).resolve() == path.resolve()]
    return frames[-1].lineno if frames else "?"


def compile_model(model) -> tuple[type, Path]:
    """(the mechanism class, its generated module's path) of a Model or a model file.

    The start is checked here, before anything is built: the mass matrix must be positive
    definite there and ``consistent_start`` must close.
    """
    from .generated import load_generated
    from .cache import generated_path

    if not isinstance(model, Model):
        model = load_model_file(model)
    path, _ = generated_path(model)
    cls = load_generated(path)
    check_start(cls)
    return cls, path


def check_start(cls) -> None:
    """Raise ModelError where the default start cannot be used."""
    try:
        mech = cls()
        q = np.array([s.start for s in mech.coordinates], dtype=float)
        u = np.array([s.start for s in mech.speeds], dtype=float)
        w = mech.input_start()
        if cls.consistent_start_default:
            q, u = mech.consistent_start(q, u, w)
        mech.check_start(q, w)
    except ModelError:
        raise
    except ParameterError as exc:
        raise ModelError(f"model {cls.name!r}: {exc}") from None
