"""Run a chain (:mod:`cvfmu.chains.ssp`) in one of three co-simulation engines.

* ``fmpy``: a fixed-step master on fmpy's FMU2Slave. fmpy's own ``simulate_ssp`` ignores
  the SSD's parameter bindings and fails on an unconnected input, so cvfmu steps the FMUs
  itself; it reads the SSD with fmpy's reader and does what libcosim does.
* ``libcosim``: libcosimpy's ``CosimExecution.from_ssp_file``, which applies the bindings.
* ``ecos``: ecospy's ``EcosSimulation(ssp_path=...)``, initialized with the parameter set
  the bindings name.

All three use the same scheme, so they give the same numbers: the bindings are set in
initialization mode; after every FMU has left it, every connection is transferred once
(so inputs start from the outputs' initial values); then each communication
step steps every FMU from the same time with the inputs of the previous step (Jacobi) and
transfers every connection afterwards. Results hold every Real output of every component
after each step, named ``<component>.<variable>``.
"""
from __future__ import annotations

import ctypes
import dataclasses
import importlib.metadata
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .ssp import Chain
from ..errors import EngineError, StepFailure


@dataclasses.dataclass
class ChainResult:
    engine: str
    time: np.ndarray
    values: dict[str, np.ndarray]
    cpu_time: float
    status: str = "ok"                 # "ok" or the failure, naming component and time

    def __getitem__(self, name):
        return self.values[name]

    def write_csv(self, path: Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = ["time", *self.values]
        data = np.column_stack([self.time, *self.values.values()]) if len(self.time) else \
            np.zeros((0, len(names)))
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="",
                   fmt="%.17g")
        return path


def steps_of(chain: Chain, step: float | None, stop: float | None) -> tuple[float, int]:
    """(communication step, number of steps) with checks that name the .ssp."""
    step = step if step is not None else chain.step
    if step is None:
        raise EngineError(f"{chain.path}: no communication step: add an osp:FixedStepAlgorithm "
                          f"baseStepSize to the DefaultExperiment or pass --step")
    if not (math.isfinite(step) and step > 0):
        raise EngineError(f"{chain.path}: the communication step must be positive, got {step!r}")
    stop = chain.stop_time if stop is None else stop
    span = stop - chain.start_time
    n = round(span / step)
    if n < 1 or abs(n * step - span) > 1e-9 * max(1.0, abs(span)):
        raise EngineError(f"{chain.path}: stop time {stop!r} s is not start time "
                          f"{chain.start_time!r} s plus a whole number of steps of {step!r} s")
    return step, n


def run(chain: Chain, engine: str, step: float | None = None,
        stop: float | None = None, also: list[tuple[str, str]] = ()) -> ChainResult:
    """Run ``chain`` in ``engine``; a failed step ends the run with what was recorded.
    ``also``: (element, variable) pairs recorded besides the Real outputs, of any type
    (a component's counters, engine fmpy only)."""
    if engine not in ENGINES:
        raise EngineError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if also and engine != "fmpy":
        raise EngineError(f"engine {engine} records Real outputs only; {list(also)} need "
                          f"engine fmpy")
    h, n = steps_of(chain, step, stop)
    recorded = chain.recorded() + [p for p in also if p not in chain.recorded()]
    rows, times = [], []
    started = time.process_time()
    status = "ok"
    try:
        for t, row in ENGINES[engine](chain, h, n, recorded):
            times.append(t)
            rows.append(row)
    except StepFailure as exc:
        status = str(exc)
    data = np.array(rows).reshape(len(rows), len(recorded))
    values = {f"{e}.{v}": data[:, k] for k, (e, v) in enumerate(recorded)}
    return ChainResult(engine, np.array(times), values, time.process_time() - started, status)


