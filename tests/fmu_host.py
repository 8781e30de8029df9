"""A small fmpy-based host for tests that step an FMU call by call."""
from __future__ import annotations

import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
from fmpy.fmi2 import calloc, free


class Host:
    """One instantiated FMU with its log; values by variable name."""

    def __init__(self, path, instance="instance", start_values=()):
        self.md = fmpy.read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.log = []
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=fmpy.extract(str(path)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.t = 0.0
        if start_values is not None:
            self.initialize(dict(start_values))

    def initialize(self, start_values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in start_values.items():
            self.set(name, value)
        self.fmu.exitInitializationMode()

    def _log(self, env, instance, status, category, message):
        self.log.append((status, message.decode(errors="replace")))

    def set(self, name, value):
        v = self.vars[name]
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                  "Boolean": self.fmu.setBoolean, "String": self.fmu.setString}[v.type]
        setter([v.valueReference], [value])

    def get(self, *names):
        out = []
        for name in names:
            v = self.vars[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean}[v.type]
            out.append(getter([v.valueReference])[0])
        return out

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def step_until_refused(self, h, count):
        """Up to ``count`` steps of ``h``; a refused step ends the run (where that is allowed:
        the caller asserts on what the log says)."""
        for _ in range(count):
            try:
                self.step(h)
            except Exception:  # noqa: BLE001 - fmpy raises for the refused step
                return

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


#: a script that runs an FMU through fmpy.simulate_fmu with its defaults (no debug logging)
#: for 1 s; argv: the FMU, the start values as a Python literal ("torque" becomes a step to that
#: value at 0.5 s). It prints how the run ended: "returned <rows> <last time> <n_refused>" or
#: "raised <status> <message>"
DEFAULT_RUN = """
import sys, numpy as np, fmpy
start = eval(sys.argv[2])
signal = None
if "torque" in start:
    signal = np.array([(0.0, 0.0), (0.5, start.pop("torque")), (1.0, 0.0)],
                      dtype=[("time", float), ("torque", float)])
try:
    r = fmpy.simulate_fmu(sys.argv[1], stop_time=1.0, start_values=start, input=signal)
    print("returned", len(r), r["time"][-1], r["n_refused"][-1])
except fmpy.fmi1.FMICallException as exc:
    print("raised", exc.status, exc)
"""


def run_with_fmpy_defaults(fmu, start: dict):
    """:data:`DEFAULT_RUN` of ``fmu`` in a fresh process: the finished process (its stdout,
    stderr and return code), so that a crash of the host shows."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", DEFAULT_RUN, str(fmu),
                           repr(start).replace("nan", "float('nan')")],
                          capture_output=True, text=True, timeout=300)
