"""One generic pythonfmu co-simulation slave that serves any mechanism.

An entry script in ``fmus/`` subclasses :class:`MechanismSlave` and names the mechanism;
everything else (variables, units, stepping, saved states) is derived from the mechanism
and its parameter dataclass. This module knows FMI only: physics lives in
:mod:`cvfmu.mechanisms`, the constraint methods in :mod:`cvfmu.methods`.

Variables (FMI names are part of the interface):

* parameters: every field of the mechanism's parameter dataclass (with its unit),
  ``method``, ``project_positions``, ``integrator``, ``rtol``, ``atol``, the Baumgarte gains
  ``alpha<k>``/``beta<k>`` per constraint V_k, start values ``<q>_0``/``<u>_0`` and
  ``consistent_start``;
* inputs: the mechanism's inputs (held constant over each communication step);
* outputs: q, u, V, the mechanism's extra outputs, ``n_steps``, ``n_rhs``, ``max_abs_V``.

No FMI call raises a Python exception: pythonfmu 0.7.0 turns any exception into fmi2Fatal
and, in doing so, releases the instance's Python objects without forgetting them, so any
later call (fmi2FreeInstance included) frees them twice and can crash the host. Bad input
is therefore logged with status Error where it arrives and refused, and the next
``do_step`` returns Discard naming it; the state stays as it was.
"""
from __future__ import annotations

import ctypes
import dataclasses
import math
import sys

import numpy as np

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer, Real, String

from .errors import CvfmuError
from .integrators import INTEGRATORS
from .mechanisms import mechanism_class
from .methods import METHODS
from .simulation import Simulation, make_parameters

PARAMETER = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
OPTIONS = (
    ("method", String, "reimpose", "constraint method: " + ", ".join(METHODS)),
    ("project_positions", Boolean, False, "also project q onto Phi(q) = 0 (holonomic only)"),
    ("integrator", String, "kutta_merson", "integrator: " + ", ".join(INTEGRATORS)),
    ("rtol", Real, 1e-8, "relative tolerance of the integrator"),
    ("atol", Real, 1e-10, "absolute tolerance of the integrator"),
    ("outputs", String, "", "outputs to compute, separated by spaces or commas (empty: all); "
                            "the others are not computed and read 0"),
)


