"""The field's benchmarks in one table: per benchmark and method, the accuracy reached against
the benchmark's reference, CPU time, steps, max |G u - g| and the energy drift.

Reads the runs of `cvfmu run scenarios/benchmarks/*.toml --results results` (make bench runs
them first: each variant of a scene is one FMU run through fmpy) and holds each against its
reference from tests/references/:

* Andrews: q(0.03) against the numpy index-1 reference (good to 6e-14) and, as mescd, against
  the test set's published values (good to about 1.5e-9);
* CarAxis: q(3) against the test set's 21-digit reference, and its mescd;
* Pendulum (A01): the largest position error over the 2000 s against the elliptic-function
  closed form (IFToMM's high-precision class asks for 1e-3);
* NFourBar (A02, N = 40): the largest error of B0 over 20 s against the branch's reduction;
* Bricard (A04): the joint point P3 against the same mechanism with its redundant row left
  out, at rtol 1e-12 (no published history exists);
* Bicycle: no trajectory reference (its eigenvalues are checked in tests/symbolic/test_bicycle.py).

Writes results/benchmarks/field.md and field.csv and prints the table.

    python -m benchmarks.field_table [--results results]
"""
from __future__ import annotations

import argparse
import csv
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np

from tests.references import andrews as reference_andrews
from tests.references import caraxis as reference_caraxis
from tests.references import nfourbar as reference_nfourbar
from tests.references import pendulum as reference_pendulum

ROOT = Path(__file__).resolve().parent.parent

CARAXIS = {k: reference_caraxis.REFERENCE[k] for k in reference_caraxis.POSITIONS}
ANDREWS = ["beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"]


def _mescd(y, y_ref, ratio):
    worst = float(np.max(np.abs(np.asarray(y) - y_ref) / (ratio + np.abs(y_ref))))
    return -math.log10(worst) if worst > 0 else math.inf


def andrews(r, params):
    q = np.array([r[n][-1] for n in ANDREWS])
    q_ref, _ = reference_andrews.reference()
    digits = _mescd(q, reference_andrews.TEST_SET_Q, params["atol"] / params["rtol"])
    return f"max abs q(0.03) error {np.max(np.abs(q - q_ref)):.1e}, mescd {digits:.1f}"


def caraxis(r, params):
    q = np.array([r[n][-1] for n in CARAXIS])
    ref = np.array(list(CARAXIS.values()))
    digits = _mescd(q, ref, params["atol"] / params["rtol"])
    return f"max abs q(3) error {np.max(np.abs(q - ref)):.1e}, mescd {digits:.1f}"


def pendulum(r, params):
    x, y = reference_pendulum.position(r["time"])
    return f"max position error {np.max(np.hypot(r['x'] - x, r['y'] - y)):.1e} m"


def nfourbar(r, params):
    x, y, _, _ = reference_nfourbar.b0_history(r["time"], N=40)
    return f"max B0 error {np.max(np.hypot(r['xB0'] - x, r['yB0'] - y)):.1e} m"


_BRICARD_REFERENCE = {}


def bricard(r, params):
    if "ref" not in _BRICARD_REFERENCE:
        import cvfmu
        from cvfmu.symbolic import compile_model

        spec = importlib.util.spec_from_file_location(
            "bricard_maker", ROOT / "models" / "benchmarks" / "bricard.py")
        maker = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(maker)
        cls, _ = compile_model(maker.bricard(redundant=False))
        _BRICARD_REFERENCE["ref"] = cvfmu.simulate(
            cls, 10.0, method="reimpose", integrator="DOP853", rtol=1e-12, atol=1e-14,
            output_interval=float(r["time"][1] - r["time"][0]), project_positions=True)
    ref = _BRICARD_REFERENCE["ref"]
    n = min(len(ref), len(r))
    err = max(np.max(np.abs(r[k][:n] - ref[k][:n])) for k in ("xP3", "yP3", "zP3"))
    return f"max P3 error {err:.1e} m (vs the four-row model)"


def bicycle(r, params):
    return "(eigenvalues: tests/symbolic/test_bicycle.py)"


ACCURACY = {"andrews": andrews, "caraxis": caraxis, "pendulum": pendulum,
            "nfourbar": nfourbar, "bricard": bricard, "bicycle": bicycle}
#: where the energy is not an invariant, and why
NO_ENERGY = {"caraxis": "n/a (the moving constraint does work)"}


def read_csv(path: Path) -> np.ndarray:
    with open(path) as f:
        rows = list(csv.reader(f))
    names = rows[0]
    return np.array([tuple(float(x) for x in row) for row in rows[1:]],
                    dtype=[(n, float) for n in names])


def method_of(params):
    method = params.get("method", "reimpose")
    return method + (" + positions" if params.get("project_positions") else "")


def table(results: Path) -> list[dict]:
    entries = []
    for scene, accuracy in ACCURACY.items():
        summary_path = results / scene / "summary.json"
        if not summary_path.exists():
            entries.append({"benchmark": scene, "variant": "-", "status": "not run"})
            continue
        summary = json.loads(summary_path.read_text())
        for v in summary["variants"]:
            expected = v["status"] != "ok" and v.get("as_expected")  # the scene's expect_failure
            entry = {"benchmark": scene, "variant": v["variant"],
                     "method": method_of(v["parameters"]),
                     "status": v["status"] + (" (as expected)" if expected else "")}
            csv_path = results / scene / f"{v['variant']}.csv"
            if v["status"] == "ok" and csv_path.exists():
                r = read_csv(csv_path)
                energy = (NO_ENERGY[scene] if scene in NO_ENERGY else
                          f"{np.max(np.abs(r['energy'] - r['energy'][0])):.1e} J")
                entry.update(accuracy=accuracy(r, v["parameters"]),
                             cpu_s=f"{v['cpu_time']:.2f}", steps=int(r["n_steps"][-1]),
                             max_residual=f"{r['max_residual'][-1]:.1e}",
                             energy_drift=energy)
            else:
                entry["accuracy"] = v.get("message", "")[:80]
            entries.append(entry)
    return entries


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", default="results", type=Path)
    args = parser.parse_args(argv)
    entries = table(args.results)
    columns = ["benchmark", "variant", "method", "status", "accuracy", "cpu_s", "steps",
               "max_residual", "energy_drift"]
    out = args.results / "benchmarks"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "field.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(entries)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(e.get(c, "")) for c in columns) + " |" for e in entries]
    (out / "field.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    # a scene not run (the N four-bar where no native FMU was built) is listed; a failed variant
    # fails, unless its scene expects that failure
    return 0 if all(e["status"] in ("ok", "not run", "failed (as expected)")
                    for e in entries) else 1


if __name__ == "__main__":
    sys.exit(main())
