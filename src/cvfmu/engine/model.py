"""The mechanism interface: an unconstrained system plus its constraints.

Every mechanism is written in the paper's terms, in matrix form:

========================  ====================================  ==========
object                    formula                               paper
========================  ====================================  ==========
coordinates, speeds       q (nq,), u (n,)
kinematics                q' = A(q, t) u + b(q, t)              Eq. (10)
unconstrained dynamics    M(q, t) u' = f(q, u, t)               Eqs. (1, 7)
velocity constraints      G(q, t) u = g(q, t)   (m rows)        Eqs. (2, 15)
violation measure         V = G u - g                           Eq. (13)
acceleration constraints  G u' = gamma = g' - G' u              Eq. (12)
holonomic constraints     Phi(q, t) = 0, Phi_q A = G (if any)
========================  ====================================  ==========

A mechanism knows physics only; the methods in :mod:`cvfmu.engine.methods` know
this matrix form only. Mechanisms hold no state: the input values ``w`` (a tuple in the
order of :attr:`Mechanism.inputs`) are passed to every function that reads them.
"""
from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from ..errors import ParameterError
from .rank import RANK_CUTOFF  # the imposition's rank decision, here too
from . import requirements


def parameter(default: float, unit: str, description: str, *, positive: bool = False,
              minimum: float | None = None, maximum: float | None = None,
              integer: bool = False, effect: str | None = None) -> Any:
    """A dataclass field for a physical datum: its SI unit, meaning and allowed range
    (``effect``: an integer parameter that also sizes a physical effect, 0 for off)."""
    return dataclasses.field(default=default, metadata={
        "unit": unit, "description": description, "positive": positive,
        "minimum": minimum, "maximum": maximum, "integer": integer, "effect": effect})


def switch(default: bool, description: str, *, effect: str | None = None) -> Any:
    """A dataclass field for a Boolean option of a mechanism.

    With ``effect``, the option turns a physical effect on or off: a scene names the effects
    it wants, and an effect that is off costs nothing (its terms are never assembled).
    """
    return dataclasses.field(default=default, metadata={"unit": "", "description": description,
                                                        "boolean": True, "effect": effect})


def registered(registry: dict, what: str, name: str):
    """``registry[name]``, or a ParameterError naming ``what``, the name and the choices."""
    try:
        return registry[name]
    except (KeyError, TypeError):
        raise ParameterError(f"`{what}` must be one of {', '.join(registry)}, "
                             f"got {name!r}") from None


def effects(parameters_class: type) -> dict[str, str]:
    """The physical effects of a parameter dataclass: effect name -> field name."""
    return {f.metadata["effect"]: f.name for f in dataclasses.fields(parameters_class)
            if f.metadata.get("effect")}


def validate_parameters(params: Any) -> None:
    """Check every field of a parameter dataclass against its metadata.

    Raises :class:`ParameterError` with one line per bad parameter, each naming the
    parameter, the value and what is allowed.
    """
    problems = [p for field in dataclasses.fields(params)
                if (p := _parameter_problem(field, getattr(params, field.name)))]
    if problems:
        raise ParameterError(problems)


def _parameter_problem(field, value) -> str | None:
    meta = field.metadata
    name, unit = field.name, meta.get("unit", "")
    in_unit = f" [{unit}]" if unit else ""
    if meta.get("boolean"):
        if not isinstance(value, (bool, np.bool_)):
            return f"parameter `{name}` must be a Boolean, got {value!r}"
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        return f"parameter `{name}` must be a number{in_unit}, got {value!r}"
    if meta.get("integer") and math.isfinite(value) and value != int(value):
        return f"parameter `{name}` must be a whole number, got {value!r}"
    declared = dict(unit=unit, positive=bool(meta.get("positive")),
                    minimum=meta.get("minimum"), maximum=meta.get("maximum"))
    if not requirements.accepts(float, float(value), **declared):
        return requirements.refusal("parameter", name,
                                    requirements.requirement(float, **declared), value)
    return None


@dataclasses.dataclass(frozen=True)
class Signal:
    """A named quantity of a mechanism (coordinate, speed, input or output) with its unit.

    A violation measure V_k also carries its paper number k (``number``), which names its
    Baumgarte gains ``alpha<k>`` and ``beta<k>``.
    """

    name: str
    unit: str
    description: str
    start: float = 0.0
    number: int | None = None
    minimum: float | None = None  # an input's range, where it has one (checked on set)
    maximum: float | None = None


