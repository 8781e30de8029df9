"""What a cvfmu FMU does, independent of the FMI version and of the library that exports it.

:class:`MechanismCore` serves any mechanism, :class:`PartnerCore` any partner block (a
controller or a driver). Each holds its FMU's interface table (:mod:`.interface`: a list of
:class:`~.interface.Variable`), and an FMI binding (:mod:`cvfmu.fmi.fmi2` for FMI 2.0,
:mod:`cvfmu.fmi.fmi3` for FMI 3.0) registers that table with its exporter and hands the FMI
calls on to the core; values live in ``core.values`` by variable name.

Variables of a mechanism (FMI names are part of the interface):

* parameters: every field of the mechanism's parameter dataclass (with its unit),
  ``method``, ``project_positions``, ``integrator``, ``rtol``, ``atol``, ``outputs``, the
  Baumgarte gains ``alpha<k>``/``beta<k>`` per constraint V_k, start values
  ``<q>_0``/``<u>_0`` and ``consistent_start``;
* inputs: the mechanism's inputs (held constant over each communication step);
* outputs: q, u, V, the mechanism's extra outputs, ``n_steps``, ``n_rhs``, ``max_abs_V``...

No call raises a Python exception: the exporters turn any exception into a fatal status
(and pythonfmu 0.7.0 then frees the instance's Python objects twice, which can crash the
host). Bad input is logged with status Error where it arrives and refused, and the next
``do_step`` returns Discard naming it; the state stays as it was. A set call of the host is
checked whole before any of its values is kept (:meth:`UnitCore.one_call`): one refused value
and the call changes nothing. A doStep from a time or with a step size that is not a finite
number is an Error that takes no step and is not a refused one (the exporters cannot return
Error from a step: it returns OK, with the state as it was).
"""
from __future__ import annotations

import contextlib
import dataclasses
import math

from ..engine.simulation import Options, Simulation, make_parameters
from ..errors import CvfmuError, ParameterError
from ..mechanisms import mechanism_class
from ..partners import partner_class
from . import interface as interfaces
from .interface import OUTPUT, PARAMETER, Variable

COUNTS = ("n_steps", "n_rhs")


def _check_values(saved: dict, values: dict) -> None:
    """Refuse (ValueError) saved values that are not this FMU's, before anything is set."""
    if not isinstance(saved, dict):
        raise ValueError(f"the saved values are a {type(saved).__name__}, not a table")
    unknown = sorted(set(saved) - set(values))
    if unknown:
        raise ValueError(f"the saved values name variables this FMU does not have: "
                         f"{', '.join(map(str, unknown[:5]))}")


