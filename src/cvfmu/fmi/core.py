"""What a cvfmu FMU does, independent of the FMI version and of the library that exports it.

:class:`MechanismCore` serves any mechanism, :class:`PartnerCore` any partner block (a
controller or a driver). Each declares its variables once, as data (:func:`mechanism_layout`,
:func:`partner_layout`: a list of :class:`Variable`), and an FMI binding (:mod:`cvfmu.fmi.fmi2`
for FMI 2.0, :mod:`cvfmu.fmi.fmi3` for FMI 3.0) registers that table with its exporter and
hands the FMI calls on to the core; values live in ``core.values`` by variable name.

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
``do_step`` returns Discard naming it; the state stays as it was.
"""
from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np

from ..errors import CvfmuError, ParameterError
from ..engine.integrators import INTEGRATORS
from ..mechanisms import mechanism_class
from ..engine.methods import METHODS
from ..engine.model import effects, gain_names
from ..partners import partner_class
from ..engine.simulation import Options, Simulation, make_parameters

PARAMETER, INPUT, OUTPUT = "parameter", "input", "output"


def choices_description(label: str, choices) -> str:
    """The description of a string option with a fixed set of values, ``label: a, b, c``.
    pythonfmu has no Enumeration variable and hosts set these options by name, so they stay
    strings and their choices are said here (read back by :func:`described_choices` for the
    FMU's documentation)."""
    return f"{label}: {', '.join(choices)}"


def described_choices(description: str) -> list[str]:
    """The choices a :func:`choices_description` names."""
    return description.partition(": ")[2].split(", ")


OPTIONS = (
    ("method", str, "reimpose", choices_description("constraint method", METHODS)),
    ("project_positions", bool, False, "also project q onto Phi(q) = 0 (holonomic only)"),
    ("integrator", str, "kutta_merson", choices_description("integrator", INTEGRATORS)),
    ("rtol", float, 1e-8, "relative tolerance of the integrator"),
    ("atol", float, 1e-10, "absolute tolerance of the integrator"),
    ("outputs", str, "", "outputs to compute, separated by spaces or commas (empty: all); "
                         "the others are not computed and read 0"),
)
#: the options' ranges (min, max) for the model description; Options refuses values outside
#: (a tolerance must be positive: min 0 inclusive, as FMI writes it, 0 itself refused)
OPTION_BOUNDS = {"rtol": (0.0, None), "atol": (0.0, None)}
COUNTS = ("n_steps", "n_rhs")
#: the string options whose values are one of a fixed set (see :func:`choices_description`)
CHOICE_OPTIONS = ("method", "integrator")