def violation_measure(number: int, unit: str, description: str) -> Signal:
    """The violation measure number V_<number> of Eq. (13)."""
    return Signal(f"V{number}", unit, description, number=number)


def gain_names(violation: Signal) -> tuple[str, str]:
    """The Baumgarte gains (alpha, beta) of one violation measure, Eq. (25)."""
    return f"alpha{violation.number}", f"beta{violation.number}"


class Mechanism(abc.ABC):
    """An unconstrained system M u' = f plus velocity constraints G u = g.

    Subclasses set the class attributes and implement the abstract methods;
    shapes below use nq coordinates, n speeds and m constraints.

    Attributes
    ----------
    name : str
        Registry name (``fourbar``, ``tricycle``).
    Parameters : type
        The parameter dataclass (fields made with :func:`parameter`).
    inputs : tuple of Signal
        Inputs a host may change between steps (held constant over a step).
    """

    name: ClassVar[str]
    Parameters: ClassVar[type]
    inputs: ClassVar[tuple[Signal, ...]] = ()
    consistent_start_default: ClassVar[bool] = False

    def __init__(self, params: Any = None):
        params = self.Parameters() if params is None else params
        validate_parameters(params)
        self.params = params

    def input_start(self) -> tuple[float, ...]:
        """The inputs' start values, in the order of :attr:`inputs` (a ``w``)."""
        return tuple(float(s.start) for s in self.inputs)

    # -- layout (class or instance attributes, or properties) ----------------------------------
    #: the generalized coordinates q, in order (nq,)
    coordinates: tuple[Signal, ...] = ()
    #: the generalized speeds u, in order (n,)
    speeds: tuple[Signal, ...] = ()
    #: one violation measure number V_k per constraint row (m,), Eq. (13)
    violations: tuple[Signal, ...] = ()
    #: indices of the dependent speeds u_k (k = p+1..n in the paper), one per constraint
    dependent: tuple[int, ...] = ()
    #: integrals of the motion a mechanism reports (work done, ...), integrated with it
    quadratures: tuple[Signal, ...] = ()

    @property
    def independent(self) -> tuple[int, ...]:
        """Indices of the independent speeds u_r (r = 1..p)."""
        dep = set(self.dependent)
        return tuple(i for i in range(len(self.speeds)) if i not in dep)

    #: mechanism-specific outputs beyond q, u and V (invariants, positions...)
    extra_outputs: tuple[Signal, ...] = ()

    # -- physics --------------------------------------------------------------------------------
    @abc.abstractmethod
    def mass_matrix(self, t: float, q: np.ndarray, w: tuple) -> np.ndarray:
        """M : (n, n), symmetric positive definite, Eq. (7)."""

    @abc.abstractmethod
    def forces(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple) -> np.ndarray:
        """f : (n,), so that M u' = f is Fr + Fr* = 0 of the unconstrained system, Eq. (1)."""

    @abc.abstractmethod
    def qdot(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple) -> np.ndarray:
        """q' = A u + b : (nq,), Eq. (10)."""

    @abc.abstractmethod
    def constraints(self, t: float, q: np.ndarray, w: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(G, g) : ((m, n), (m,)), velocity constraints G u = g, Eq. (2)."""

    @abc.abstractmethod
    def gamma(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple) -> np.ndarray:
        """gamma = g' - G' u : (m,), right side of the acceleration constraints, Eq. (12)."""

    def holonomic(self, t: float, q: np.ndarray,
                  w: tuple) -> tuple[np.ndarray, np.ndarray] | None:
        """(Phi, Phi_q) for holonomic constraints Phi(q, t) = 0, or None if there are none.

        Phi_q is (h, nq); with q' = A u + b its rows in speed space are Phi_q A
        (:meth:`speed_map`), the first h rows of G.
        """
        return None

    def speed_map(self, t: float, q: np.ndarray, w: tuple) -> np.ndarray | None:
        """A of q' = A u + b (nq, n), or None where A = I (q' = u)."""
        return None

    def dynamics(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple):
        """(q', M, f, G, gamma) at one state: what one right-hand side needs.

        Generated mechanisms evaluate these in one call that shares subexpressions.
        """
        G, _ = self.constraints(t, q, w)
        return (self.qdot(t, q, u, w), self.mass_matrix(t, q, w), self.forces(t, q, u, w), G,
                self.gamma(t, q, u, w))

    def outputs(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple,
                wanted: set[str] | None = None) -> dict[str, float]:
        """Values of :attr:`extra_outputs` at (t, q, u): those in ``wanted``, or all (None)."""
        return {}

    def quadrature_rates(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple) -> np.ndarray:
        """Time derivatives of the :attr:`quadratures` (len(quadratures),)."""
        return np.zeros(0)

    def terminal_event(self, t: float, q: np.ndarray, u: np.ndarray,
                       w: tuple) -> float | None:
        """A function whose crossing from positive to zero ends the motion, or None."""
        return None

    def consistent_start(self, q: np.ndarray, u: np.ndarray,
                         w: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Complete the dependent q and u from the independent ones.

        This default completes the speeds only, for velocity constraints (the tricycle's):
        the dependent speeds u_D (:attr:`dependent`) are solved from G_D u_D = g - G_I u_I at
        q. A mechanism with holonomic constraints closes its coordinates first (its own
        override).
        """
        dependent, independent = list(self.dependent), list(self.independent)
        if not dependent:
            return q, u
        G, g = self.constraints(0.0, q, w)
        try:
            u_dependent = np.linalg.solve(G[:, dependent], g - G[:, independent] @ u[independent])
        except np.linalg.LinAlgError:
            raise ParameterError(f"{self.name}: the dependent speeds cannot be completed at the "
                                 f"start: their constraint columns are singular there") from None
        u = np.array(u, dtype=float)
        u[dependent] = u_dependent
        return q, u

    #: input name -> the effect (its switch parameter) without which the input is not read
    #: during the run; an input not named here is always read
    effect_of_input: ClassVar[dict[str, str]] = {}

    def active_inputs(self) -> tuple[Signal, ...]:
        """Inputs a host may change during the run (the others keep their start value)."""
        return tuple(s for s in self.inputs if s.name not in self.effect_of_input
                     or getattr(self.params, self.effect_of_input[s.name]))

    def effects_reading(self, name: str) -> list[str]:
        """The effects that make input ``name`` active (none: it is always read)."""
        return [self.effect_of_input[name]] if name in self.effect_of_input else []

    def check_inputs(self, w: tuple) -> None:
        """Raise :class:`ParameterError` if input values ``w`` are out of range."""
        for name, value in zip(names(self.inputs), w):
            if not math.isfinite(value):
                raise ParameterError(f"input `{name}` must be finite, got {value!r}")

    # -- the paper's measure ----------------------------------------------------------------
    def violation(self, t: float, q: np.ndarray, u: np.ndarray, w: tuple) -> np.ndarray:
        """V_k = u_k - sum_r C_kr u_r - D_k : (m,), Eq. (13).

        Computed from the G form as V = G_D^-1 (G u - g), with G_D the dependent columns:
        identical to Eq. (13) wherever C exists. Where G_D is singular or nearly so (the
        four-bar's toggle positions, a redundant constraint) the minimum-norm least-squares
        value with the imposition's rank cutoff is returned, so V stays finite and small.
        """
        return self.violation_and_residual(t, q, u, w)[0]

    def violation_and_residual(self, t, q, u, w) -> tuple[np.ndarray, np.ndarray]:
        """(V of Eq. 13, G u - g in the constraints' own units): see :meth:`violation`."""
        G, g = self.constraints(t, q, w)
        residual = G @ u - g
        G_D = G[:, self.dependent]
        try:
            V = np.linalg.solve(G_D, residual)
            # a numerically singular G_D (a redundant constraint, a toggle position) solves
            # without complaint but amplifies the rounding of the residual by cond(G_D)
            gain = np.abs(V).max(initial=0.0) * np.abs(G_D).max(initial=0.0)
            if np.all(np.isfinite(V)) and gain * RANK_CUTOFF <= np.abs(residual).max(
                    initial=0.0):
                return V, residual
        except np.linalg.LinAlgError:
            pass
        return np.linalg.lstsq(G_D, residual, rcond=RANK_CUTOFF)[0], residual


def names(signals: tuple[Signal, ...]) -> list[str]:
    return [s.name for s in signals]
