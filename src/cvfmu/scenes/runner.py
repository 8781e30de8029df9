"""Run a loaded scene (:mod:`.scenario`) through fmpy: one run per variant, its checks, the
CSV files, the summary and the plots in the results folder.

:func:`simulate` is one fmpy run of an FMU from what defines it (start values, times,
outputs, inputs); a scene's variant is one, and so is a study's point (:mod:`.study`)."""
from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from ..fmi import annotation
from ..fmi.fmpy_logging import default_logger_restored
from .effects import effect_values, fmu_effects
from .fmu_checks import log_read_here
from .inputs import input_table, signal_table
from .progress import Progress
from .scenario import Scenario, Variant
from .schema import COUNTERS, EVENT_OUTPUTS


def simulate(fmu: Path | str, start_values: dict, *, stop_time: float, step: float,
             outputs: list[str], inputs: dict | None = None, input_folder: Path | str = ".",
             md=None, **options) -> np.ndarray:
    """One fmpy run of an FMU: a scene's variant (:func:`run_variant`) or a study's point.

    ``inputs`` maps input names to what a scenario file gives them (a constant, an inline
    table or a CSV file name read from ``input_folder``); ``md`` is the FMU's model
    description (read if not given); ``options`` go to ``fmpy.simulate_fmu``. Records
    ``outputs``, the counters and, where the FMU has them, its end-event outputs, and tells
    the FMU to compute only those. fmpy records the row of a discarded step twice; the copy
    is dropped.
    """
    import fmpy

    md = md if md is not None else fmpy.read_model_description(str(fmu))
    variables = {v.name for v in md.modelVariables}
    recorded = list(dict.fromkeys(outputs + COUNTERS
                                  + [n for n in EVENT_OUTPUTS if n in variables]))
    if "outputs" in variables:
        start_values = {**start_values, "outputs": " ".join(recorded)}
    signal = _input_signal(inputs or {}, stop_time, Path(input_folder), md)
    result = fmpy.simulate_fmu(str(fmu), stop_time=stop_time, output_interval=step,
                               start_values=start_values, input=signal, output=recorded,
                               **options)
    if len(result) > 1 and result["time"][-1] == result["time"][-2]:
        result = result[:-1]
    return result


def simulate_scene(s: Scenario, start_values: dict, md, **options) -> np.ndarray:
    """One fmpy run of a scene with these start values (``md``: the FMU's model
    description): :func:`simulate` with the scene's FMU, times, outputs and inputs."""
    return simulate(s.fmu, start_values, stop_time=s.stop_time, step=s.step, outputs=s.outputs,
                    inputs=s.inputs, input_folder=s.path.parent, md=md, **options)


def _input_signal(inputs: dict, stop_time: float, folder: Path, md) -> np.ndarray | None:
    """The inputs as fmpy wants them: one structured array, time first; inputs left out
    hold their start values from the model description ``md``."""
    if not inputs:
        return None
    tables = {n: signal_table(n, spec, stop_time, folder) for n, spec in inputs.items()}
    for v in md.modelVariables:
        if v.causality == "input" and v.name not in tables:
            tables[v.name] = signal_table(v.name, float(v.start), stop_time, folder)
    times = np.unique(np.concatenate([t for t, _ in tables.values()]))
    signal = np.zeros(times.size, dtype=[("time", float)] + [(n, float) for n in tables])
    signal["time"] = times
    for n, (t, x) in tables.items():
        signal[n] = np.interp(times, t, x)
    return signal


