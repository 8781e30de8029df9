"""What a cvfmu FMU does, independent of the FMI version and of the library that exports it.

:class:`MechanismCore` serves any mechanism, :class:`PartnerCore` any partner block (a
controller or a driver). Both declare their variables through one abstract call,
``declare(name, kind, default, description, unit, role)``, which an FMI binding
(:mod:`cvfmu.slave` for FMI 2.0, :mod:`cvfmu.slave3` for FMI 3.0) maps onto its exporter;
values live in ``self.values`` by variable name.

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

from .errors import CvfmuError
from .integrators import INTEGRATORS
from .mechanisms import mechanism_class
from .methods import METHODS
from .model import gain_names
from .partners import partner_class
from .simulation import Simulation, make_parameters

PARAMETER, INPUT, OUTPUT = "parameter", "input", "output"
OPTIONS = (
    ("method", str, "reimpose", "constraint method: " + ", ".join(METHODS)),
    ("project_positions", bool, False, "also project q onto Phi(q) = 0 (holonomic only)"),
    ("integrator", str, "kutta_merson", "integrator: " + ", ".join(INTEGRATORS)),
    ("rtol", float, 1e-8, "relative tolerance of the integrator"),
    ("atol", float, 1e-10, "absolute tolerance of the integrator"),
    ("outputs", str, "", "outputs to compute, separated by spaces or commas (empty: all); "
                         "the others are not computed and read 0"),
)
COUNTS = ("n_steps", "n_rhs")


def describe(cls) -> str:
    """One line about a mechanism or partner class: its docstring's or its module's."""
    doc = cls.__doc__ or getattr(sys.modules.get(cls.__module__), "__doc__", None) or cls.name
    return doc.strip().splitlines()[0]


def _kind(meta) -> type:
    return bool if meta.get("boolean") else int if meta.get("integer") else float


class UnitCore:
    """Shared plumbing: values by name, refusal of bad inputs, logging hooks."""

    # An FMI binding provides declare(name, kind, default, description, unit, role, setter),
    # log_error(message) and log_warning(message); they are not stubbed here because the
    # binding comes after this class in the method resolution order.

    def _setup_values(self):
        self.values: dict[str, object] = {}
        self.unit_of: dict[str, str] = {}  # variable name -> unit ("" for none)
        self.output_names: list[str] = []
        self.init_error: str | None = None  # invalid parameters: every step is refused
        self.input_errors: dict[str, str] = {}  # refused input values, by input

    def _add(self, name, kind, default, description, unit, role):
        self.values[name] = default
        self.unit_of[name] = unit
        if role == OUTPUT:
            self.output_names.append(name)
            setter = None
        elif role == INPUT:
            setter = self._checked_setter(name)
        else:
            setter = lambda value, name=name: self.values.__setitem__(name, value)  # noqa: E731
        self.declare(name, kind, default, description, unit, role, setter)

    def _checked_setter(self, name):
        def set_input(value):
            if not math.isfinite(value):
                message = (f"input `{name}` must be finite, got {value!r}; value refused, "
                           f"the next step is refused until `{name}` is finite")
                self.input_errors[name] = message
                self.log_error(message)
                return
            self.input_errors.pop(name, None)
            self.values[name] = value
        return set_input

    def _declare_parameters(self, parameters_class):
        """One FMI parameter per field of a parameter dataclass, with its unit."""
        for field in dataclasses.fields(parameters_class):
            meta = field.metadata
            unit = f" [{meta['unit']}]" if meta["unit"] else ""
            self._add(field.name, _kind(meta), field.default, meta["description"] + unit,
                      meta["unit"], PARAMETER)

    def _declare_signals(self, signals, role):
        for s in signals:
            self._add(s.name, float, s.start, f"{s.description} [{s.unit}]", s.unit, role)

    def _parameters(self, parameters_class):
        """The parameter dataclass filled from the FMU's parameter values."""
        return make_parameters(parameters_class, {f.name: self.values[f.name]
                                                  for f in dataclasses.fields(parameters_class)})

    def _refuse_all_steps(self, exc):
        self.init_error = f"{self.modelName}: {exc}"
        self.log_error(f"{self.init_error}; every step will be refused")

    def _add_refusal_count(self):
        self._add("n_refused", int, 0, "communication steps refused or failed so far (for "
                  "hosts that do not act on the FMI status)", "", OUTPUT)

    # -- the hooks pythonfmu and pythonfmu3 both call, under the same names --------------------
    def do_step(self, current_time: float, step_size: float) -> bool:
        """:meth:`step_unit`, counting refusals in the output ``n_refused``."""
        ok = self.step_unit(current_time, step_size)
        if not ok:
            self.values["n_refused"] += 1
        return ok

    def _refusal(self, current_time) -> bool:
        refusal = self.init_error or next(iter(self.input_errors.values()), None)
        if refusal is not None:
            self.log_error(f"step at t = {current_time!r} s refused: {refusal}")
            return True
        return False


