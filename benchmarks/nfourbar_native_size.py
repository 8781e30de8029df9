"""What the native N four-bar (IFToMM A02) costs against its size, in one run.

    .venv/bin/python benchmarks/nfourbar_native_size.py [--t-end T] [--limit S] [N ...]
        (default N: 1 2 5 10 20 40 80 160 320, T = 2 s)

For each N: the native FMU built from models/benchmarks/nfourbar.py's `nfourbar(N)` with an
empty derivation cache (a fresh $CVFMU_CACHE per N: derivation, C printing and compilation,
timed as wall time and
as CPU time of this process and the compiler's), then T seconds of the benchmark's motion through fmpy (DOP853, rtol 1e-10,
atol 1e-12, position projection; the first flat position is at t ~ 0.7 s) in a worker
process: its CPU time, accepted steps and rhs calls, so CPU per accepted step and per rhs. A
run is stopped at --limit seconds of CPU (the steps so far are what is measured). The fitted
exponent p of CPU per accepted step ~ N^p over N >= 10. Process times on a shared machine:
read the exponents of one run.
"""
from __future__ import annotations

import argparse
import importlib.util
import multiprocessing
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
MAKER = ROOT / "models" / "benchmarks" / "nfourbar.py"


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def _cpu() -> float:
    own, children = (resource.getrusage(w) for w in (resource.RUSAGE_SELF,
                                                      resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def build(N: int, dest: Path) -> tuple[Path, float, float]:
    """(the FMU, wall s, CPU s of this process and the compiler's)"""
    from cvfmu.native.build import build_native_fmu

    os.environ["CVFMU_CACHE"] = str(dest / "cache")
    started, cpu = time.perf_counter(), _cpu()
    fmu = build_native_fmu(maker()(N), dest)
    return fmu, time.perf_counter() - started, _cpu() - cpu


def _run(fmu: str, t_end: float, limit: float, queue) -> None:
    import fmpy

    started = time.process_time()
    last = {}

    def step_finished(t, recorder):
        last["t"] = t
        return time.process_time() - started < limit

    r = fmpy.simulate_fmu(fmu, stop_time=t_end, output_interval=0.01,
                          start_values={"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12,
                                        "project_positions": True},
                          output=["xB0", "energy", "n_steps", "n_rhs"],
                          step_finished=step_finished)
    queue.put({"cpu": time.process_time() - started, "t": float(r["time"][-1]),
               "steps": int(r["n_steps"][-1]), "rhs": int(r["n_rhs"][-1]),
               "energy_drift": float(np.max(np.abs(r["energy"] - r["energy"][0])))})


def run(fmu: Path, t_end: float, limit: float) -> dict:
    queue = multiprocessing.get_context("spawn").Queue()
    worker = multiprocessing.get_context("spawn").Process(
        target=_run, args=(str(fmu), t_end, limit, queue))
    worker.start()
    out = queue.get()
    worker.join()
    return out


def exponent(rows, key) -> float:
    N = np.array([r["N"] for r in rows], dtype=float)
    y = np.array([r[key] for r in rows])
    return float(np.polyfit(np.log(N), np.log(y), 1)[0]) if len(rows) > 1 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sizes", nargs="*", type=int, default=[1, 2, 5, 10, 20, 40, 80, 160, 320])
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--limit", type=float, default=120.0, help="CPU seconds per run")
    args = ap.parse_args()
    rows = []
    print(f"{'N':>4} {'n':>5} {'build s':>8} {'b. CPU s':>8} {'t reached':>9} {'steps':>6} {'rhs':>7} "
          f"{'CPU s':>8} {'CPU/step us':>12} {'CPU/rhs us':>11} {'|dE| J':>9}", flush=True)
    with tempfile.TemporaryDirectory(prefix="nfourbar_native_") as tmp:
        for N in args.sizes:
            dest = Path(tmp) / f"N{N}"
            fmu, built, built_cpu = build(N, dest)
            r = run(fmu, args.t_end, args.limit)
            r.update(N=N, build=built, build_cpu=built_cpu, per_step=r["cpu"] / max(r["steps"], 1),
                     per_rhs=r["cpu"] / max(r["rhs"], 1))
            rows.append(r)
            print(f"{N:>4} {4 * N + 1:>5} {built:8.1f} {built_cpu:8.1f} {r['t']:9.3f} {r['steps']:6d} "
                  f"{r['rhs']:7d} {r['cpu']:8.3f} {r['per_step'] * 1e6:12.0f} "
                  f"{r['per_rhs'] * 1e6:11.1f} {r['energy_drift']:9.1e}", flush=True)
    big = [r for r in rows if r["N"] >= 10]
    if len(big) > 1:
        print(f"fitted exponents over N >= 10: CPU per accepted step ~ "
              f"N^{exponent(big, 'per_step'):.2f}, per rhs ~ N^{exponent(big, 'per_rhs'):.2f}, "
              f"build CPU ~ N^{exponent(big, 'build_cpu'):.2f}")


if __name__ == "__main__":
    main()