def run_variant(s: Scenario, variant: Variant, progress: bool = True) -> tuple[np.ndarray, dict]:
    """Simulate one variant through fmpy; returns (result, summary)."""
    import fmpy
    from fmpy.fmi1 import FMICallException
    from tqdm import tqdm

    md = fmpy.read_model_description(str(s.fmu))
    effects = ({} if variant.effects is None
               else effect_values(variant.effects, fmu_effects(
                   s.fmu, {v.name: v for v in md.modelVariables})))
    start_values = {**effects, **s.parameters, **variant.parameters}
    bar = tqdm(total=s.stop_time, desc=f"{s.name}/{variant.name}", unit="s",
               disable=None if progress else True, leave=False)

    def step_finished(t, recorder):
        bar.update(t - bar.n)
        return True

    messages = []

    def logger(component, instance, status, category, message):
        messages.append(message.decode(errors="replace") if isinstance(message, bytes)
                        else str(message))

    started = time.process_time()
    status, reason = "ok", ""
    try:
        with log_read_here(), default_logger_restored():
            result = simulate_scene(s, start_values, md, step_finished=step_finished,
                                    logger=logger, debug_logging=True)
    except FMICallException as exc:
        result, status, reason = None, "failed", f"{exc}; FMU log: {' | '.join(messages)}"
    finally:
        bar.close()
    cpu = time.process_time() - started
    ended_by_event = result is not None and "stopped" in result.dtype.names \
        and bool(result["stopped"][-1])
    if ended_by_event:
        reason = f"ended by the FMU's event at t = {result['t_event'][-1]:.12g} s"
    elif result is not None and result["time"][-1] < s.stop_time * (1 - 1e-12):
        status = "failed"
        reason = f"stopped at t = {result['time'][-1]:.9g} s: {' | '.join(messages)}"
    summary = {"variant": variant.name, "parameters": start_values, "status": status,
               "message": reason, "cpu_time": cpu, "log": messages[:20],
               "expect_failure": variant.expect_failure,
               "as_expected": _as_expected(variant.expect_failure, status, reason)}
    if result is not None:
        final = {n: _plain(result[n][-1]) for n in result.dtype.names}
        summary["initial"] = {n: _plain(result[n][0]) for n in result.dtype.names}
        summary.update(final=final, max_abs_V=final["max_abs_V"], n_steps=final["n_steps"],
                       n_rhs=final["n_rhs"])
        summary["checks"] = []
        for check in variant.checks:
            passed, worst = check.evaluate(result)
            summary["checks"].append({"check": check.describe(), "passed": passed,
                                      "worst": worst})
    return result, summary


def _outcome(entry: dict) -> str:
    """How a variant's run ended, in a word or two (a run to the end that missed a check is
    no "ok")."""
    missed = any(not c["passed"] for c in entry.get("checks", []))
    return "ran to the end; a check failed" if entry["status"] == "ok" and missed \
        else entry["status"]


def _refused_entry(s: Scenario, variant: Variant, problems: list[str]) -> dict:
    """The summary of a variant that was not run: its scene's check refused it."""
    return {"variant": variant.name, "parameters": {**s.parameters, **variant.parameters},
            "status": "failed", "message": "not run: " + " | ".join(problems),
            "cpu_time": 0.0, "log": [], "expect_failure": variant.expect_failure,
            "as_expected": False, "refused": list(problems)}


def _as_expected(expected: str | None, status: str, reason: str) -> bool:
    """Whether a run ended as its scene says: ok, or failed with the expected message."""
    if expected is None:
        return status == "ok"
    return status == "failed" and expected in reason


def _plain(x):
    x = x.item() if hasattr(x, "item") else x
    return x if not isinstance(x, float) or math.isfinite(x) else str(x)


