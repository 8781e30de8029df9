"""`cvfmu tune` against the exhaustive grid over the same space, in one run.

For each scene of scenarios/tune/ (or those named): `cvfmu tune --cost rhs`, then every
method x integrator of its [tune] table (the FMU's choices where the table names none) at
rtol from the range's loosest to its tightest in half-decades (1e-4, 3.16e-5, ..., 1e-13),
each point a study run (the same runner, cache and reference). The cheapest grid point that
meets every target is compared with the pick: cost (RHS evaluations, and the single-run CPU
time of each, which is noisy), and the runs each needed. With `--cost cpu` the tuning and
the grid both cost CPU time as the median of `--repeats` runs of each point (every grid
point run that often). Writes results/tune_vs_grid/<scene>.json and prints a Markdown table.

    python -m benchmarks.tune_vs_grid [SCENE.toml ...] [--fmus DIR] [--results DIR]
        [--workers N] [--cost rhs|cpu] [--repeats N]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import statistics

import numpy as np

from cvfmu.scenes import study, tune

from benchmarks.timing import Runs

ROOT = Path(__file__).resolve().parent.parent


def grid(path, results: Path, fmu_dir, workers, repeats: int = 1) -> tuple[list[dict], list]:
    """Every point of the half-decade grid of a scene's [tune] space, run (``repeats``
    times: each row's ``cpu_time`` is then the median)."""
    s, spec, space = tune.load(path, fmu_dir)
    loose, tight = (-math.log10(r) for r in space["rtols"])
    rtols = [float(f"{10.0 ** -x:.3g}")
             for x in np.arange(loose, tight + 1e-9, 0.5)]
    rows = [study.point(s, spec, m, i, r) for m in space["methods"]
            for i in space["integrators"] for r in rtols]
    copies = [dict(r, repeat=i, key=study._key([r["key"], i])) for r in rows
              for i in range(1, repeats)]  # the copies tune's --cost cpu makes of a pick
    with study.Points(results / "tune_vs_grid" / s.name / "runs",
                      results / "study" / "references", workers) as pool:
        done = pool.run(rows)
        again = pool.run(copies) if copies else []
    for k, r in enumerate(done):
        runs = Runs(cpu=[r["cpu_time"]] + [a["cpu_time"] for a in again[k * (repeats - 1):
                                                                       (k + 1) * (repeats - 1)]])
        r["cpu_time"] = runs.median  # each run's CPU as the study runner measured it
        r["cpu_spread"] = (max(runs.cpu) - runs.best) / r["cpu_time"] if r["cpu_time"] else 0
    return done, space["targets"]


def compare(path, results: Path, fmu_dir, workers, cost_kind="rhs", repeats=1) -> dict:
    summary = tune.run_tune(path, results, fmu_dir, cost_kind=cost_kind, workers=workers,
                            repeats=repeats)
    rows, targets = grid(path, results, fmu_dir, workers,
                         repeats if cost_kind == "cpu" else 1)
    meeting = [r for r in rows if tune.meets(r, targets)]
    entry = {"scene": summary["scene"], "targets": summary["targets"], "cost": cost_kind,
             "repeats": repeats, "tune_runs": summary["runs"], "grid_runs": len(rows)}
    key = "n_rhs" if cost_kind == "rhs" else "cpu_time"
    if meeting:
        cheapest = min(meeting, key=lambda r: r[key])
        v = cheapest["start_values"]
        entry["grid"] = {"method": v["method"], "integrator": v["integrator"],
                         "rtol": v["rtol"], "n_rhs": cheapest["n_rhs"],
                         "cpu_time": cheapest["cpu_time"], "cost": cheapest[key]}
        if cost_kind == "cpu":  # the noise: how far apart the repeats of a point are
            entry["grid"]["cpu_spread"] = cheapest["cpu_spread"]
            entry["grid_median_cpu_spread"] = statistics.median(
                r["cpu_spread"] for r in rows if r.get("status") == "ok")
    pick = summary.get("pick")
    if pick:
        entry["tune"] = {"method": pick["method"], "integrator": pick["integrator"],
                         "rtol": pick["rtol"], "n_rhs": pick["n_rhs"], "cost": pick["cost"],
                         "cpu_time": pick["cpu_time"],
                         "proved": pick["proof"]["meets"],
                         "looser": pick["looser"] if isinstance(pick["looser"], str)
                         else {"rtol": pick["looser"]["rtol"],
                               "misses": pick["looser"]["misses"]}}
    else:
        entry["tune"] = {"unreachable": summary["unreachable"]}
    if pick and meeting:
        entry["cost_ratio"] = pick["cost"] / entry["grid"]["cost"]
        if cost_kind == "rhs":
            entry["cpu_ratio_single_runs"] = pick["cpu_time"] / entry["grid"]["cpu_time"]
    out = results / "tune_vs_grid"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{summary['scene']}-{cost_kind}.json").write_text(json.dumps(entry, indent=2))
    return entry


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=sorted(
        str(p) for p in (ROOT / "scenarios" / "tune").glob("*.toml")))
    parser.add_argument("--fmus", default="fmus")
    parser.add_argument("--results", default="results")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--cost", choices=("rhs", "cpu"), default="rhs")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    cost = "RHS" if args.cost == "rhs" else f"CPU [s] (median of {args.repeats})"
    print(f"| scene | targets | tune pick | {cost} | grid's cheapest | {cost} | ratio | CPU ratio "
          "(one run each) | runs tune / grid |\n|---|---|---|---|---|---|---|---|---|")
    worse = 0
    for path in args.scenes:
        e = compare(path, Path(args.results), args.fmus, args.workers, args.cost,
                    args.repeats if args.cost == "cpu" else 1)
        t, g = e["tune"], e.get("grid")
        pick = (f"{t['method']}/{t['integrator']} {t['rtol']:.3g}" if "rtol" in t
                else "out of reach")
        cheapest = f"{g['method']}/{g['integrator']} {g['rtol']:.3g}" if g else "none meets"
        ratio = e.get("cost_ratio", math.nan)
        worse += ratio > 1.1
        print(f"| {e['scene']} | {', '.join(e['targets'])} | {pick} | "
              f"{t.get('cost', math.nan):.6g} | {cheapest} | {g['cost'] if g else math.nan:.6g} | "
              f"{ratio:.3f} | {e.get('cpu_ratio_single_runs', math.nan):.2f} | "
              f"{e['tune_runs']} / {e['grid_runs']} |")
        sys.stdout.flush()
    return 1 if worse else 0


if __name__ == "__main__":
    sys.exit(main())
