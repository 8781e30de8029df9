"""What a symbolic model declares besides its equations: parameters, inputs, outputs, effects.

Each declaration is plain data around a sympy symbol or expression; :mod:`.model` checks
them against the equations, and the generated module carries them as numbers and strings.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import sympy as sm


@dataclasses.dataclass(frozen=True)
class Parameter:
    """A constant of the model: its symbol, default, SI unit, meaning and allowed range.

    ``positive`` asks for a value > 0; ``minimum``/``maximum`` bound it inclusively.
    """

    symbol: sm.Symbol
    default: float
    unit: str = ""
    description: str = ""
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None

    @property
    def name(self) -> str:
        return str(self.symbol)


@dataclasses.dataclass(frozen=True)
class Input:
    """A specified quantity a host sets between steps (held constant over a step).

    ``symbol`` is a dynamicsymbol (a function of time) or a plain symbol; ``minimum`` and
    ``maximum`` bound the values a step accepts.
    """

    symbol: Any
    unit: str = ""
    description: str = ""
    start: float = 0.0
    minimum: float | None = None
    maximum: float | None = None

    @property
    def name(self) -> str:
        return _name(self.symbol)


@dataclasses.dataclass(frozen=True)
class Output:
    """A named output: an expression in t, q, u, parameters, inputs and effect switches."""

    name: str
    expression: Any
    unit: str = ""
    description: str = ""


@dataclasses.dataclass(frozen=True)
class Effect:
    """A named group of loads a scene switches on by name; off, it is not evaluated at all.

    Give ``loads`` (sympy.physics.mechanics Force/Torque objects or (point, vector) and
    (frame, vector) tuples) for a model made from a System, or ``forcing`` (generalized
    forces, one per speed, added to f) for a model made from explicit equations.
    :attr:`on` is a symbol that reads 1 where the effect is on and 0 where it is off, for
    use in outputs (the potential energy of gravity, say).
    """

    name: str
    description: str = ""
    loads: Sequence[Any] = ()
    forcing: Any = None
    default: bool = False

    @property
    def on(self) -> sm.Symbol:
        return sm.Symbol(f"{self.name}_on")


def _name(symbol) -> str:
    """The name of a symbol or of a dynamicsymbol's function (``theta`` for theta(t))."""
    if isinstance(symbol, sm.Symbol):
        return symbol.name
    if isinstance(symbol, sm.Function) or isinstance(getattr(symbol, "func", None),
                                                        sm.core.function.UndefinedFunction):
        return symbol.func.__name__
    return str(symbol)