#: SI base-unit exponents of the units cvfmu's FMUs use (FMI <BaseUnit>); "1" is unitless.
#: One unit per quantity: energy is "J", torque "N.m" (same base units, another quantity).
BASE_UNITS = {
    "1": {}, "s": {"s": 1}, "m": {"m": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "1/s": {"s": -1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
    "N.m2": {"kg": 1, "m": 3, "s": -2}, "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1}, "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "kg.m2": {"kg": 1, "m": 2},
    "kg/m": {"kg": 1, "m": -1},
}


@dataclasses.dataclass(frozen=True)
class Variable:
    """One FMU variable as every FMI binding registers it.

    ``group`` ("q" or "u") marks the coordinates and speeds and their start values, which
    FMI 3.0 also carries as the arrays ``q``, ``u``, ``q_0`` and ``u_0``.
    """

    name: str
    kind: type          # float, int, bool or str
    default: object
    description: str
    unit: str
    role: str           # PARAMETER, INPUT or OUTPUT
    group: str | None = None


def describe(cls) -> str:
    """One line about a mechanism or partner class: its docstring's or its module's."""
    doc = cls.__doc__ or getattr(sys.modules.get(cls.__module__), "__doc__", None) or cls.name
    return doc.strip().splitlines()[0]


def _kind(meta) -> type:
    return bool if meta.get("boolean") else int if meta.get("integer") else float


def _parameter_rows(parameters_class) -> list[Variable]:
    """One FMI parameter per field of a parameter dataclass, with its unit."""
    rows = []
    for field in dataclasses.fields(parameters_class):
        meta = field.metadata
        unit = f" [{meta['unit']}]" if meta["unit"] else ""
        rows.append(Variable(field.name, _kind(meta), field.default,
                             meta["description"] + unit, meta["unit"], PARAMETER))
    return rows


def _signal_rows(signals, role, group=None) -> list[Variable]:
    return [Variable(s.name, float, s.start, f"{s.description} [{s.unit}]", s.unit, role, group)
            for s in signals]


REFUSALS = Variable("n_refused", int, 0, "communication steps refused or failed so far (for "
                    "hosts that do not act on the FMI status)", "", OUTPUT)


def mechanism_layout(cls, probe) -> list[Variable]:
    """Every variable of a mechanism's FMU, in order; ``probe`` is the mechanism with every
    effect on, which has every variable any configuration can have."""
    rows = _parameter_rows(cls.Parameters)
    rows += [Variable(name, kind, default, text, "1" if name.endswith("tol") else "", PARAMETER)
             for name, kind, default, text in OPTIONS]
    for v in probe.violations:
        rows += [Variable(gain, float, 0.0, f"Baumgarte gain {kind} for {v.name} [1/s]", "1/s",
                          PARAMETER) for kind, gain in zip(("alpha", "beta"), gain_names(v))]
    for group, signals in (("q", probe.coordinates), ("u", probe.speeds)):
        rows += [Variable(f"{s.name}_0", float, s.start, f"start value of {s.name}: "
                          f"{s.description}", s.unit, PARAMETER, group) for s in signals]
    rows.append(Variable("consistent_start", bool, cls.consistent_start_default,
                         "complete the dependent q and u from the independent ones", "",
                         PARAMETER))
    rows += _signal_rows(cls.inputs, INPUT)
    rows += _signal_rows(probe.coordinates, OUTPUT, "q") + _signal_rows(probe.speeds, OUTPUT, "u")
    rows += _signal_rows(probe.violations + probe.extra_outputs + probe.quadratures, OUTPUT)
    rows += [Variable("n_steps", int, 0, "accepted integration steps so far", "", OUTPUT),
             Variable("n_rhs", int, 0, "right-hand-side evaluations so far", "", OUTPUT),
             Variable("max_abs_V", float, 0.0, "largest |V_k| after any accepted step so far",
                      "", OUTPUT),
             Variable("max_residual", float, 0.0, "largest |G u - g| (the constraints' own "
                      "units) after any accepted step so far", "", OUTPUT),
             Variable("projection_energy", float, 0.0, "kinetic energy removed by the "
                      "re-impositions so far [J]", "J", OUTPUT),
             REFUSALS]
    q0 = np.array([s.start for s in probe.coordinates])
    u0 = np.array([s.start for s in probe.speeds])
    if probe.terminal_event(0.0, q0, u0, probe.input_start()) is not None:
        rows += [Variable("stopped", bool, False, "the motion has reached its end event", "",
                          OUTPUT),
                 Variable("t_event", float, 0.0, "time of the end event [s] (0 before it)", "s",
                          OUTPUT)]
    return rows


def partner_layout(cls) -> list[Variable]:
    return (_parameter_rows(cls.Parameters) + _signal_rows(cls.inputs, INPUT)
            + _signal_rows(cls.outputs, OUTPUT) + [REFUSALS])


class UnitCore:
    """What every cvfmu FMU does with its variables: values by name, refusal of bad input,
    refused steps counted, messages through ``log(level, message)`` (level "error" or
    "warning"), which the binding maps onto its exporter's statuses."""

    effects: dict = {}
    violations: tuple = ()

    def __init__(self, model_name: str, layout: list[Variable], log):
        self.model_name = model_name
        self.layout = layout
        self.values: dict[str, object] = {v.name: v.default for v in layout}
        self.units = {v.name: v.unit for v in layout}
        self.log = log
        self.init_error: str | None = None  # invalid parameters: every step is refused
        self.input_errors: dict[str, str] = {}  # refused input values, by input
        self.initialized = False  # exitInitializationMode has been called

    def setter(self, variable: Variable):
        """The function that sets ``variable`` (None for an output): inputs are checked."""
        if variable.role == OUTPUT:
            return None
        if variable.role == PARAMETER:
            return lambda value, name=variable.name: self._set_parameter(name, value)
        name = variable.name

        def set_input(value):
            if not math.isfinite(value):
                message = (f"input `{name}` must be finite, got {value!r}; value refused, "
                           f"the next step is refused until `{name}` is finite")
                self.input_errors[name] = message
                self.log("error", message)
                return
            self.input_errors.pop(name, None)
            self.values[name] = value
        return set_input

    def _set_parameter(self, name, value):
        """Parameters are fixed (FMI 2.0): after initialization a new value is refused, not
        half-applied. The exporters cannot return fmi2Error from a setter without crashing
        the host, so the refusal is an Error in the log and the value stays as it was."""
        if self.initialized:
            if value != self.values[name]:
                self.log("error", f"{self.model_name}: parameter `{name}` is fixed: set it "
                                  f"before initialization ends; {value!r} refused, it stays "
                                  f"{self.values[name]!r}")
            return
        self.values[name] = value

    def _parameters(self, parameters_class):
        """The parameter dataclass filled from the FMU's parameter values."""
        return make_parameters(parameters_class, {f.name: self.values[f.name]
                                                  for f in dataclasses.fields(parameters_class)})

    def _refuse_all_steps(self, exc):
        """Log each problem of ``exc`` on a line of its own; every step is then refused."""
        problems = getattr(exc, "problems", [str(exc)])
        self.init_error = f"{self.model_name}: {'; '.join(problems)}"
        for problem in problems:
            self.log("error", f"{self.model_name}: {problem}")
        self.log("error", f"{self.model_name}: every step will be refused")

    def do_step(self, current_time: float, step_size: float) -> bool:
        """:meth:`step_unit`, counting refusals in the output ``n_refused``."""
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
        self.description = describe(cls)
        # the mechanism with every effect on has every variable any configuration can have
        switches = {f.name: True for f in dataclasses.fields(cls.Parameters)
                    if f.metadata.get("effect") and f.metadata.get("boolean")}
        self.probe = probe = cls(make_parameters(cls.Parameters, switches))
        self.effects = effects(cls.Parameters)
        self.violations = probe.violations
        super().__init__(model_name, mechanism_layout(cls, probe), log)
        self.output_names = [v.name for v in self.layout if v.role == OUTPUT]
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
        gains = [gain_names(v) for v in self.violations]
        try:
            options = Options(method=values["method"], integrator=values["integrator"],
                              rtol=values["rtol"], atol=values["atol"],
                              consistent_start=bool(values["consistent_start"]),
                              project_positions=bool(values["project_positions"]),
                              alpha=[values[alpha] for alpha, _ in gains],
                              beta=[values[beta] for _, beta in gains])
        except ParameterError as exc:
            problems = problems + exc.problems
        if problems:
            raise ParameterError(problems)
        wanted = [n for n in str(values["outputs"]).replace(",", " ").split()]
        return Simulation(mech, options, outputs=(wanted + list(COUNTS)) if wanted else None,
                          strict_outputs=False, start=self.start_values(mech),
                          inputs={s.name: self.values[s.name] for s in mech.inputs})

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

    # -- saved states: plain numbers, serialized as JSON by the exporter -----------------------
    def get_state(self):
        return {"values": dict(self.values),
                "simulation": None if self.sim is None else self.sim.get_state()}

    def set_state(self, state):
        try:
            simulation = state["simulation"]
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
        self.description = describe(cls)
        self.block = None
        self.t_reached = 0.0  # the end of the last step taken
        super().__init__(model_name, partner_layout(cls), log)

    def exit_initialization_mode(self):
        self.initialized = True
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
        try:
            if state["block"] is not None:
                self.block.set_state(state["block"])
            self.values.update(state["values"])
            self.t_reached = float(state["t"])
        except Exception as exc:  # noqa: BLE001 - never out of an FMI call
            self.log("error", f"{self.model_name}: saved state not restored ({exc!r}); the "
                              f"state is what it was")