class UnitCore:
    """What every cvfmu FMU does with its variables: values by name, refusal of bad input,
    refused steps counted, messages through ``log(level, message)`` (level "error" or
    "warning"), which the binding maps onto its exporter's statuses."""

    def __init__(self, model_name: str, table: interfaces.Interface, log):
        self.model_name = model_name
        self.table = table
        self.interface: tuple[Variable, ...] = table.variables
        self.description = table.description
        self.effects, self.violations = table.effects, table.violations
        self.values: dict[str, object] = {v.name: v.default for v in self.interface}
        self.units = table.units()
        self.log = log
        self.init_error: str | None = None  # invalid parameters: every step is refused
        self.input_errors: dict[str, str] = {}  # refused input values, by input
        self.refused_parameters: dict[str, str] = {}  # refused parameter values, by name
        self.initialized = False  # exitInitializationMode has been called
        self._pending: list | None = None  # the values of the set call under way

    def setter(self, variable: Variable):
        """The function that sets ``variable`` (None for an output). A value its declaration
        refuses (:attr:`Variable.requirement`) is logged as an Error with the text every
        cvfmu FMU uses, and kept out: a refused parameter refuses every step, a refused input
        the steps until it is set again to a good value. Inside :meth:`one_call` the value
        waits for the rest of the call."""
        if variable.causality == OUTPUT:
            return None
        return lambda value, v=variable: self._set(v, value)

    @contextlib.contextmanager
    def one_call(self):
        """One set call of the host (the binding wraps the exporter's setReal... in it): the
        setters only collect their values, and at the end every value is checked before any
        is kept, so a call with one refused value changes nothing (each refusal logged as
        it would be alone). A call the exporter breaks off (an exception) keeps nothing."""
        self._pending = []
        try:
            yield
            pending = self._pending
        finally:
            self._pending = None
        refusals = [(v, value, self._refusal_of(v, value)) for v, value in pending]
        refused = [r for r in refusals if r[2] is not None]
        for variable, value, refusal in refused or refusals:
            self._note(variable, value, refusal)

    def _set(self, variable: Variable, value):
        if self._pending is not None:
            self._pending.append((variable, value))
        else:
            self._note(variable, value, self._refusal_of(variable, value))

    def _refusal_of(self, variable: Variable, value) -> str | None:
        """Why ``value`` of ``variable`` is refused now, or None. Parameters are fixed
        (FMI 2.0): after initialization a new value is refused, not half-applied. The
        exporters cannot return fmi2Error from a setter without crashing the host, so a
        refusal is an Error in the log and the value stays as it was."""
        name = variable.name
        if variable.causality == PARAMETER and self.initialized:
            if value != self.values[name]:
                return (f"{self.model_name}: parameter `{name}` is fixed: set it before "
                        f"initialization ends; {value!r} refused, it stays "
                        f"{self.values[name]!r}")
            return None
        return variable.refusal(value)

    def _note(self, variable: Variable, value, refusal: str | None):
        """Keep ``value`` of ``variable`` where ``refusal`` is None (and it is not a fixed
        parameter), else log the refusal; a refused value (of a parameter before the run, or
        of an input) is noted by name until a good value comes and refuses the steps."""
        fixed = variable.causality == PARAMETER and self.initialized
        refusals = self.refused_parameters if variable.causality == PARAMETER \
            else self.input_errors
        if refusal is not None:
            self.log("error", refusal)
            if not fixed:
                refusals[variable.name] = refusal
            return
        if not fixed:
            refusals.pop(variable.name, None)
            self.values[variable.name] = value

    def _parameters(self, parameters_class):
        """The parameter dataclass filled from the FMU's parameter values."""
        return make_parameters(parameters_class, {f.name: self.values[f.name]
                                                  for f in dataclasses.fields(parameters_class)})

    def _refuse_all_steps(self, exc, logged=False):
        """Log each problem of ``exc`` on a line of its own (unless ``logged`` already);
        every step is then refused."""
        problems = getattr(exc, "problems", [str(exc)])
        self.init_error = f"{self.model_name}: {'; '.join(problems)}"
        for problem in problems if not logged else ():
            self.log("error", f"{self.model_name}: {problem}")
        self.log("error", f"{self.model_name}: every step will be refused")

    def _refused_when_set(self) -> bool:
        """Every step refused, if a parameter's value was refused when it was set (the value
        of the message was logged then)."""
        if self.refused_parameters:
            self._refuse_all_steps(ParameterError(list(self.refused_parameters.values())),
                                   logged=True)
        return bool(self.refused_parameters)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """:meth:`step_unit`, counting refusals in the output ``n_refused``. A time or a step
        size that is not a finite number is refused as an argument (an Error): no step is
        taken and none is counted refused."""
        for argument, value in (("current communication point", current_time),
                                ("communication step size", step_size)):
            if not math.isfinite(value):
                self.log("error", f"{self.model_name}: doStep: the {argument} must be finite, "
                                  f"got {value!r}; no step taken, the state is as it was")
                return True
        if not self.initialized:
            self.log("error", f"{self.model_name}: doStep at t = {current_time:.9g} s before "
                              f"initialization (call exitInitializationMode first); refused")
            self.values["n_refused"] += 1
            return False
        try:
            ok = self.step_unit(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - the exporters turn it into a host crash
            self.log("error", f"{self.model_name}: step at t = {current_time:.9g} s failed "
                              f"unexpectedly ({type(exc).__name__}: {exc}); refused")
            ok = False
        if not ok:
            self.values["n_refused"] += 1
        return ok

    def _refusal(self, current_time) -> bool:
        refusal = self.init_error or next(iter(self.input_errors.values()), None)
        if refusal is not None:
            self.log("error", f"step at t = {current_time:.9g} s refused: {refusal}")
            return True
        return False


class MechanismCore(UnitCore):
    """A mechanism integrated with one constraint method; one instance per FMU instance."""

    def __init__(self, spec, model_name: str, log):
        cls = mechanism_class(spec)
        self.mech_class = cls
        super().__init__(model_name, interfaces.of_mechanism(cls), log)
        self.output_names = [v.name for v in self.interface if v.causality == OUTPUT]
        self.sim: Simulation | None = None
        self.notes_told = 0  # the simulation's notes logged so far
        self.unused_inputs_told: set[str] = set()  # inputs set in vain, each said once

    def current_time(self) -> float:
        return 0.0 if self.sim is None else float(self.sim.t)

    def start_values(self, mech) -> dict[str, float]:
        return {s.name: self.values[f"{s.name}_0"] for s in mech.coordinates + mech.speeds
                if f"{s.name}_0" in self.values}

    # -- life cycle ----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        self.initialized = True
        if self._refused_when_set():
            return
        try:
            self.sim = self._make_simulation()
            self._apply_inputs(self.sim.mech.inputs)
            self._publish()
            if self.sim.stiffness_note:
                self.log("warning", f"{self.model_name}: {self.sim.stiffness_note}")
        except CvfmuError as exc:
            self._refuse_all_steps(exc)
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            self._refuse_all_steps(f"initialization failed unexpectedly "
                                   f"({type(exc).__name__}: {exc})")

    def _make_simulation(self) -> Simulation:
        """The simulation the parameters ask for; a ParameterError lists every bad one (the
        mechanism's parameters and the options alike) before the start is tried."""
        values = self.values
        problems = []
        try:
            mech = self.mech_class(self._parameters(self.mech_class.Parameters))
        except ParameterError as exc:
            mech, problems = None, exc.problems
        try:
            options = Options(**self._option_values())
        except ParameterError as exc:
            problems = problems + exc.problems
        if problems:
            raise ParameterError(problems)
        wanted = [n for n in str(values["outputs"]).replace(",", " ").split()]
        return Simulation(mech, options, outputs=(wanted + list(COUNTS)) if wanted else None,
                          strict_outputs=False, start=self.start_values(mech),
                          inputs={s.name: self.values[s.name] for s in mech.inputs})

    def _option_values(self) -> dict:
        """The engine's options from the FMU's variables: one per option, a list of the
        per-constraint ones (alpha<k> for every V_k)."""
        values = {}
        for v in self.interface:
            what = v.meaning[0]
            if what == "option" and v.name != "outputs":
                values[v.name] = bool(self.values[v.name]) if v.kind is bool \
                    else self.values[v.name]
            elif what == "gain":
                values.setdefault(v.meaning[1], []).append(self.values[v.name])
        return values

    def _apply_inputs(self, signals):
        """Hand input values to the simulation; at start all, later the active ones only."""
        for s in signals:
            self.sim.set_input(s.name, self.values[s.name])

    def _tell_unused_inputs(self, t: float, active) -> None:
        """An input these parameters leave unread (the tricycle's q4 without steer_input,
        ``active``: those they read) keeps its start value; a host that changes it is told
        so once, by a Warning."""
        active = {s.name for s in active}
        for signal in self.sim.mech.inputs:
            name = signal.name
            if name in active or name in self.unused_inputs_told:
                continue
            if self.values[name] != self.sim.inputs[name]:
                self.unused_inputs_told.add(name)
                self.log("warning", f"{self.model_name}: input `{name}` = {self.values[name]!r} "
                                    f"{signal.unit} at t = {t:.9g} s is not used: with these "
                                    f"parameters it keeps its start value "
                                    f"{self.sim.inputs[name]!r} {signal.unit} (the effect "
                                    f"that reads it is off: "
                                    f"{' or '.join(self.sim.mech.effects_reading(name))})")

    def _publish(self):
        """Copy the simulation's outputs to the FMU's; outputs this configuration does not
        have (modes beyond n_modes, say) keep their value 0."""
        outputs = self.sim.outputs()
        for name in self.output_names:
            if name not in outputs:
                continue
            value = outputs[name]
            if name in COUNTS:
                self.values[name] = int(value)
            elif name == "stopped":
                self.values[name] = bool(value)
            elif name == "t_event":
                self.values[name] = 0.0 if math.isnan(value) else float(value)
            else:
                self.values[name] = float(value)

    def step_unit(self, current_time: float, step_size: float) -> bool:
        """One communication step; False (logged) where the step is refused or fails."""
        sim = self.sim
        if self._refusal(current_time):
            return False
        if sim.stopped:
            self.log("warning", f"{self.model_name}: the motion ended at t = {sim.t_event:.9g} s "
                             f"(stopped = true); no further steps")
            return False
        if not math.isclose(current_time, sim.t, rel_tol=1e-12, abs_tol=1e-12):
            self.log("error", f"do_step from t = {current_time:.9g} s, but the FMU is at "
                           f"t = {sim.t:.9g} s")
            return False
        active = sim.mech.active_inputs()
        self._tell_unused_inputs(current_time, active)
        try:
            self._apply_inputs(active)
            sim.advance_to(current_time + step_size)
        except CvfmuError as exc:
            self.log("warning", f"{self.model_name} step [{current_time:.9g}, "
                             f"{current_time + step_size:.9g}] failed; state kept at "
                             f"t = {sim.t:.9g} s: {exc}")
            return False
        self._publish()
        for note in sim.notes[self.notes_told:]:
            self.log("warning", f"{self.model_name}: {note}")
        self.notes_told = len(sim.notes)
        return True

    # -- saved states: plain numbers, serialized by the binding (cvfmu.fmi.fmi2: JSON with a
    # -- format version, the FMU's identity, the size and CRC-32 checksums) -----------------
    def get_state(self):
        return {"values": dict(self.values),
                "simulation": None if self.sim is None else self.sim.get_state()}

    def set_state(self, state):
        """Restore ``state`` (of :meth:`get_state`), or change nothing and log why not."""
        try:
            simulation = state["simulation"]
            _check_values(state["values"], self.values)
            if simulation is not None:
                sim = self.sim if self.sim is not None else self._make_simulation()
                sim.set_state(simulation)
                self.sim = sim
            self.values.update(state["values"])
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            self.log("error", f"{self.model_name}: saved state not restored ({exc!r}); the "
                              f"state is what it was")


class PartnerCore(UnitCore):
    """A partner block (controller, driver) of :mod:`cvfmu.partners`."""

    def __init__(self, name: str, model_name: str, log):
        cls = partner_class(name)
        self.partner_class = cls
        self.block = None
        self.t_reached = 0.0  # the end of the last step taken
        super().__init__(model_name, interfaces.of_partner(cls), log)

    def exit_initialization_mode(self):
        self.initialized = True
        if self._refused_when_set():
            return
        try:
            self.block = self.partner_class(self._parameters(self.partner_class.Parameters))
        except CvfmuError as exc:
            self._refuse_all_steps(exc)
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            self._refuse_all_steps(f"initialization failed unexpectedly "
                                   f"({type(exc).__name__}: {exc})")

    def step_unit(self, current_time: float, step_size: float) -> bool:
        if self._refusal(current_time):
            return False
        block = self.block
        for s in block.inputs:
            block.input_values[s.name] = float(self.values[s.name])
        block.step(step_size)
        self.values.update(block.output_values)
        self.t_reached = current_time + step_size
        return True

    def current_time(self) -> float:
        return self.t_reached

    def get_state(self):
        return {"values": dict(self.values), "t": self.t_reached,
                "block": None if self.block is None else self.block.get_state()}

    def set_state(self, state):
        """Restore ``state`` (of :meth:`get_state`), or change nothing and log why not."""
        try:
            _check_values(state["values"], self.values)
            if state["block"] is not None:
                self.block.set_state(state["block"])
            self.values.update(state["values"])
            self.t_reached = float(state["t"])
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            self.log("error", f"{self.model_name}: saved state not restored ({exc!r}); the "
                              f"state is what it was")
