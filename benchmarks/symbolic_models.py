"""What symbolic models cost: derivation, cached rebuilds, instantiation, right-hand sides.

    .venv/bin/python -m benchmarks.symbolic_models

1. per model file in models/: `cvfmu build` with an empty cache (derive and generate), then
   the same build again from the cache (no derivation): their difference is the derivation;
2. one FMU instantiation through fmpy (instantiate, initialize, free), everything cached;
3. the generated four-bar's right-hand side against the hand-written one (same method,
   same state), and the fused dynamics() call alone.

Wall-clock times of whole builds (sympy's import included) and process times of this process
for the rest; shared machines are noisy: read the ratios of one run.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

from benchmarks.timing import Runs, Stopwatch, repeat

ROOT = Path(__file__).resolve().parent.parent
MODELS = sorted((ROOT / "models").glob("*.py"))


def build_times(dest: Path, cache: Path) -> dict[str, tuple[float, float]]:
    env = {**os.environ, "CVFMU_CACHE": str(cache)}
    times = {}
    for model in MODELS:
        runs = repeat(lambda: subprocess.run(  # first: empty cache; second: from the cache
            [sys.executable, "-m", "cvfmu.cli", "build", str(model), "--dest", str(dest)],
            check=True, env=env, capture_output=True), times=2, children=True)
        times[model.stem] = tuple(runs.wall)
    return times


def instantiation_time(fmu: Path, repeats: int = 5) -> tuple[float, float]:
    """(the first instantiation in this process, the best of the next ``repeats``)."""
    md = fmpy.read_model_description(str(fmu))
    folder = fmpy.extract(str(fmu))
    runs = Runs()
    for _ in range(1 + repeats):
        with Stopwatch() as watch:
            slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="i")
            slave.instantiate()
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            slave.exitInitializationMode()
        runs.add(watch.cpu, watch.wall)
        slave.terminate()
        slave.freeInstance()
    return runs.wall[0], min(runs.wall[1:])


def rhs_times() -> dict[str, tuple[float, float]]:
    from cvfmu.mechanisms import FourBar
    from cvfmu.engine.methods import make_method
    from cvfmu.symbolic import compile_model

    generated, _ = compile_model(ROOT / "models" / "fourbar.py")
    y = np.array([1.0, 0.2, -1.0, -0.1, 0.05, -0.1])
    out = {}
    for label, mech in (("hand-written", FourBar()), ("generated", generated())):
        method = make_method("reimpose", mech)
        w = mech.input_start()
        n = 20000
        rhs = repeat(lambda: method.rhs(0.0, y, w), times=3, number=n).best_wall
        dyn = repeat(lambda: mech.dynamics(0.0, y[:3], y[3:], w), times=3, number=n).best_wall
        out[label] = (rhs, dyn)
    return out


def main():
    with tempfile.TemporaryDirectory() as tmp:
        dest, cache = Path(tmp) / "fmus", Path(tmp) / "cache"
        print("1. cvfmu build MODEL.py: first build (derive + generate) and again from the cache")
        times = build_times(dest, cache)
        for name, (first, cached) in times.items():
            print(f"   {name:14s} first {first:6.2f} s   cached {cached:6.2f} s")
        print("2. one FMU instantiation through fmpy (instantiate + initialize): the first "
              "in this process, then the best of 5")
        for fmu in sorted(dest.glob("*.fmu")):
            first, best = instantiation_time(fmu)
            print(f"   {fmu.stem:14s} first {first * 1e3:7.1f} ms   then {best * 1e3:5.1f} ms")
    print("3. four-bar right-hand side (reimpose), best of 3 x 20000 calls")
    rhs = rhs_times()
    for label, (r, d) in rhs.items():
        print(f"   {label:13s} rhs {r * 1e6:6.2f} us   dynamics() {d * 1e6:6.2f} us")
    ratio = rhs["generated"][0] / rhs["hand-written"][0]
    print(f"   generated / hand-written rhs: {ratio:.2f} (aim <= 1.0)")


if __name__ == "__main__":
    main()