def run_and_record(chain: Chain, engines: list[str], results: Path, step: float | None = None,
                   stop: float | None = None, report=print) -> dict:
    """Run a chain in each engine; write ``<results>/chains/<name>/<engine>.csv``, a plot of
    the connected signals and ``summary.json`` (status, steps, CPU, the engines' largest
    difference). ``report`` gets one line per engine and per comparison."""
    import json

    from ..scenes.plots import chain_plot

    folder = Path(results) / "chains" / chain.name
    runs, summary = {}, {"chain": chain.name, "ssp": str(chain.path), "engines": {},
                         "differences": {}}
    for engine in engines:
        try:
            result = run(chain, engine, step=step, stop=stop)
        except EngineError as exc:
            summary["engines"][engine] = {"status": str(exc)}
            report(f"{chain.name}/{engine}: {exc}")
            continue
        csv = result.write_csv(folder / f"{engine}.csv")
        runs[engine] = result
        summary["engines"][engine] = {"status": result.status, "steps": len(result.time),
                                      "cpu_time": result.cpu_time,
                                      "final": {k: float(v[-1]) for k, v in result.values.items()
                                                if len(v)}}
        report(f"{chain.name}/{engine}: {result.status} ({len(result.time)} steps, CPU "
               f"{result.cpu_time:.2f} s) -> {csv}")
    names = list(runs)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            if len(runs[a].time) == len(runs[b].time) and len(runs[a].time):
                gap = max(float(np.max(np.abs(runs[a][k] - runs[b][k])))
                          for k in runs[a].values)
                summary["differences"][f"{a}/{b}"] = gap
                report(f"{chain.name}: {a} and {b} differ by at most {gap:.3g}")
    if runs:
        signals = list(dict.fromkeys(".".join(c.start) for c in chain.connections))
        units = {f"{c.name}.{v.name}": v.unit or (v.declaredType.unit if v.declaredType
                                                   else None) or ""
                 for c in chain.components.values() for v in c.model.modelVariables}
        chain_plot(runs, signals, folder / "signals.png", chain.name, units)
    (folder / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


# -- fmpy: cvfmu's master ---------------------------------------------------------------------
def _run_fmpy(chain, h, n, recorded):
    import fmpy
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE,
                           fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE, free)

    messages = {}  # instance name -> the FMU's last warning or error

    def logger(env, instance, status, category, message):
        if status >= 1:
            messages[instance.decode()] = message.decode(errors="replace")

    callbacks = fmi2CallbackFunctions()  # kept alive while the FMUs live
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slaves = {}
    unzipped = tempfile.TemporaryDirectory(prefix="cvfmu_fmpy_")
    try:
        for comp in chain.components.values():
            folder = fmpy.extract(str(comp.fmu), Path(unzipped.name) / comp.name)
            slave = FMU2Slave(guid=comp.model.guid, unzipDirectory=folder,
                              modelIdentifier=comp.model.coSimulation.modelIdentifier,
                              instanceName=comp.name)
            slave.instantiate(callbacks=callbacks, loggingOn=True)
            slaves[comp.name] = slave
            slave.setupExperiment(startTime=chain.start_time)
            slave.enterInitializationMode()
            for name, value in comp.bindings.items():
                _fmpy_set(slave, comp.variables[name], value)

        def variable(element, name):
            return chain.components[element].variables[name]

        def transfer():  # read every output first, then set the inputs (Jacobi)
            values = [_fmpy_get(slaves[c.start[0]], variable(*c.start))
                      for c in chain.connections]
            for c, value in zip(chain.connections, values):
                _fmpy_set(slaves[c.end[0]], variable(*c.end), value)

        for slave in slaves.values():
            slave.exitInitializationMode()
        transfer()
        refs = [(slaves[e], chain.components[e].variables[v]) for e, v in recorded]
        for k in range(n):
            t = chain.start_time + k * h
            for name, slave in slaves.items():
                try:
                    slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                except FMICallException as exc:
                    said = f"; {name} says: {messages[name]}" if name in messages else ""
                    raise StepFailure(f"engine fmpy: {name}.doStep at t = {t!r} s failed "
                                      f"({exc}){said}; the run ends at t = {t!r} s") from None
            transfer()
            yield chain.start_time + (k + 1) * h, [_fmpy_get(s, v) for s, v in refs]
    finally:
        for slave in slaves.values():
            try:
                slave.terminate()
            except Exception:  # a slave that failed a step may refuse to terminate
                pass
            slave.freeInstance()
        unzipped.cleanup()


def _fmpy_set(slave, variable, value):
    setter = {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean,
              "String": slave.setString}[variable.type]
    setter([variable.valueReference], [value])


