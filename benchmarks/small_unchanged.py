"""Small systems unchanged by the sparse path: the FMUs of this code against those of a base
revision (the code before the sparse path, e08eb19 by default), built and run side by side.

    .venv/bin/python -m benchmarks.small_unchanged [--base REV] [--pairs 7]

Each version's FMUs are built by that version's own `cvfmu build` (its src/ on PYTHONPATH,
an empty derivation cache each) from the model files of this checkout:

1. Answers, through fmpy on the same grid, compared output by output (the largest absolute
   difference; the issue asks for 1e-10):
   * the four-bar parallelogram through its flat positions (scenarios/hard/parallelogram.toml's
     parameters, reimpose with position projection, 30 s on a 0.01 s grid): the built-in
     Python FourBar and the native FourBar of models/fourbar.py;
   * the N four-bar (models/benchmarks/nfourbar.py) at N = 2 and 5, 3 s through the first
     flat position (DOP853, rtol 1e-10, atol 1e-12, reimpose, project_positions): native and
     Python FMUs; and the difference of each from the one-DOF reduction
     (tests/references/nfourbar.py);
   * Bricard's mechanism with its redundant row (models/benchmarks/bricard.py, 2 s, its
     defaults): native and Python;
   * the benchmark bicycle's lean and steer eigenvalues at 5 m/s, measured from perturbations
     of the Python FMU as tests/symbolic/test_bicycle.py measures them.
2. Cost: the paper's four-bar over 1000 s with the setting of benchmarks/native_speed.py
   (DOP853, rtol 1e-9, atol 1e-11, project_positions, 10 s communication step), native and
   Python FMU, the two versions run in turn (A B, B A, ...: benchmarks.timing.side_by_side)
   in fresh processes, CPU of each run (process time of the worker: instantiation and
   simulation); the ratio this / base is the median of the pairs (the issue's bound: 1.05).

Process times on a shared machine: read the ratios of one run.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.timing import side_by_side

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable
TIGHT = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12, "method": "reimpose",
         "project_positions": True}
PARALLELOGRAM = {"lA": 0.2, "lB": 0.4, "lC": 0.2, "lD": 0.4, "q1_0": 1.0471975511965976,
                 "q2_0": 0.0, "q3_0": 4.1887902047863905, "u1_0": 1.0, "method": "reimpose",
                 "project_positions": True}
FOURBAR_1000 = {"integrator": "DOP853", "rtol": 1e-9, "atol": 1e-11, "project_positions": True}

NFOURBAR_FILE = """from importlib.util import module_from_spec, spec_from_file_location

