"""A golden dump of native results, to check a runtime change bit for bit.

    python benchmarks/native_golden.py dump OUT.npz     # build, run, store every array
    python benchmarks/native_golden.py compare A.npz B.npz

``dump`` builds the native FMUs of a few models (FMI 2.0 and 3.0, into a temporary folder;
the derivations come from ``$CVFMU_CACHE``, or /tmp/cvfmu-golden-cache, so that repeated
dumps derive once), runs each through fmpy for every native integrator x method (and
``project_positions`` on and off with the methods that read it) on a short run,
and runs the ctypes pendulum harness (tests/native_harness) for every integrator x method;
every output array and counter goes into OUT.npz, one entry per run and variable. A run
that is refused stores its message instead. ``compare`` says whether the two dumps hold the
same entries, identical to the byte, and lists those that differ.
"""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
#: name, model file (or a callable making the model), rename, stop time, start values
CASES = [
    ("Pendulum", MODELS / "benchmarks" / "pendulum.py", None, 2.0, {}),
    ("FourBar", MODELS / "fourbar.py", "FourBar", 2.0, {"torque": 0.02}),
    ("SliderCrank", MODELS / "slider_crank.py", None, 1.0, {"torque": 0.5}),
    ("TricycleSym", MODELS / "tricycle.py", None, 1.0, {}),
    ("Andrews", MODELS / "benchmarks" / "andrews.py", None, 0.005, {}),
    ("NFourBar8", "nfourbar", None, 0.5, {}),  # 33 speeds: the sparse path
]
NFOURBAR_N = 8
TOLERANCES = {"rtol": 1e-7, "atol": 1e-9}


def _model(source, name):
    if source == "nfourbar":
        import importlib.util

        spec = importlib.util.spec_from_file_location(
            "nfourbar", MODELS / "benchmarks" / "nfourbar.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        model = module.nfourbar(NFOURBAR_N)
        model.name = name
        return model
    return source


def _fmu_runs(out: dict, tmp: Path) -> None:
    from fmpy import extract, read_model_description, simulate_fmu

    from cvfmu.native.build import NATIVE_INTEGRATORS, NATIVE_METHODS, build_native_fmu

    for name, source, rename, stop, start in CASES:
        for fmi in (2, 3):
            fmu = build_native_fmu(_model(source, name), tmp / f"fmi{fmi}", name=rename,
                                   fmi_version=fmi)
            unzipped = extract(str(fmu), str(tmp / f"{name}{fmi}"))
            md = read_model_description(unzipped)
            names = [v.name for v in md.modelVariables if v.causality == "output"]
            for integrator in NATIVE_INTEGRATORS:
                for method in NATIVE_METHODS:
                    for project in ((False, True) if method != "none"
                                    else (False,)):
                        key = f"fmi{fmi}/{name}/{integrator}/{method}/pp{int(project)}"
                        values = dict(start, integrator=integrator, method=method,
                                      project_positions=project, **TOLERANCES)
                        if method == "baumgarte":
                            values.update({v.name: 5.0 for v in md.modelVariables
                                           if re.fullmatch(r"(alpha|beta)\d+", v.name)})
                        try:
                            result = simulate_fmu(unzipped, model_description=md,
                                                  stop_time=stop, output_interval=stop / 40,
                                                  start_values=values, output=names)
                        except Exception as exc:  # noqa: BLE001 - a refusal is a result too
                            out[key + "/error"] = np.array(str(exc))
                            continue
                        for field in result.dtype.names:
                            out[f"{key}/{field}"] = np.ascontiguousarray(result[field])
            print(f"{name} FMI {fmi}: done", flush=True)


def _harness_runs(out: dict, tmp: Path) -> None:
    sys.path.insert(0, str(ROOT / "tests" / "native_harness"))
    import native

    harness = ROOT / "tests" / "native_harness"
    lib = native.Library(native.build(harness / "pendulum_model.c", tmp), "pendulum_model")
    methods = {"none": {}, "reimpose": {}, "reimpose+project": {"project_positions": True},
               "baumgarte": {"alpha": 10.0, "beta": 10.0}}
    for integrator in native.INTEGRATORS:
        for method, extra in methods.items():
            key = f"harness/{integrator}/{method}"
            sim = native.NativeSimulation(lib, p=[1.0, 9.81, 1.0], q0=[1.0, 0.0],
                                          u0=[0.0, 0.0], method=method.split("+")[0],
                                          integrator=integrator, rtol=1e-9, atol=1e-11,
                                          coordinate_names=["x", "y"],
                                          speed_names=["vx", "vy"], **extra)
            rows = []
            for k in range(1, 31):
                sim.advance_to(0.1 * k)
                c = sim.counters()
                rows.append([sim.t, *sim.q, *sim.u, *sim.violation()[0], *sim.outputs(),
                             c["n_steps"], c["n_rhs"], c["max_abs_V"], c["max_residual"],
                             c["projection_energy"], c["h"]])
            out[key] = np.array(rows)
            out[key + "/state"] = sim.get_state()
    print("harness: done", flush=True)


def dump(path: str) -> None:
    os.environ.setdefault("CVFMU_CACHE", "/tmp/cvfmu-golden-cache")
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="cvfmu_golden_") as tmp:
        _harness_runs(out, Path(tmp))
        _fmu_runs(out, Path(tmp))
    np.savez(path, **out)
    print(f"{path}: {len(out)} arrays")


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    only = sorted(set(a.files) ^ set(b.files))
    differ = [k for k in sorted(set(a.files) & set(b.files))
              if a[k].dtype != b[k].dtype or a[k].shape != b[k].shape
              or a[k].tobytes() != b[k].tobytes()]
    for k in only:
        print(f"only in {'A' if k in a.files else 'B'}: {k}")
    for k in differ:
        print(f"differs: {k}")
    if only or differ:
        print(f"NOT identical: {len(differ)} differ, {len(only)} in one dump only "
              f"(of {len(set(a.files) | set(b.files))})")
        return 1
    print(f"identical to the byte: {len(a.files)} arrays")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "dump":
        dump(sys.argv[2])
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