def _fmpy_get(slave, variable):
    getter = {"Real": slave.getReal, "Integer": slave.getInteger,
              "Boolean": slave.getBoolean, "String": slave.getString}[variable.type]
    return getter([variable.valueReference])[0]


# -- libcosim ---------------------------------------------------------------------------------
def _run_libcosim(chain, h, n, recorded):
    try:
        from ..extras import require

        require("libcosimpy", "chains", "engine libcosim")
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        raise EngineError("engine libcosim needs libcosimpy (pip install libcosimpy)") from None
    log_output_level(CosimLogLevel.WARNING)
    step_ns = round(h * 1e9)
    if abs(step_ns - h * 1e9) > 1e-3:
        raise EngineError(f"{chain.path}: libcosim counts time in whole nanoseconds; the "
                          f"step {h!r} s is not one")
    execution = CosimExecution.from_ssp_file(ssp_path=str(Path(chain.path).resolve()),
                                             step_size=step_ns)
    if execution is None:
        raise EngineError(f"{chain.path}: libcosim could not load the chain")
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    references = {e: {x.name.decode(): x.reference for x in execution.slave_variables(i)}
                  for e, i in index.items()}
    refs = {}
    for e, v in recorded:
        refs.setdefault(e, []).append(references[e][v])
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    for k in range(n):
        if not execution.step():
            from libcosimpy._internal import get_last_error_message
            raise StepFailure(f"engine libcosim: the step from t = {chain.start_time + k * h!r} s "
                              f"failed ({get_last_error_message().strip()}); the run ends there")
        row = []
        for e in refs:
            row += observer.last_real_values(index[e], refs[e])
        yield chain.start_time + (k + 1) * h, row


# -- ecos -------------------------------------------------------------------------------------
def _load_ecos():
    """Import ecospy; its library needs libtbb.so.12, which the tbb wheel installs into the
    environment's lib folder: load that first so the dynamic loader finds it by name."""
    if "ecospy" not in sys.modules:
        try:
            files = importlib.metadata.distribution("tbb").locate_file
            library = next(p for p in importlib.metadata.files("tbb")
                           if p.name == "libtbb.so.12")
            ctypes.CDLL(str(files(library)), mode=ctypes.RTLD_GLOBAL)
        except (importlib.metadata.PackageNotFoundError, StopIteration, OSError):
            pass  # let ecospy report what is missing
    try:
        import ecospy
    except (ImportError, OSError) as exc:
        raise EngineError(f"engine ecos needs ecospy and tbb (pip install 'cvfmu[chains]'): "
                          f"{exc}") from None
    return ecospy


def _run_ecos(chain, h, n, recorded):
    ecospy = _load_ecos()
    ecospy.EcosLib.set_log_level("warn")
    sim = ecospy.EcosSimulation(ssp_path=str(Path(chain.path).resolve()), step_size=h)
    try:
        if not sim.init(start_time=chain.start_time, parameter_set=chain.parameter_set):
            raise EngineError(f"{chain.path}: ecos could not initialize the chain: "
                              f"{ecospy.EcosLib.get_last_error()}")
        names = [f"{e}::{v}" for e, v in recorded]
        # ecos goes on after an FMU discards a step; cvfmu's FMUs count refusals in an output
        watched = [c.name for c in chain.components.values() if "n_refused" in c.variables]
        for k in range(n):
            t = sim.step(1)
            expected = chain.start_time + (k + 1) * h
            if not math.isclose(t, expected, rel_tol=1e-9, abs_tol=1e-12):
                raise StepFailure(f"engine ecos: the step from t = {expected - h!r} s failed "
                                  f"({ecospy.EcosLib.get_last_error()}); the run ends there")
            refused = [c for c in watched if sim.get_integer(f"{c}::n_refused") > 0]
            if refused:
                raise StepFailure(f"engine ecos: {', '.join(refused)} refused the step from "
                                  f"t = {expected - h!r} s (ecos does not stop on a discarded "
                                  f"step; n_refused > 0); the run ends there")
            # ecos adds the step to its clock; report the exact grid the others use
            yield expected, [sim.get_real(name) for name in names]
    finally:
        sim.terminate()
        sim.free()


#: the engines by name: each runs a chain and yields (time, recorded values) per step
ENGINES = {"fmpy": _run_fmpy, "libcosim": _run_libcosim, "ecos": _run_ecos}