class MechanismSlave(Fmi2Slave):
    """FMI 2.0 co-simulation slave for the mechanism named by :attr:`mechanism`."""

    mechanism = ""
    author = "cvfmu"
    license = "MIT"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _balance_entry_module_refcount(cls)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        cls = mechanism_class(self.mechanism)
        self.description = (cls.__doc__ or cls.name).strip().splitlines()[0]
        self.mech_class = cls
        self.values: dict[str, object] = {}
        self.units: dict[str, str] = {}
        self.sim: Simulation | None = None
        self.init_error: str | None = None  # invalid parameters: every step is refused
        self.input_errors: dict[str, str] = {}  # refused input values, by input
        # the mechanism with every effect on has every variable any configuration can have
        switches = {f.name: True for f in dataclasses.fields(cls.Parameters)
                    if f.metadata.get("effect") and f.metadata.get("boolean")}
        probe = cls(make_parameters(cls.Parameters, switches))
        self.output_names: list[str] = []
        for field in dataclasses.fields(cls.Parameters):
            meta = field.metadata
            kind = Boolean if meta.get("boolean") else Integer if meta.get("integer") else Real
            unit = f" [{meta['unit']}]" if meta["unit"] else ""
            self._add(field.name, kind, field.default, meta["description"] + unit,
                      meta["unit"], **PARAMETER)
        for name, kind, default, text in OPTIONS:
            self._add(name, kind, default, text, "1" if name.endswith("tol") else "",
                      **PARAMETER)
        for k, v in enumerate(probe.violations):
            index = v.name[1:]
            self._add(f"alpha{index}", Real, 0.0, f"Baumgarte gain alpha for {v.name} [1/s]",
                      "1/s", **PARAMETER)
            self._add(f"beta{index}", Real, 0.0, f"Baumgarte gain beta for {v.name} [1/s]",
                      "1/s", **PARAMETER)
        for s in probe.coordinates + probe.speeds:
            self._add(f"{s.name}_0", Real, s.start, f"start value of {s.name}: {s.description}",
                      s.unit, **PARAMETER)
        self._add("consistent_start", Boolean, cls.consistent_start_default,
                  "complete the dependent q and u from the independent ones", "", **PARAMETER)
        for s in cls.inputs:
            self._add(s.name, Real, s.start, f"{s.description} [{s.unit}]", s.unit,
                      causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                      validate=True)
        for s in (probe.coordinates + probe.speeds + probe.violations + probe.extra_outputs
                  + probe.quadratures):
            self._output(s.name, Real, s.start, f"{s.description} [{s.unit}]", s.unit)
        self._output("n_steps", Integer, 0, "accepted integration steps so far", "")
        self._output("n_rhs", Integer, 0, "right-hand-side evaluations so far", "")
        self._output("max_abs_V", Real, 0.0, "largest |V_k| after any accepted step so far", "")
        self._output("max_residual", Real, 0.0, "largest |G u - g| (the constraints' own "
                     "units) after any accepted step so far", "")
        self._output("projection_energy", Real, 0.0, "kinetic energy removed by the "
                     "re-impositions so far [J]", "J")
        if probe.terminal_event(0.0, *self._probe_state(probe)) is not None:
            self._output("stopped", Boolean, False, "the motion has reached its end event", "")
            self._output("t_event", Real, 0.0, "time of the end event [s] (0 before it)", "s")

    @staticmethod
    def _probe_state(mech):
        return (np.array([s.start for s in mech.coordinates]),
                np.array([s.start for s in mech.speeds]))

    # -- variables -----------------------------------------------------------------------------
    def _add(self, name, kind, default, description, unit, *, causality, variability,
             validate=False):
        self.values[name] = default
        self.units[name] = unit
        setter = self._checked_setter(name) if validate else (
            lambda value, name=name: self.values.__setitem__(name, value))
        self.register_variable(kind(name, causality=causality, variability=variability,
                                    description=description, setter=setter,
                                    getter=lambda name=name: self.values[name]))

    def _output(self, name, kind, default, description, unit):
        variability = (Fmi2Variability.continuous if kind is Real
                       else Fmi2Variability.discrete)
        self.output_names.append(name)
        self.values[name] = default
        self.units[name] = unit
        self.register_variable(kind(name, causality=Fmi2Causality.output,
                                    variability=variability, description=description,
                                    getter=lambda name=name: self.values[name]))

    def _checked_setter(self, name):
        def set_input(value):
            if not math.isfinite(value):
                message = (f"input `{name}` must be finite, got {value!r}; value refused, "
                           f"the next step is refused until `{name}` is finite")
                self.input_errors[name] = message
                self.log(message, Fmi2Status.error)
                return
            self.input_errors.pop(name, None)
            self.values[name] = value
        return set_input

    # -- life cycle ----------------------------------------------------------------------------
    def exit_initialization_mode(self):
        try:
            self.sim = self._make_simulation()
            self._apply_inputs(self.sim.mech.inputs)
            self._publish()
            if self.sim.stiffness_note:
                self.log(f"{self.modelName}: {self.sim.stiffness_note}", Fmi2Status.warning)
        except CvfmuError as exc:
            self.init_error = f"{self.modelName}: {exc}"
            self.log(f"{self.init_error}; every step will be refused", Fmi2Status.error)

    def _make_simulation(self) -> Simulation:
        cls = self.mech_class
        fields = [f.name for f in dataclasses.fields(cls.Parameters)]
        mech = cls(make_parameters(cls.Parameters, {k: self.values[k] for k in fields}))
        indices = [v.name[1:] for v in mech.violations]
        start = {s.name: self.values[f"{s.name}_0"] for s in mech.coordinates + mech.speeds
                 if f"{s.name}_0" in self.values}
        wanted = [n for n in str(self.values["outputs"]).replace(",", " ").split()]
        return Simulation(
            mech, outputs=(wanted + ["n_steps", "n_rhs"]) if wanted else None,
            strict_outputs=False,
            method=self.values["method"], integrator=self.values["integrator"],
            rtol=self.values["rtol"], atol=self.values["atol"], start=start,
            consistent_start=bool(self.values["consistent_start"]),
            project_positions=bool(self.values["project_positions"]),
            alpha=[self.values[f"alpha{k}"] for k in indices],
            beta=[self.values[f"beta{k}"] for k in indices])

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
            if name in ("n_steps", "n_rhs"):
                self.values[name] = int(value)
            elif name == "stopped":
                self.values[name] = bool(value)
            elif name == "t_event":
                self.values[name] = 0.0 if math.isnan(value) else float(value)
            else:
                self.values[name] = float(value)

    def do_step(self, current_time: float, step_size: float) -> bool:
        sim = self.sim
        refusal = self.init_error or next(iter(self.input_errors.values()), None)
        if refusal is not None:
            self.log(f"step at t = {current_time!r} s refused: {refusal}", Fmi2Status.error)
            return False
        if sim.stopped:
            self.log(f"{self.modelName}: the motion ended at t = {sim.t_event!r} s "
                     f"(stopped = true); no further steps", Fmi2Status.warning)
            return False
        if not math.isclose(current_time, sim.t, rel_tol=1e-12, abs_tol=1e-12):
            self.log(f"do_step from t = {current_time!r} s, but the FMU is at t = {sim.t!r} s",
                     Fmi2Status.error)
            return False
        try:
            self._apply_inputs(sim.mech.active_inputs())
            sim.advance_to(current_time + step_size)
        except CvfmuError as exc:
            self.log(f"{self.modelName} step [{current_time!r}, {current_time + step_size!r}] "
                     f"failed; state kept at t = {sim.t!r} s: {exc}", Fmi2Status.warning)
            return False
        self._publish()
        return True

    # -- saved states: plain numbers, serialized as JSON by pythonfmu --------------------------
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
            self.log(f"{self.modelName}: saved state not restored ({exc!r}); the state is "
                     f"what it was", Fmi2Status.error)


def _balance_entry_module_refcount(cls: type) -> None:
    """Undo pythonfmu's extra Py_DECREF of the entry module's namespace.

    pythonfmu 0.7.0's C++ findClass, run by every fmi2Instantiate, imports the entry
    script, executes its source once more in the module's namespace and then releases that
    *borrowed* dict. Without help the dict is freed at the first instantiation while the
    module still uses it, and the host crashes (at once or in a later fmi2Instantiate,
    depending on what reuses the memory). The entry class is created once at import and
    once per findClass, so taking one reference here, per class creation, keeps one spare
    reference that absorbs each release. Where the C++ did not run (builder, in-process
    tests) the dict merely lives on, which is harmless.
    """
    module = sys.modules.get(cls.__module__)
    if module is not None:
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(vars(module)))