_spec = spec_from_file_location("nfourbar_maker", {maker!r})
_maker = module_from_spec(_spec)
_spec.loader.exec_module(_maker)
model = _maker.nfourbar({N})
"""


def checkout(rev: str, into: Path) -> Path:
    """src/ of revision ``rev`` (git archive), for its own `cvfmu build`."""
    archive = into / "src.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev,
                    "src"], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def build(src: Path, dest: Path, args: list[str]) -> None:
    env = {**os.environ, "PYTHONPATH": str(src), "CVFMU_CACHE": str(dest / "cache")}
    subprocess.run([PYTHON, "-m", "cvfmu.cli", "build", *args, "--dest", str(dest)], env=env,
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL)


def build_all(src: Path, dest: Path, models: Path) -> dict[str, Path]:
    """The FMUs both versions are compared on: "<native|python> <case>" -> FMU."""
    build(src, dest / "python", [])  # the built-in Python FMUs (FourBar)
    fmus = {"python FourBar": dest / "python" / "FourBar.fmu"}
    build(src, dest / "native", ["--native", str(ROOT / "models" / "fourbar.py"),
                                 "--name", "FourBar"])
    fmus["native FourBar"] = dest / "native" / "FourBar.fmu"
    cases = {"NFourBar2": models / "nfourbar2.py", "NFourBar5": models / "nfourbar5.py",
             "Bricard": ROOT / "models" / "benchmarks" / "bricard.py"}
    for case, file in cases.items():  # one folder each: both N four-bars are NFourBar.fmu
        for kind, flags in (("native", ["--native"]), ("python", [])):
            build(src, dest / kind / case, [*flags, str(file)])
            fmus[f"{kind} {case}"] = next((dest / kind / case).glob("*.fmu"))
    build(src, dest / "python" / "bicycle", [str(ROOT / "models" / "benchmarks" / "bicycle.py")])
    fmus["python bicycle"] = next((dest / "python" / "bicycle").glob("*.fmu"))
    return fmus


def run(fmu: Path, stop: float, grid: float, start: dict, outputs: list[str]) -> dict:
    import fmpy

    r = fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=grid, start_values=start,
                          output=outputs)
    return {name: np.asarray(r[name]) for name in ["time", *outputs]}


def difference(a: dict, b: dict) -> float:
    return max(float(np.max(np.abs(a[k] - b[k]))) for k in a)


def answers(base: dict, this: dict) -> list[tuple[str, float, str]]:
    import fmpy

    from tests.references import nfourbar as reference_nfourbar
    from tests.symbolic.test_bicycle import measured_modes

    rows = []
    for kind in ("python", "native"):
        key = f"{kind} FourBar"
        a, b = (run(v[key], 30.0, 0.01, PARALLELOGRAM, ["q1", "q2", "q3", "u1", "KE"])
                for v in (base, this))
        rows.append((f"parallelogram, {kind}", difference(a, b),
                     f"max |q2| {np.max(np.abs(b['q2'])):.1e}"))
        for N in (2, 5):
            key = f"{kind} NFourBar{N}"
            a, b = (run(v[key], 3.0, 0.01, TIGHT, ["xB0", "yB0", "energy"])
                    for v in (base, this))
            x, y, _, _ = reference_nfourbar.b0_history(b["time"], N)
            rows.append((f"NFourBar N = {N}, {kind}", difference(a, b),
                         f"B0 vs reduction {np.max(np.hypot(b['xB0'] - x, b['yB0'] - y)):.1e} m"))
        key = f"{kind} Bricard"
        md = fmpy.read_model_description(str(this[key]))
        outputs = [v.name for v in md.modelVariables if v.causality == "output"
                   and v.type == "Real"]
        a, b = (run(v[key], 2.0, 0.01, {}, outputs) for v in (base, this))
        rows.append((f"Bricard, {kind}", difference(a, b), f"{len(outputs)} outputs"))
    key = "python bicycle"
    ma, mb = measured_modes(str(base[key]), 5.0), measured_modes(str(this[key]), 5.0)
    rows.append(("bicycle eigenvalues at 5 m/s", max(abs(ma[k] - mb[k]) for k in ma),
                 ", ".join(f"{k} {mb[k]:.10f}" for k in mb)))
    return rows


def timed_run(fmu: Path) -> float:
    """CPU seconds of the four-bar's 1000 s in a fresh process."""
    code = ("import fmpy, json\n"
            "from benchmarks.timing import Stopwatch\n"
            "watch = Stopwatch()\n"
            f"fmpy.simulate_fmu({str(fmu)!r}, stop_time=1000.0, output_interval=10.0, "
            f"start_values={FOURBAR_1000!r}, output=['q1', 'KE'])\n"
            "print(json.dumps(watch.cpu))\n")
    out = subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT)  # the root: benchmarks.timing
    return float(out.stdout.strip().splitlines()[-1])


def cost(base: dict, this: dict, pairs: int) -> list[tuple[str, float, float, float]]:
    rows = []
    for key in ("native FourBar", "python FourBar"):
        runs = side_by_side(lambda: timed_run(this[key]), lambda: timed_run(base[key]), pairs,
                            reported=True)
        rows.append((key, runs.a.median, runs.b.median, runs.ratio))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="e08eb19", help="the revision compared against")
    parser.add_argument("--pairs", type=int, default=7, help="timed runs of each version")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="small_unchanged_") as tmp:
        tmp = Path(tmp)
        models = tmp / "models"
        models.mkdir()
        for N in (2, 5):
            (models / f"nfourbar{N}.py").write_text(NFOURBAR_FILE.format(
                maker=str(ROOT / "models" / "benchmarks" / "nfourbar.py"), N=N))
        (tmp / "base").mkdir()
        print(f"building the FMUs of {args.base} and of this checkout ...", flush=True)
        base = build_all(checkout(args.base, tmp / "base"), tmp / "base" / "fmus", models)
        this = build_all(ROOT / "src", tmp / "this" / "fmus", models)
        print(f"\nanswers: this code against {args.base} (largest absolute difference of any "
              f"recorded output; the issue's bound 1e-10)")
        result = {"base": args.base, "answers": [], "cost": []}
        for name, diff, note in answers(base, this):
            print(f"  {name:34s} {diff:9.2e}   {note}")
            result["answers"].append({"case": name, "difference": diff, "note": note})
        print(f"\nfour-bar 1000 s ({FOURBAR_1000}, 10 s communication step), CPU medians of "
              f"{args.pairs} pairs:")
        for name, a_time, b_time, ratio in cost(base, this, args.pairs):
            print(f"  {name:16s} this {a_time:.3f} s, {args.base} {b_time:.3f} s, ratio "
                  f"{ratio:.3f} (bound 1.05)")
            result["cost"].append({"fmu": name, "this": a_time, "base": b_time, "ratio": ratio})
    out = ROOT / "results" / "benchmarks"
    out.mkdir(parents=True, exist_ok=True)
    (out / "small_unchanged.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
