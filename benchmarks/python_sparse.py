"""What one right-hand side and one imposition of the Python runtime cost, against the size of
the N four-bar (IFToMM A02), and 2 s of its motion; the four-bar (models/fourbar.py, dense) for
comparison.

    .venv/bin/python -m benchmarks.python_sparse [N ...]     (default 9 20 40)

Per N: CPU per rhs (Method.rhs of reimpose, at the start), per post_step (the imposition
with position projection) and the 2 s run of the benchmark (DOP853, rtol 1e-10, atol 1e-12,
reimpose with project_positions) through the engine's Simulation. Process times of this
process, the best of a few repeats; a shared machine is noisy. The thread count of the BLAS
is whatever the environment sets (OPENBLAS_NUM_THREADS and the like).

Measured on the shared 2-core machine (issue 21; default environment unless said), CPU per rhs:
fourbar 35 us before and after; A02 N = 9 / 20 / 40: dense 420-2550 / 1030-5550 /
27700-42000 us (OpenBLAS's threads; with OPENBLAS_NUM_THREADS=1: 128 / 327 / 1293 us), sparse
345-441 / 395-657 / 527-611 us. 2 s of N = 40: 858 s CPU dense, 9.8 s sparse.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

from cvfmu.engine.simulation import Simulation
from cvfmu.symbolic import compile_model, load_model_file

from benchmarks.timing import repeat

ROOT = Path(__file__).resolve().parent.parent
MAKER = ROOT / "models" / "benchmarks" / "nfourbar.py"
RUN = dict(method="reimpose", integrator="DOP853", rtol=1e-10, atol=1e-12,
           project_positions=True)


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def per_call(f, number):
    return repeat(f, times=5, number=number).best


def measure(cls, label, t_end=2.0, run=True):
    sim = Simulation(cls(), outputs=["time"], **RUN)
    method, y, w = sim.method, sim.y.copy(), sim.w
    rhs = per_call(lambda: method.rhs(0.0, y, w), 200)
    post = per_call(lambda: method.post_step(0.0, y, w), 50)
    text = f"{label:>10} n={sim.method.n:4d}  rhs {rhs * 1e6:9.1f} us  post_step {post * 1e6:9.1f} us"
    if run:
        sim.advance_to(t_end)
        text += (f"  {t_end:g} s: {sim.cpu_time:7.2f} s CPU, {sim.n_steps} steps, "
                 f"{sim.n_rhs} rhs")
    print(text, flush=True)


def main(sizes):
    measure(compile_model(load_model_file(ROOT / "models" / "fourbar.py"))[0], "fourbar",
            run=False)
    for N in sizes:
        measure(compile_model(maker()(N))[0], f"N={N}")


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [9, 20, 40])