def write_csv(result: np.ndarray, path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(result.dtype.names)
        writer.writerows(result.tolist())


def run(s: Scenario, results: Path | str = "results", progress: bool = True,
        refused: dict[str, list[str]] | None = None) -> dict:
    """Run every variant of a scenario; write CSVs, ``summary.json`` and plots as it goes.

    ``refused``: variants not to run, by name, with their problems (one line each); each is
    in the summary as failed, its problems under ``refused``."""
    refused = refused or {}
    out = Path(results) / s.name
    out.mkdir(parents=True, exist_ok=True)
    summary = {"scenario": str(s.path), "description": s.description, "fmu": s.fmu.name,
               "stop_time": s.stop_time, "step": s.step, "paper": s.paper,
               "invariants": s.invariants, "variants": []}
    runs = {}
    # the variants' progress where there are several (each run's own bar is over its time)
    with Progress(f"run {s.name}", len(s.variants), unit="variant",
                  enabled=progress and len(s.variants) > 1) as shown:
        for variant in s.variants:
            if variant.name in refused:
                summary["variants"].append(_refused_entry(s, variant, refused[variant.name]))
                (out / "summary.json").write_text(json.dumps(summary, indent=2))
                shown.finished(variant.name, "not run (refused)")
                continue
            shown.running(variant.name)
            result, entry = run_variant(s, variant, progress)
            if result is not None:
                write_csv(result, out / f"{variant.name}.csv")
                runs[variant.name] = result
            summary["variants"].append(entry)
            (out / "summary.json").write_text(json.dumps(summary, indent=2))  # kept if later
            shown.finished(variant.name, f"{_outcome(entry)} (CPU {entry['cpu_time']:.2f} s)")
    from ..extras import MissingExtra

    try:
        from . import plots
    except MissingExtra as exc:  # the CSV files and the summary are written; say why no PNG
        print(f"{s.name}: no plots: {exc}")
        return summary
    if not runs:
        return summary
    units = plots.variable_units(s.fmu)
    violations = annotation.read(s.fmu)["violations"]
    import fmpy

    variables = fmpy.read_model_description(str(s.fmu)).modelVariables  # read once here
    shown = plots.labelled(runs, _settings(variables, summary["variants"]))  # legend names
    if any(name in r.dtype.names for r in runs.values() for name in violations):
        plots.violation_plot(shown, violations, out / "violation.png", s.name, units)
    if s.invariants:
        plots.invariant_plot(shown, s.invariants, out / "invariants.png", s.name, units)
    for plot in s.plots:
        title = plot.get("title", f"{s.name}: {plot['name']}")
        if "x" in plot:
            plots.path_plot(shown, list(zip(plot["x"], plot["y"])), out / f"{plot['name']}.png",
                            title=title, units=units)
        else:
            plots.output_plot(shown, plot["outputs"], out / f"{plot['name']}.png",
                              title=title, log=plot.get("log", False), units=units)
    drawn = {n for plot in s.plots for n in plot.get("outputs", [])}
    energies = [n for n in plots.energy_outputs(runs, units) if n not in drawn]
    if energies and "energy" not in {plot["name"] for plot in s.plots}:
        plots.output_plot(shown, energies, out / "energy.png", title=f"{s.name}: energy",
                          units=units)
    # an invariant held at a fixed value (the four-bar's f1 = 0.6) is a constraint, not motion
    held = {n for n, target in s.invariants.items() if target != "initial"}
    coordinates = plots.motion_variables(runs, units, violations,
                                         exclude={v.name for v in variables
                                                  if v.causality == "input"} | held)
    plots.motion_plot(shown, coordinates, _applied_inputs(s, runs), out / "motion.png",
                      s.name, units)
    return summary


#: what a figure's legend says of each variant's run, beside its name
LEGEND_SETTINGS = ("method", "integrator", "rtol")


def _settings(variables, entries: list[dict]) -> dict[str, dict]:
    """variant -> the method, integrator and rtol it ran with: its own values, else the
    FMU's start values (``variables``: its model description's)."""
    defaults = {v.name: v.start for v in variables if v.name in LEGEND_SETTINGS}
    return {e["variant"]: {k: (e.get("parameters") or {}).get(k, defaults.get(k))
                           for k in LEGEND_SETTINGS if k in defaults} for e in entries}


def _applied_inputs(s: Scenario, runs: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each input the scene applies as the FMU held it over the communication steps of the
    longest run: {name: (step edges, value held over each step)}. Where the scene's
    `outputs` name the input its recorded column says it (the row at the end of a step holds
    the value of that step); else it is the scene's table at each step's start, which is
    what fmpy set."""
    longest = max(runs.values(), key=len)
    edges = longest["time"]
    applied = {}
    if len(edges) < 2:
        return applied
    for name, spec in s.inputs.items():
        if name in longest.dtype.names:
            held = longest[name][1:]
        else:
            table_time, table_values = input_table(s, name, spec)
            held = np.interp(edges[:-1], table_time, table_values)
        applied[name] = (edges, held)
    return applied
