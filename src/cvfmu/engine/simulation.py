"""One simulated mechanism: state, stepping to a target time, outputs, saved states.

:class:`Simulation` is what the FMU slave and :func:`simulate` both drive: it advances the
chosen method with the chosen integrator to a target time, applying the method's hook
after every accepted internal step, and on failure puts everything back as it was.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Callable, Mapping

import numpy as np
from scipy.optimize import brentq

from ..errors import CvfmuError, ParameterError, StepFailure
from .integrators import (INTEGRATOR_OPTIONS, INTEGRATORS, make_solver, real_stability_limit,
                          retarget)
from .methods import METHODS, make_method, method_options
from .model import Mechanism, names
from .options import Option

#: the run's counters (attributes of a Simulation, outputs of every mechanism FMU, fields of
#: the native runtime's cvfmu_counters): name -> (type, description, unit). Iterated, the
#: names
COUNTERS = {
    "n_steps": (int, "accepted integration steps so far", ""),
    "n_rhs": (int, "right-hand-side evaluations so far", ""),
    "max_abs_V": (float, "largest |V_k| after any accepted step so far", ""),
    "max_residual": (float, "largest |G u - g| (the constraints' own units) after any "
                            "accepted step so far", ""),
    "projection_energy": (float, "kinetic energy removed by the re-impositions so far [J]",
                          "J"),
}
DIAGNOSTICS = ("max_abs_V", "max_residual")  # cost a solve per step: kept only if asked


def make_parameters(cls: type, values: Mapping[str, Any] | None):
    """The parameter dataclass ``cls`` with ``values`` applied (validated on use)."""
    values = dict(values or {})
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(f"unknown parameter {unknown[0]!r} for {cls.__name__}; "
                             f"allowed: {', '.join(sorted(known))}")
    return cls(**values)


#: the defaults of the bound on the work of one advance (cvfmu issue 24). Measured over the
#: runs of the tests (fmu, hard, scenario, effects, bicycle, tricycle, beam, benchmarks,
#: fourbar, integrators): at most 236 steps in one advance (the elastic beam's 1 ms step),
#: at most 22 steps per simulated second in advances of 0.5 s or more; the beam as one
#: advance over 0.2 s takes 3699. The four-bar at a torque of 1e12 N.m is refused after
#: 1e4 steps of fmpy's 0.1 s step, some 6 s of CPU in the Python FMU.
MAX_STEPS = 10_000.0
MAX_STEPS_PER_SECOND = 100_000.0
#: no bound is taken past this (both runtimes count steps in doubles, exact far beyond it)
_STEP_BOUND_CAP = 1e15


def step_bound(max_steps: float, max_steps_per_second: float, interval: float) -> float:
    """The most accepted steps one advance over ``interval`` seconds may take: max_steps or
    max_steps_per_second * interval, whichever is more (a whole number; as cvfmu_sim.c)."""
    return float(min(math.floor(max(max_steps, max_steps_per_second * interval)),
                     _STEP_BOUND_CAP))


def work_bound_message(t_target: float, bound: float, max_steps: float,
                       max_steps_per_second: float, interval: float, t: float,
                       h: float) -> str:
    """Why a step is refused at the bound on its work; cvfmu_sim.c prints the same."""
    return (f"step to t = {t_target:.9g} s refused: {bound:.9g} integration steps did not "
            f"reach it (max_steps = {max_steps!r}, max_steps_per_second = "
            f"{max_steps_per_second!r} over {interval:.9g} s); at t = {t:.9g} s with step "
            f"size {h:.9g} s: a stiff or runaway input, or Baumgarte gains past the explicit "
            f"integrator's limit")


#: the options of the simulation itself: which method and which integrator, and the start
SIMULATION_OPTIONS = (
    Option("method", str, "reimpose", "constraint method", choices=tuple(METHODS)),
    Option("integrator", str, "kutta_merson", "integrator", choices=tuple(INTEGRATORS)),
    Option("consistent_start", bool, None, "complete the dependent q and u from the "
                                           "independent ones (default: the mechanism's own "
                                           "choice, as the paper starts it)"),
    Option("max_steps", float, MAX_STEPS, "the most accepted integration steps of one "
           "advance (one doStep), or max_steps_per_second times its interval if that is "
           "more; past it the step is refused", positive=True),
    Option("max_steps_per_second", float, MAX_STEPS_PER_SECOND,
           "the most accepted integration steps per simulated second of one advance (see "
           "max_steps)", "1/s", positive=True),
)


def all_options() -> tuple[Option, ...]:
    """Every option, in the order :class:`Options` takes them: the simulation's, the
    integrators', then each method's."""
    return (SIMULATION_OPTIONS + INTEGRATOR_OPTIONS
            + tuple(option for _, option in method_options().values()))


def reserved_names() -> set[str]:
    """The names a simulation's results and options use, which no signal of a mechanism may
    take: time, the options (a per-constraint one is named per constraint, alpha2...), the
    counters and the end event's outputs."""
    return {"time", *(o.name for o in all_options() if not o.per_constraint), *COUNTERS,
            "stopped", "t_event"}


