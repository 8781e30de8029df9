"""What the N four-bar (IFToMM A02) costs against its size, in one run.

    .venv/bin/python benchmarks/nfourbar_size.py [N ...]     (default 1 2 5 10 20 40)

For each N: the model made and derived (or, once cached, made and loaded: `model s`), then
2 s of the benchmark's motion
(DOP853, rtol 1e-10, position projection) through cvfmu.simulate: CPU per accepted step and
per simulated second, and the imposition alone (one MassMetric and impose at a state of the
run) per call; the fitted exponent p of cost ~ N^p over the sizes measured. Process times of
this process; a shared machine is noisy: read the exponents of one run.
"""
from __future__ import annotations

import importlib.util
import sys
import time
import timeit
from pathlib import Path

import numpy as np

import cvfmu
from cvfmu.engine.methods import MassMetric, impose
from cvfmu.symbolic import compile_model

MAKER = Path(__file__).resolve().parent.parent / "models" / "benchmarks" / "nfourbar.py"


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def measure(N: int, t_end: float = 2.0) -> dict:
    started = time.process_time()
    cls, _ = compile_model(maker()(N))
    derive = time.process_time() - started
    r = cvfmu.simulate(cls, t_end, integrator="DOP853", rtol=1e-10, atol=1e-12,
                       project_positions=True, outputs=["xB0"])
    mech = cls()
    q = np.array([s.start for s in mech.coordinates])
    u = np.array([s.start for s in mech.speeds])
    w = mech.input_start()
    q, u = mech.consistent_start(q, u, w)
    G, g = mech.constraints(0.0, q, w)
    M = mech.mass_matrix(0.0, q, w)
    n = 200
    imposition = min(timeit.repeat(lambda: impose(M, G, g, u, MassMetric(M, G)), number=n,
                                   repeat=3)) / n
    return {"N": N, "derive": derive, "steps": r.info["n_steps"],
            "per_step": r.info["cpu_time"] / r.info["n_steps"],
            "per_second": r.info["cpu_time"] / t_end, "imposition": imposition}


def exponent(rows, key) -> float:
    N = np.array([r["N"] for r in rows], dtype=float)
    y = np.array([r[key] for r in rows])
    return float(np.polyfit(np.log(N), np.log(y), 1)[0]) if len(rows) > 1 else float("nan")


def main(sizes):
    rows = []
    print(f"{'N':>4} {'model s':>9} {'steps':>6} {'CPU/step us':>12} {'CPU/s s':>9} "
          f"{'imposition us':>14}")
    for N in sizes:
        r = measure(N)
        rows.append(r)
        print(f"{N:>4} {r['derive']:9.2f} {r['steps']:6d} {r['per_step'] * 1e6:12.0f} "
              f"{r['per_second']:9.3f} {r['imposition'] * 1e6:14.0f}", flush=True)
    big = [r for r in rows if r["N"] >= 5] or rows
    print(f"fitted exponents over N >= 5: CPU per step ~ N^{exponent(big, 'per_step'):.2f}, "
          f"per simulated second ~ N^{exponent(big, 'per_second'):.2f}, imposition alone ~ "
          f"N^{exponent(big, 'imposition'):.2f}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [1, 2, 5, 10, 20, 40])
