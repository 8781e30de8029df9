"""The public face of the engine: a mechanism named any way a user names one.

:func:`simulate` and :class:`Simulation` take a built-in name (``"fourbar"``), a mechanism
class, a :class:`cvfmu.symbolic.Model` or a model file, look it up among the models
(:func:`cvfmu.mechanisms.mechanism_class`) and hand the instance to the engine
(:mod:`cvfmu.engine.simulation`), which knows no mechanism by name.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .engine import simulation as engine
from .engine.input_signals import input_function
from .engine.model import Mechanism
from .engine.options import positive_finite
from .engine.simulation import DIAGNOSTICS, Options, make_parameters
from .errors import ParameterError, StepFailure
from .mechanisms import mechanism_class


class Simulation(engine.Simulation):
    __doc__ = engine.Simulation.__doc__  # which says what this one takes beyond the engine's

    def __init__(self, mechanism, options: Options | None = None, **keywords):
        if not isinstance(mechanism, Mechanism):
            mechanism = mechanism_class(mechanism)()
        super().__init__(mechanism, options, **keywords)


class SimulationResult(np.ndarray):
    """A structured array (``time`` first, then the outputs) with run facts in ``info``:
    n_steps, n_rhs, max_abs_V, cpu_time, status ('ok' or 'failed') and message."""

    def __array_finalize__(self, obj):
        self.info = getattr(obj, "info", {})


def simulate(mechanism, t_end: float, *, output_interval: float | None = None,
             parameters: Mapping[str, Any] | None = None,
             start: Mapping[str, float] | None = None, inputs: Mapping[str, Any] | None = None,
             outputs=None, **options) -> SimulationResult:
    """Simulate a mechanism of the paper from 0 to ``t_end``.

    ``inputs`` maps an input's name to a number, a CSV file, a ``(time, values)`` table or a
    function of time (:mod:`cvfmu.engine.input_signals`); a varying input is sampled at the start of
    each output interval and held over it.
    ``outputs`` names the outputs to compute and record (None: all).
    ``options`` are those of :class:`cvfmu.Options` (``method``, ``integrator``, ``rtol``,
    ``atol``, ``consistent_start``, each method's own: ``alpha``, ``beta``,
    ``project_positions``), each with its declared default.
    ``output_interval=None`` records after every accepted integration step; otherwise
    outputs are recorded on the grid k * output_interval, each reached exactly.
    A failed step ends the run early: the rows up to the last good time are returned
    with ``info['status'] == 'failed'`` and the reason in ``info['message']``.

    Examples
    --------
    The paper's four-bar over 10 s, re-imposed after every step, stays on its constraints:

    >>> import cvfmu
    >>> r = cvfmu.simulate("fourbar", 10.0, integrator="DOP853", output_interval=1.0)
    >>> r.info["status"], bool(r.info["max_abs_V"] < 1e-15), len(r)
    ('ok', True, 11)
    """
    cls = mechanism_class(mechanism)
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"`t_end` must be a positive finite time in s, got {t_end!r}")
    mech = cls(make_parameters(cls.Parameters, parameters))
    known = [s.name for s in mech.inputs]
    signals = {}
    for name, spec in (inputs or {}).items():
        if name not in known:  # before the form: the name is the likelier slip
            raise ParameterError(f"unknown input {name!r} for {mech.name}; allowed: "
                                 f"{', '.join(known) or 'none (it has no inputs)'}")
        signals[name] = input_function(name, spec)
    sim = Simulation(mech, start=start, outputs=outputs,
                     inputs={n: f(0.0) for n, (f, _) in signals.items()}, **options)
    varying = sorted(n for n, (_, constant) in signals.items() if not constant)
    read = {s.name for s in sim.mech.active_inputs()}
    for name in varying:
        if name not in read:  # the FMU would hold it at its start value: say so, as it does
            effects = sim.mech.effects_reading(name)
            hint = (f"switch on {' or '.join(effects)} (parameters={{{effects[0]!r}: True}})"
                    if effects else "the effect that reads it is off")
            raise ParameterError(f"input `{name}` varies in time, but with these parameters "
                                 f"{sim.mech.name} does not read it during the run: {hint}")
    if varying and output_interval is None:
        raise ParameterError(f"input `{varying[0]}` varies in time: give `output_interval` "
                             f"(each input is held over one interval, as an FMU host does)")

    def apply_inputs(t):
        for name, (value, _) in signals.items():
            sim.set_input(name, value(t))

    apply_inputs(0.0)
    rows = [sim.outputs()]
    status, message = "ok", ""
    try:
        if output_interval is None:
            sim.advance_to(t_end, on_step=lambda s: rows.append(s.outputs()))
        else:
            interval = positive_finite("output_interval", output_interval)
            n_out = int(round(t_end / interval))
            grid = [k * interval for k in range(1, n_out + 1)]
            if not math.isclose(grid[-1], t_end, rel_tol=1e-12):
                grid.append(t_end)
            for t in grid:
                if varying:
                    apply_inputs(sim.t)
                sim.advance_to(t)
                rows.append(sim.outputs())
                if sim.stopped:
                    break
    except StepFailure as exc:
        status, message = "failed", str(exc)
    dtype = [(n, np.float64) for n in sim.output_names]
    result = np.array([tuple(r[n] for n in sim.output_names) for r in rows],
                      dtype=dtype).view(SimulationResult)
    # a diagnostic that was not tracked is NaN, never a 0 that reads as a result
    untracked = {} if sim.track_violation else {name: math.nan for name in DIAGNOSTICS}
    result.info = {**sim._counters(), **untracked, "t_event": sim.t_event,
                   "step_limit": sim.step_limit, "note": sim.stiffness_note,
                   "cpu_time": sim.cpu_time, "status": status, "message": message,
                   "warnings": list(sim.notes)}
    return result