def _check_options(self):
    problems = []
    for option in all_options():
        if option.per_constraint:
            continue  # checked against the number of constraints, by the method
        try:
            object.__setattr__(self, option.name, option.check(getattr(self, option.name)))
        except ParameterError as exc:
            problems += exc.problems
    if problems:  # every bad option, one line each
        raise ParameterError(problems)


def _options_doc() -> str:
    lines = ["How a mechanism is integrated; checked when made (a ParameterError names the "
             "option).", "", "Made from the options' declarations (:mod:`cvfmu.engine.options`):",
             "", "Parameters", "----------"]
    for option in all_options():
        kind = ("float or one per constraint" if option.per_constraint
                else f"{{{', '.join(repr(c) for c in option.choices)}}}" if option.choices
                else option.kind.__name__)
        unit = f" [{option.unit}]" if option.unit not in ("", "1") else ""
        lines += [f"{option.name} : {kind}", f"    {option.description}{unit}; default "
                                             f"{option.default!r}."]
    return "\n".join(lines)


Options = dataclasses.make_dataclass(
    "Options", [(o.name, object, dataclasses.field(default=o.default)) for o in all_options()],
    frozen=True, namespace={"__post_init__": _check_options, "__doc__": _options_doc(),
                            "__module__": __name__})


class Simulation:
    """A mechanism integrated with one method and one integrator.

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism instance; :class:`cvfmu.Simulation` also takes what
        :func:`cvfmu.mechanisms.mechanism_class` takes (a built-in name, a mechanism class, a
        symbolic model or a model file), made with its default parameters.
    options : Options, optional
        How to integrate it; or give its fields as keywords (``method="none"``...).
    start : mapping of coordinate/speed name to value, optional
        Start values by coordinate or speed name (``q1``) or by the FMU's start-value name
        (``q1_0``); unnamed ones take the mechanism's defaults (the paper's).
    inputs : mapping of input name to value, optional
        The inputs' values at the start (the others take their start values); the
        consistent start completes the state with these.
    outputs : iterable of output names, optional
        Compute only these outputs (``time`` always); the per-step diagnostics
        ``max_abs_V`` and ``max_residual`` are tracked only if named. An input named here is
        recorded as the value held over the step that ends at the row's time. None: all
        outputs (no inputs).
        Names this configuration does not have raise, unless ``strict_outputs`` is False.
    """

    def __init__(self, mechanism, options: Options | None = None, *,
                 start: Mapping[str, float] | None = None, t0: float = 0.0, outputs=None,
                 strict_outputs: bool = True, inputs: Mapping[str, float] | None = None,
                 **option_values):
        known = [f.name for f in dataclasses.fields(Options)]
        unknown = sorted(set(option_values) - set(known))
        if unknown:
            raise ParameterError(f"unknown option {unknown[0]!r} of Simulation; options are "
                                 f"{', '.join(known)}")
        if options is None:
            options = Options(**option_values)
        elif option_values:
            options = dataclasses.replace(options, **option_values)
        if not isinstance(mechanism, Mechanism):
            raise ParameterError(f"the engine's Simulation takes a Mechanism, got "
                                 f"{mechanism!r}; cvfmu.Simulation also takes its name")
        self.options = options
        self.mech = mechanism
        self.inputs = {s.name: float(s.start) for s in mechanism.inputs}  # held over a step
        for name, value in (inputs or {}).items():
            self.set_input(name, value)
        self.w = tuple(self.inputs.values())
        self.integrator = options.integrator
        self.rtol, self.atol = options.rtol, options.atol
        self.method = make_method(options.method, mechanism, **{
            name: getattr(options, name) for name in method_options()})
        q, u = self._start_values(start, options.consistent_start)
        self.t = float(t0)
        self.y = self.method.initial_state(q, u)
        self.h = 0.0  # the integrator's next step (LSODA's: its last); 0 lets it choose
        self.n_steps = 0
        self.n_rhs = 0
        self.max_abs_V = 0.0  # largest |V_k| after any accepted step (not the start's)
        self.max_residual = 0.0  # largest |G u - g| after any accepted step
        self.projection_energy = 0.0  # kinetic energy removed by all impositions [J]
        self.cpu_time = 0.0
        self.solver = None
        self._inputs_changed = False
        self.has_event = mechanism.terminal_event(t0, q, u, self.w) is not None
        self.stopped = False
        self.t_event = math.nan
        every = (["time"] + names(mechanism.coordinates) + names(mechanism.speeds)
                 + names(mechanism.violations) + names(mechanism.extra_outputs)
                 + names(mechanism.quadratures) + list(COUNTERS)
                 + (["stopped", "t_event"] if self.has_event else []))
        if outputs is None:
            self.wanted = None
            self.output_names = every
        else:
            every += list(self.inputs)  # an input only where named: the value held over the step
            self.wanted = set(outputs) | {"time"}
            unknown = sorted(self.wanted - set(every))
            if unknown and strict_outputs:
                raise ParameterError(f"unknown output {unknown[0]!r} for {mechanism.name}; "
                                     f"outputs are {', '.join(every)}")
            self.output_names = [n for n in every if n in self.wanted]
        self.track_violation = self.wanted is None or bool(self.wanted & set(DIAGNOSTICS))
        self.step_limit, self.stiffness_note = self.method.step_limit(
            self.integrator, real_stability_limit(self.integrator))

    def _start_values(self, start, consistent_start):
        mech = self.mech
        q = np.array([s.start for s in mech.coordinates], dtype=float)
        u = np.array([s.start for s in mech.speeds], dtype=float)
        index = {s.name: (q, i) for i, s in enumerate(mech.coordinates)}
        index.update({s.name: (u, i) for i, s in enumerate(mech.speeds)})
        names = list(index)
        # the FMU's names of the same start values (q1_0 for q1) are taken as well
        index.update({f"{name}_0": where for name, where in list(index.items())})
        given = {}  # where each quantity was set: by which of its two names
        for key, value in (start or {}).items():
            if key not in index:
                raise ParameterError(f"unknown start value {key!r} for {mech.name}; "
                                     f"allowed: {', '.join(names)} (each also as "
                                     f"<name>_0, the FMU's name)")
            plain = key if key in names else key[:-2]
            if plain in given:
                raise ParameterError(f"start value of {plain} given twice ({given[plain]!r} "
                                     f"and {key!r}); give one of them")
            given[plain] = key
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
                    or not math.isfinite(value):
                raise ParameterError(f"start value `{key}` must be a finite number, "
                                     f"got {value!r}")
            arr, i = index[key]
            arr[i] = value
        if consistent_start is None:
            consistent_start = mech.consistent_start_default
        self.consistent = bool(consistent_start)  # again if inputs change before the first step
        if consistent_start:
            q, u = mech.consistent_start(q, u, self.w)
        return q, u

    # -- inputs ------------------------------------------------------------------------------
    def set_input(self, name: str, value: float) -> None:
        if name not in self.inputs:
            raise ParameterError(f"unknown input {name!r} for {self.mech.name}; "
                                 f"allowed: {', '.join(self.inputs)}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"input `{name}` must be finite, got {value!r}")
        if value != self.inputs[name]:
            self.inputs[name] = value
            self.w = tuple(self.inputs.values())
            self._inputs_changed = True

    # -- stepping ----------------------------------------------------------------------------
    def _rhs(self, t, y):
        self.n_rhs += 1
        return self.method.rhs(t, y, self.w)

    def _post_step(self, t, y):
        w = self.w
        y_new = y if self.method.post_step is None else self.method.post_step(t, y, w)
        self.projection_energy += self.method.energy_change
        if self.track_violation:
            q, u = self.method.split(t, y_new, w)
            V, residual = self.mech.violation_and_residual(t, q, u, w)
            self.max_abs_V = max(self.max_abs_V, float(np.max(np.abs(V), initial=0.0)))
            self.max_residual = max(self.max_residual,
                                    float(np.max(np.abs(residual), initial=0.0)))
        return None if y_new is y else y_new

    def advance_to(self, t_target: float,
                   on_step: Callable[["Simulation"], None] | None = None) -> None:
        """Integrate from the current time to ``t_target`` exactly.

        ``on_step(self)`` is called after every accepted internal step. On any failure
        the state (time, q, u, step size, counters) is restored and :class:`StepFailure`
        is raised with the reason.
        """
        if self.stopped:
            return
        if not t_target > self.t:
            if t_target == self.t:
                return
            raise ParameterError(f"target time {t_target!r} lies before the current time "
                                 f"{self.t!r}")
        saved = self.get_state()
        inputs_changed = self._inputs_changed  # kept through a failure: the retry needs it
        started = time.process_time()
        try:
            self.mech.check_inputs(self.w)
            if self._inputs_changed:
                if self.n_steps == 0:
                    self._complete_start()  # inputs set before the first step: the start's
                else:
                    self._impose_now()
            solver = self._solver_towards(t_target)
            options, interval = self.options, t_target - saved["t"]
            bound, taken = step_bound(options.max_steps, options.max_steps_per_second,
                                      interval), 0
            while solver.status == "running":
                if taken >= bound:  # the work of one advance is bounded (issue 24)
                    raise StepFailure(work_bound_message(
                        t_target, bound, options.max_steps, options.max_steps_per_second,
                        interval, float(solver.t), float(solver.step_size or 0.0)))
                taken += 1
                t_prev, y_prev = solver.t, solver.y.copy()
                self._step(solver)
                if self.has_event and self._event_value(solver.t, solver.y) <= 0.0:
                    self._land_on_event(solver, t_prev, y_prev)
                    solver = self.solver
                    if on_step is not None:
                        on_step(self)
                    break
                self.t, self.y = solver.t, solver.y
                if on_step is not None:
                    on_step(self)
            self.t, self.y, self.h = float(solver.t), solver.y.copy(), solver.step_size
        except Exception as exc:  # noqa: BLE001 - generated code may raise anything (math)
            self.set_state(saved)
            self._inputs_changed = inputs_changed
            if isinstance(exc, StepFailure):
                raise
            what = str(exc) if isinstance(exc, CvfmuError) else f"{type(exc).__name__}: {exc}"
            raise StepFailure(f"step to t = {t_target:.9g} s failed: {what}") from exc
        finally:
            self.cpu_time += time.process_time() - started

    def _step(self, solver) -> None:
        message = solver.step()
        if solver.status == "failed":
            raise StepFailure(f"{self.integrator} failed at t = {solver.t:.9g} s: {message}")
        if not np.all(np.isfinite(solver.y)):
            raise StepFailure(f"non-finite state at t = {solver.t:.9g} s")
        self.n_steps += 1

    def _event_value(self, t, y) -> float:
        q, u = self.method.split(t, y, self.w)
        return float(self.mech.terminal_event(t, q, u, self.w))

    def _land_on_event(self, solver, t_prev, y_prev) -> None:
        """Locate the terminal event in the last step and integrate exactly to it."""
        dense = solver.dense_output()
        t_event = brentq(lambda t: self._event_value(t, dense(t)), t_prev, solver.t,
                         xtol=1e-13, rtol=4 * np.finfo(float).eps)
        self.solver = make_solver(self.integrator, self._rhs, t_prev, y_prev, t_event,
                                  rtol=self.rtol, atol=self.atol, first_step=t_event - t_prev,
                                  post_step=self._post_step)
        while self.solver.status == "running":
            self._step(self.solver)
        self.t, self.y = float(self.solver.t), self.solver.y
        self.stopped, self.t_event = True, self.t

    def _complete_start(self) -> None:
        """The consistent start again, with the inputs a host set after initialization and
        before the first step (the start belongs to them); as given without it."""
        if not self.consistent:
            return
        q, u = self.method.split(self.t, self.y, self.w)
        q, u = self.mech.consistent_start(q, u, self.w)
        self.y = self.method.initial_state(q, u)
        if self.solver is not None:
            self.solver.y = self.y  # _solver_towards re-evaluates f(t, y) there

    def _impose_now(self) -> None:
        """The method's post-step correction at the current time, after an input changed.

        An input the constraints depend on (the tricycle's steering q4) moves the constraint
        manifold at this instant; imposing here, as after a step, keeps the motion from
        depending on where the integrator's first step ends. For an input that moves no
        constraint the state is already on the manifold and this changes nothing. Inputs set
        before the first step belong to the start instead (:meth:`_complete_start`).
        """
        if self.method.post_step is None:
            return
        self.y = self.method.post_step(self.t, self.y, self.w)
        self.projection_energy += self.method.energy_change
        if self.solver is not None:
            self.solver.y = self.y  # _solver_towards re-evaluates f(t, y) there

    def _solver_towards(self, t_target):
        if self.solver is None:
            self.solver = make_solver(self.integrator, self._rhs, self.t, self.y, t_target,
                                      rtol=self.rtol, atol=self.atol, first_step=self.h or None,
                                      post_step=self._post_step)
        else:
            retarget(self.solver, t_target)
            if self._inputs_changed:
                self.solver._move_state(self.solver.y)  # cached f(t, y) used the old inputs
        self._inputs_changed = False
        return self.solver

    # -- outputs -------------------------------------------------------------------------------
    def outputs(self) -> dict[str, float]:
        """The outputs at the current time, by name (see :attr:`output_names`); only the
        wanted ones are computed."""
        mech, wanted = self.mech, self.wanted
        want = (lambda signals: True) if wanted is None else (
            lambda signals: any(s.name in wanted for s in signals))
        w = self.w
        q, u = self.method.split(self.t, self.y, w)
        values = {"time": self.t}
        values.update(zip(names(mech.coordinates), q.tolist()))
        values.update(zip(names(mech.speeds), u.tolist()))
        if want(mech.violations):
            values.update(zip(names(mech.violations),
                              mech.violation(self.t, q, u, w).tolist()))
        if want(mech.extra_outputs):
            values.update(mech.outputs(self.t, q, u, w, wanted))
        values.update(zip(names(mech.quadratures), self.method.quadratures(self.y).tolist()))
        values.update(self._counters())
        if self.has_event:
            values.update(stopped=float(self.stopped), t_event=self.t_event)
        if wanted is None:
            return values
        values.update(self.inputs)
        return {k: v for k, v in values.items() if k in wanted}

    @property
    def notes(self) -> list[str]:
        """Warnings the run has given so far (a rank loss without position projection...)."""
        return self.method.notes

    def _counters(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in COUNTERS}

    # -- saved states --------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """The whole numeric state as plain numbers (JSON-serializable, no pickle)."""
        return {"t": self.t, "y": [float(v) for v in self.y], "h": self.h, **self._counters(),
                "inputs": dict(self.inputs), "stopped": self.stopped,
                "t_event": None if math.isnan(self.t_event) else self.t_event}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state from :meth:`get_state`; the integrator restarts from it.

        Runge-Kutta integrators continue exactly as they would have (their state is t, y
        and the step size); BDF, Radau and LSODA restart their history at order one.
        """
        y = np.array(state["y"], dtype=float)
        if y.shape != self.y.shape:
            raise ParameterError(f"saved state has {y.size} states, expected {self.y.size}")
        self.t, self.y, self.h = float(state["t"]), y, float(state["h"])
        for name in COUNTERS:
            setattr(self, name, type(getattr(self, name))(state[name]))
        self.inputs.update(state["inputs"])
        self.w = tuple(self.inputs.values())
        self.stopped = bool(state["stopped"])
        self.t_event = math.nan if state["t_event"] is None else float(state["t_event"])
        self.solver = None
        self._inputs_changed = False
