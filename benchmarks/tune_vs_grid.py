"""`cvfmu tune` against the exhaustive grid over the same space, in one run.

For each scene of scenarios/tune/ (or those named): `cvfmu tune --cost rhs`, then every
method x integrator of its [tune] table at rtol from the range's loosest to its tightest in
half-decades (1e-4, 3.16e-5, ..., 1e-13), each point a study run (the same runner, cache and
reference). The cheapest grid point that meets every target is compared with the pick:
cost (RHS evaluations, and the single-run CPU time of each, which is noisy), and the runs
each needed. Writes results/tune_vs_grid/<scene>.json and prints a Markdown table.

    python benchmarks/tune_vs_grid.py [SCENE.toml ...] [--fmus DIR] [--results DIR]
        [--workers N]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from cvfmu.scenes import study, tune

ROOT = Path(__file__).resolve().parent.parent


def grid(path, results: Path, fmu_dir, workers) -> tuple[list[dict], list]:
    """Every point of the half-decade grid of a scene's [tune] space, run."""
    s, spec, space = tune.load(path, fmu_dir)
    loose, tight = (-math.log10(r) for r in space["rtols"])
    rtols = [float(f"{10.0 ** -x:.3g}")
             for x in np.arange(loose, tight + 1e-9, 0.5)]
    rows = [study.point(s, spec, m, i, r) for m in space["methods"]
            for i in space["integrators"] for r in rtols]
    with study.Points(results / "tune_vs_grid" / s.name / "runs",
                      results / "study" / "references", workers) as pool:
        return pool.run(rows), space["targets"]


def compare(path, results: Path, fmu_dir, workers) -> dict:
    summary = tune.run_tune(path, results, fmu_dir, cost_kind="rhs", workers=workers)
    rows, targets = grid(path, results, fmu_dir, workers)
    meeting = [r for r in rows if tune.meets(r, targets)]
    entry = {"scene": summary["scene"], "targets": summary["targets"],
             "tune_runs": summary["runs"], "grid_runs": len(rows)}
    if meeting:
        cheapest = min(meeting, key=lambda r: r["n_rhs"])
        v = cheapest["start_values"]
        entry["grid"] = {"method": v["method"], "integrator": v["integrator"],
                         "rtol": v["rtol"], "n_rhs": cheapest["n_rhs"],
                         "cpu_time": cheapest["cpu_time"]}
    pick = summary.get("pick")
    if pick:
        entry["tune"] = {"method": pick["method"], "integrator": pick["integrator"],
                         "rtol": pick["rtol"], "n_rhs": pick["n_rhs"],
                         "cpu_time": pick["cpu_time"],
                         "proved": pick["proof"]["meets"],
                         "looser": pick["looser"] if isinstance(pick["looser"], str)
                         else {"rtol": pick["looser"]["rtol"],
                               "misses": pick["looser"]["misses"]}}
    else:
        entry["tune"] = {"unreachable": summary["unreachable"]}
    if pick and meeting:
        entry["cost_ratio"] = pick["n_rhs"] / entry["grid"]["n_rhs"]
        entry["cpu_ratio_single_runs"] = pick["cpu_time"] / entry["grid"]["cpu_time"]
    out = results / "tune_vs_grid"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{summary['scene']}.json").write_text(json.dumps(entry, indent=2))
    return entry


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=sorted(
        str(p) for p in (ROOT / "scenarios" / "tune").glob("*.toml")))
    parser.add_argument("--fmus", default="fmus")
    parser.add_argument("--results", default="results")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    print("| scene | targets | tune pick | RHS | grid's cheapest | RHS | RHS ratio | CPU ratio "
          "(one run each) | runs tune / grid |\n|---|---|---|---|---|---|---|---|---|")
    worse = 0
    for path in args.scenes:
        e = compare(path, Path(args.results), args.fmus, args.workers)
        t, g = e["tune"], e.get("grid")
        pick = (f"{t['method']}/{t['integrator']} {t['rtol']:.3g}" if "rtol" in t
                else "out of reach")
        cheapest = f"{g['method']}/{g['integrator']} {g['rtol']:.3g}" if g else "none meets"
        ratio = e.get("cost_ratio", math.nan)
        worse += ratio > 1.1
        print(f"| {e['scene']} | {', '.join(e['targets'])} | {pick} | "
              f"{t.get('n_rhs', '')} | {cheapest} | {g['n_rhs'] if g else ''} | "
              f"{ratio:.3f} | {e.get('cpu_ratio_single_runs', math.nan):.2f} | "
              f"{e['tune_runs']} / {e['grid_runs']} |")
        sys.stdout.flush()
    return 1 if worse else 0


if __name__ == "__main__":
    sys.exit(main())