class MechanismCore(UnitCore):
    """A mechanism integrated with one constraint method; one instance per FMU instance."""

    mechanism = ""

    def _setup(self):
        self._setup_values()
        cls = mechanism_class(self.mechanism)
        self.mech_class = cls
        self.description = describe(cls)
        self.sim: Simulation | None = None
        # the mechanism with every effect on has every variable any configuration can have
        switches = {f.name: True for f in dataclasses.fields(cls.Parameters)
                    if f.metadata.get("effect") and f.metadata.get("boolean")}
        self.probe = probe = cls(make_parameters(cls.Parameters, switches))
        self._declare_parameters(cls.Parameters)
        for name, kind, default, text in OPTIONS:
            self._add(name, kind, default, text, "1" if name.endswith("tol") else "", PARAMETER)
        for v in probe.violations:
            for kind, gain in zip(("alpha", "beta"), gain_names(v)):
                self._add(gain, float, 0.0, f"Baumgarte gain {kind} for {v.name} [1/s]", "1/s",
                          PARAMETER)
        self._declare_start_values(probe)
        self._add("consistent_start", bool, cls.consistent_start_default,
                  "complete the dependent q and u from the independent ones", "", PARAMETER)
        self._declare_signals(cls.inputs, INPUT)
        self._declare_signals(probe.coordinates + probe.speeds + probe.violations
                              + probe.extra_outputs + probe.quadratures, OUTPUT)
        self._add("n_steps", int, 0, "accepted integration steps so far", "", OUTPUT)
        self._add("n_rhs", int, 0, "right-hand-side evaluations so far", "", OUTPUT)
        self._add("max_abs_V", float, 0.0, "largest |V_k| after any accepted step so far", "",
                  OUTPUT)
        self._add("max_residual", float, 0.0, "largest |G u - g| (the constraints' own units) "
                  "after any accepted step so far", "", OUTPUT)
        self._add("projection_energy", float, 0.0, "kinetic energy removed by the "
                  "re-impositions so far [J]", "J", OUTPUT)
        self._add_refusal_count()
        q0 = np.array([s.start for s in probe.coordinates])
        u0 = np.array([s.start for s in probe.speeds])
        if probe.terminal_event(0.0, q0, u0, probe.input_start()) is not None:
            self._add("stopped", bool, False, "the motion has reached its end event", "",
                      OUTPUT)
            self._add("t_event", float, 0.0, "time of the end event [s] (0 before it)", "s",
                      OUTPUT)

    def current_time(self) -> float:
        return 0.0 if self.sim is None else float(self.sim.t)

    def _declare_start_values(self, probe):
        """One scalar parameter ``<s>_0`` per coordinate and speed (FMI 3 uses arrays)."""
        for s in probe.coordinates + probe.speeds:
            self._add(f"{s.name}_0", float, s.start, f"start value of {s.name}: "
                      f"{s.description}", s.unit, PARAMETER)

    def start_values(self, mech) -> dict[str, float]:
        return {s.name: self.values[f"{s.name}_0"] for s in mech.coordinates + mech.speeds
                if f"{s.name}_0" in self.values}

    # -- life cycle ----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        try:
            self.sim = self._make_simulation()
            self._apply_inputs(self.sim.mech.inputs)
            self._publish()
            if self.sim.stiffness_note:
                self.log_warning(f"{self.modelName}: {self.sim.stiffness_note}")
        except CvfmuError as exc:
            self._refuse_all_steps(exc)

    def _make_simulation(self) -> Simulation:
        mech = self.mech_class(self._parameters(self.mech_class.Parameters))
        gains = [gain_names(v) for v in mech.violations]
        wanted = [n for n in str(self.values["outputs"]).replace(",", " ").split()]
        return Simulation(
            mech, outputs=(wanted + list(COUNTS)) if wanted else None,
            strict_outputs=False,
            method=self.values["method"], integrator=self.values["integrator"],
            rtol=self.values["rtol"], atol=self.values["atol"], start=self.start_values(mech),
            consistent_start=bool(self.values["consistent_start"]),
            project_positions=bool(self.values["project_positions"]),
            alpha=[self.values[alpha] for alpha, _ in gains],
            beta=[self.values[beta] for _, beta in gains])

    def _apply_inputs(self, signals):
        """Hand input values to the simulation; at start all, later the active ones only."""
        for s in signals:
            self.sim.set_input(s.name, self.values[s.name])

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
            self.log_warning(f"{self.modelName}: the motion ended at t = {sim.t_event!r} s "
                             f"(stopped = true); no further steps")
            return False
        if not math.isclose(current_time, sim.t, rel_tol=1e-12, abs_tol=1e-12):
            self.log_error(f"do_step from t = {current_time!r} s, but the FMU is at "
                           f"t = {sim.t!r} s")
            return False
        try:
            self._apply_inputs(sim.mech.active_inputs())
            sim.advance_to(current_time + step_size)
        except CvfmuError as exc:
            self.log_warning(f"{self.modelName} step [{current_time!r}, "
                             f"{current_time + step_size!r}] failed; state kept at "
                             f"t = {sim.t!r} s: {exc}")
            return False
        self._publish()
        return True

    # -- saved states: plain numbers, serialized as JSON by the exporter -----------------------
    def _get_fmu_state(self):
        return {"values": dict(self.values),
                "simulation": None if self.sim is None else self.sim.get_state()}

    def _set_fmu_state(self, state):
        try:
            simulation = state["simulation"]
            if simulation is not None:
                sim = self.sim if self.sim is not None else self._make_simulation()
                sim.set_state(simulation)
                self.sim = sim
            self.values.update(state["values"])
        except (CvfmuError, KeyError, TypeError, ValueError) as exc:
            self.log_error(f"{self.modelName}: saved state not restored ({exc!r}); the state "
                           f"is what it was")


class PartnerCore(UnitCore):
    """A partner block (controller, driver) of :mod:`cvfmu.partners`."""

    partner = ""

    def _setup(self):
        self._setup_values()
        cls = partner_class(self.partner)
        self.partner_class = cls
        self.description = describe(cls)
        self.block = None
        self.t_reached = 0.0  # the end of the last step taken
        self._declare_parameters(cls.Parameters)
        self._declare_signals(cls.inputs, INPUT)
        self._declare_signals(cls.outputs, OUTPUT)
        self._add_refusal_count()

    def exit_initialization_mode(self):
        try:
            self.block = self.partner_class(self._parameters(self.partner_class.Parameters))
        except CvfmuError as exc:
            self._refuse_all_steps(exc)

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

    def _get_fmu_state(self):
        return {"values": dict(self.values), "t": self.t_reached,
                "block": None if self.block is None else self.block.get_state()}

    def _set_fmu_state(self, state):
        try:
            if state["block"] is not None:
                self.block.set_state(state["block"])
            self.values.update(state["values"])
            self.t_reached = float(state["t"])
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            self.log_error(f"{self.modelName}: saved state not restored ({exc!r}); the state "
                           f"is what it was")
