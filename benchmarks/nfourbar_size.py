"""What the N four-bar (IFToMM A02) costs against its size N, native and Python FMU, in one run.

    .venv/bin/python -m benchmarks.nfourbar_size [--sizes N ...] [--all] [--python-max N]
        [--t-end T] [--limit S]

Sizes: by default N = 1 2 5 10 20 40 80 (a few minutes), with --all also 160 and 320 (the
build of N = 320 alone takes minutes), or the list given with --sizes. The native FMU is measured
at every size, the Python FMU at the sizes up to --python-max (default 20; 0 leaves it out: its
steps cost seconds from N = 40 on).

For each N and kind: the FMU built from models/benchmarks/nfourbar.py's `nfourbar(N)` with an
empty derivation cache (a fresh $CVFMU_CACHE per N and kind: derivation, code printing and,
native, compilation; timed as wall time and as CPU time of this process and the compiler's),
then T seconds of the benchmark's motion (default 2 s) through fmpy in a worker process: DOP853,
rtol 1e-10, atol 1e-12, method reimpose with position projection, 0.01 s communication grid;
its CPU time (time.process_time of the worker, instantiation included), accepted steps and
right-hand-side calls, so CPU per accepted step and per rhs, and the energy drift. The motion
passes a flat position (cranks horizontal, where the constraint Jacobian loses N ranks) at
t ~ 0.73 s and again later; the run says which it passed (from the reference of
tests/references/nfourbar.py). A run is stopped at --limit seconds of CPU (default 120): the
steps so far are what is measured and "t reached" says how far it got.

The fitted exponent p of cost ~ N^p over N >= 10 (CPU per accepted step, per rhs, build CPU),
per kind. Process times on a shared machine: read the exponents of one run.
"""
from __future__ import annotations

import argparse
import importlib.util
import multiprocessing
import os
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.timing import Stopwatch
from tests.references.nfourbar import b0_history

ROOT = Path(__file__).resolve().parent.parent

MAKER = ROOT / "models" / "benchmarks" / "nfourbar.py"
DEFAULT = [1, 2, 5, 10, 20, 40, 80]
ALL = DEFAULT + [160, 320]


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def build(N: int, dest: Path, native: bool) -> tuple[Path, float, float]:
    """(the FMU, wall s, CPU s of this process and the compiler's)"""
    os.environ["CVFMU_CACHE"] = str(dest / "cache")
    watch = Stopwatch(children=True)  # the compiler's CPU too
    if native:
        from cvfmu.native.build import build_native_fmu

        fmu = build_native_fmu(maker()(N), dest)
    else:
        from cvfmu.fmi.build import build_model_fmu

        fmu = build_model_fmu(maker()(N), dest)
    return fmu, watch.wall, watch.cpu


def _run(fmu: str, t_end: float, limit: float, queue) -> None:
    import fmpy

    watch = Stopwatch()

    def step_finished(t, recorder):
        return watch.cpu < limit

    r = fmpy.simulate_fmu(fmu, stop_time=t_end, output_interval=0.01,
                          start_values={"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12,
                                        "method": "reimpose", "project_positions": True},
                          output=["xB0", "energy", "n_steps", "n_rhs"],
                          step_finished=step_finished)
    queue.put({"cpu": watch.cpu, "t": float(r["time"][-1]),
               "steps": int(r["n_steps"][-1]), "rhs": int(r["n_rhs"][-1]),
               "energy_drift": float(np.max(np.abs(r["energy"] - r["energy"][0])))})


def run(fmu: Path, t_end: float, limit: float) -> dict:
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    worker = ctx.Process(target=_run, args=(str(fmu), t_end, limit, queue))
    worker.start()
    out = queue.get()
    worker.join()
    return out


def flat_positions(N: int, t_end: float) -> np.ndarray:
    """The times in [0, t_end] where the cranks are horizontal (yB0 changes sign)."""
    t = np.linspace(0.0, t_end, round(t_end / 1e-3) + 1)
    _, y, _, _ = b0_history(t, N)
    k = np.nonzero(np.sign(y[1:]) != np.sign(y[:-1]))[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def exponent(rows, key) -> float:
    N = np.array([r["N"] for r in rows], dtype=float)
    y = np.array([r[key] for r in rows])
    return float(np.polyfit(np.log(N), np.log(y), 1)[0]) if len(rows) > 1 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", type=int, default=None,
                    help=f"the sizes N (default {' '.join(map(str, DEFAULT))})")
    ap.add_argument("--all", action="store_true", help=f"N = {' '.join(map(str, ALL))}")
    ap.add_argument("--python-max", type=int, default=20,
                    help="the Python FMU up to this N (default 20; 0: native only)")
    ap.add_argument("--t-end", type=float, default=2.0, help="seconds of motion (default 2)")
    ap.add_argument("--limit", type=float, default=120.0,
                    help="CPU seconds per run before it is stopped (default 120)")
    args = ap.parse_args()
    sizes = args.sizes or (ALL if args.all else DEFAULT)
    for N in sorted({min(sizes), max(sizes)}):  # where the runs' flat positions are
        print(f"N = {N}: flat positions in {args.t_end:g} s of motion at t = "
              f"{', '.join(f'{t:.3f}' for t in flat_positions(N, args.t_end)) or 'none'} s")
    rows = []
    print(f"{'N':>4} {'q':>5} {'FMU':>6} {'build s':>8} {'b. CPU s':>8} {'t reached':>9} "
          f"{'flats':>5} {'steps':>6} {'rhs':>7} {'CPU s':>8} {'CPU/step us':>12} "
          f"{'CPU/rhs us':>11} {'|dE| J':>9}", flush=True)
    with tempfile.TemporaryDirectory(prefix="nfourbar_size_") as tmp:
        for N in sizes:
            for native in (True, False):
                if not native and N > args.python_max:
                    continue
                kind = "native" if native else "Python"
                fmu, built, built_cpu = build(N, Path(tmp) / f"{kind}{N}", native)
                r = run(fmu, args.t_end, args.limit)
                r.update(N=N, kind=kind, build=built, build_cpu=built_cpu,
                         per_step=r["cpu"] / max(r["steps"], 1),
                         per_rhs=r["cpu"] / max(r["rhs"], 1),
                         flats=int(np.sum(flat_positions(N, args.t_end) <= r["t"])))
                rows.append(r)
                print(f"{N:>4} {4 * N + 1:>5} {kind:>6} {built:8.1f} {built_cpu:8.1f} "
                      f"{r['t']:9.3f} {r['flats']:>5} {r['steps']:6d} {r['rhs']:7d} "
                      f"{r['cpu']:8.3f} {r['per_step'] * 1e6:12.0f} {r['per_rhs'] * 1e6:11.1f} "
                      f"{r['energy_drift']:9.1e}", flush=True)
    for kind in ("native", "Python"):
        big = [r for r in rows if r["kind"] == kind and r["N"] >= 10]
        if len(big) > 1:
            print(f"{kind}: fitted exponents over N = {', '.join(str(r['N']) for r in big)}: "
                  f"CPU per accepted step ~ N^{exponent(big, 'per_step'):.2f}, per rhs ~ "
                  f"N^{exponent(big, 'per_rhs'):.2f}, build CPU ~ "
                  f"N^{exponent(big, 'build_cpu'):.2f}")


if __name__ == "__main__":
    main()
