"""FMI cross-check artifacts for the built FMUs (the modelica/fmi-cross-check rules).

Per FMU, in ``DIR/2.0/cs/<platform>/cvfmu/<version>/<Model>/``:

* ``<Model>.fmu``;
* ``<Model>_in.csv`` where the FMU has inputs: every input at its start value, stepped by
  10 % of max(1, |start|) over one communication step at mid-time (a ramp, so times stay
  strictly increasing);
* ``<Model>_ref.csv``: fmpy's result with that input, time first, then at most ten Real
  outputs in model-description order (the diagnostics n_*, max_*, projection_energy left
  out), comma-separated with quoted headers equal to the model description's names (fmpy's
  ``write_csv``);
* ``<Model>_ref.opt``: StartTime, StopTime, StepSize, RelTol (the FMU's DefaultExperiment,
  cut at 10 s; where the motion ends early, as the beam's, at the first communication point
  after its end event);
* ``ReadMe.md``: what the FMU is, how the files were made and what a host needs.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..version import __version__

PLATFORM = "linux64"
MAX_SIGNALS = 10
MAX_STOP = 10.0
DIAGNOSTICS = ("n_", "max_", "projection_energy", "t_event")


def reference_signals(md) -> list[str]:
    """The Real outputs the reference records (at most ten, diagnostics left out)."""
    names = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"
             and not v.name.startswith(DIAGNOSTICS)]
    return names[:MAX_SIGNALS]


def input_signal(md, start: float, stop: float, step: float) -> np.ndarray | None:
    """The input trajectory of ``<Model>_in.csv`` (None if the FMU has no inputs)."""
    inputs = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    if not inputs:
        return None
    mid = start + step * round((stop - start) / step / 2)
    times = [start, mid, mid + step, stop]
    rows = []
    for t in times:
        row = [t]
        for v in inputs:
            base = float(v.start or 0.0)
            row.append(base + (0.1 * max(1.0, abs(base)) if t > mid else 0.0))
        rows.append(tuple(row))
    dtype = [("time", float)] + [(v.name, float) for v in inputs]
    return np.array(rows, dtype=dtype)


def write_cross_check(fmu: Path, dest: Path) -> Path:
    """Write the cross-check folder of one FMU under ``dest``; returns the folder."""
    import fmpy
    from fmpy.util import write_csv

    fmu = Path(fmu)
    md = fmpy.read_model_description(str(fmu))
    model = md.modelName
    folder = Path(dest) / "2.0" / "cs" / PLATFORM / "cvfmu" / __version__ / model
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy2(fmu, folder / f"{model}.fmu")
    exp = md.defaultExperiment
    start, step = float(exp.startTime or 0.0), float(exp.stepSize)
    stop = min(float(exp.stopTime), start + MAX_STOP)
    rtol = next((float(v.start) for v in md.modelVariables if v.name == "rtol"), 1e-6)
    signal = input_signal(md, start, stop, step)
    names = reference_signals(md)
    result = fmpy.simulate_fmu(str(fmu), start_time=start, stop_time=stop, output_interval=step,
                               input=signal, output=names)
    if len(result) > 1 and result["time"][-1] == result["time"][-2]:
        result = result[:-1]  # fmpy repeats the last row when a step is discarded (end event)
        stop = float(result["time"][-1])
        if signal is not None:
            signal = input_signal(md, start, stop, step)
    if signal is not None:
        write_csv(folder / f"{model}_in.csv", signal)
    write_csv(folder / f"{model}_ref.csv", result)
    (folder / f"{model}_ref.opt").write_text(
        f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\nRelTol, {rtol!r}\n")
    inputs = (f"`{model}_in.csv` steps {', '.join(signal.dtype.names[1:])} by 10 % of "
              f"max(1, |start|) at t = {signal['time'][1]!r} s." if signal is not None
              else "The FMU has no inputs.")
    (folder / "ReadMe.md").write_text(f"""# {model}

{md.description or model} — an FMI {md.fmiVersion} co-simulation FMU exported by cvfmu
{__version__} with pythonfmu. After every integration step it removes the violated velocity
constraints and imposes them again, so the speeds stay on the constraint manifold.

The reference `{model}_ref.csv` was computed with fmpy {fmpy.__version__} from t = {start!r} s
to {stop!r} s with a communication step of {step!r} s and the FMU's default parameters
(integrator tolerance rtol = {rtol!r}). {inputs}

The FMU runs Python code: the host needs a Python 3 with numpy and scipy. A Python host
(fmpy, libcosimpy, ecospy) provides it; a C/C++ host must preload libpython and set
PYTHONPATH (`cvfmu host-env` prints both) and should call the library's
`finalizePythonInterpreter()` after freeing the last instance, before it exits.
""")
    return folder


def write_all(fmus: list[Path], dest: Path) -> list[Path]:
    return [write_cross_check(f, dest) for f in fmus]
