"""IFToMM A02 (the N four-bar) at N = 40 for 20 s: cvfmu's native FMU against MuJoCo, side by
side in one run.

    .venv/bin/python benchmarks/nfourbar_peers.py [--N 40] [--t-end 20] [--python]

1. cvfmu: the native FMU of models/benchmarks/nfourbar.py's nfourbar(N), built with an empty
   derivation cache (its build time printed), through fmpy.simulate_fmu: DOP853, rtol 1e-10,
   atol 1e-12, method reimpose with project_positions, 0.01 s output grid; CPU of the run
   (instantiation included), accepted steps, rhs calls; the error of the tip B0 against the
   one-DOF reduction (tests/reference_nfourbar.py) over the grid, the energy drift.
   With --python also the Python FMU of the same model over the same run.
2. MuJoCo (RK4, 1 ms, the loops closed by stiff `connect` equalities: solref timeconst 2 ms,
   MuJoCo's safe floor of two time steps, solimp at its ceiling 0.9999): the same mechanism in
   joint coordinates (each coupler a child of the crank at its left end, its right end
   connected to the next crank's tip), from the same start (cranks vertical, a' = -1 rad/s),
   no contacts, no damping or armature; B0 sampled every 0.01 s against the same reference.

Ratio: cvfmu CPU / MuJoCo CPU (the issue's aim: <= 0.1, at most 0.3). Process times of this
process and of the FMU run's worker on a shared machine: read the ratio of one run.
"""
from __future__ import annotations

import argparse
import importlib.util
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from reference_nfourbar import b0_history  # noqa: E402

MAKER = ROOT / "models" / "benchmarks" / "nfourbar.py"
GRID = 0.01


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def _fmu_run(fmu: str, t_end: float, N: int, queue) -> None:
    import fmpy

    started = time.process_time()
    r = fmpy.simulate_fmu(fmu, stop_time=t_end, output_interval=GRID,
                          start_values={"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12,
                                        "method": "reimpose", "project_positions": True},
                          output=["xB0", "yB0", "energy", "n_steps", "n_rhs"])
    cpu = time.process_time() - started
    x, y, _, _ = b0_history(r["time"], N)
    queue.put({"cpu": cpu, "t": float(r["time"][-1]), "steps": int(r["n_steps"][-1]),
               "rhs": int(r["n_rhs"][-1]),
               "b0_error": float(np.max(np.hypot(r["xB0"] - x, r["yB0"] - y))),
               "energy_drift": float(np.max(np.abs(r["energy"] - r["energy"][0])))})


def fmu_run(fmu: Path, t_end: float, N: int) -> dict:
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    worker = ctx.Process(target=_fmu_run, args=(str(fmu), t_end, N, queue))
    worker.start()
    out = queue.get()
    worker.join()
    return out


def build(N: int, dest: Path, native: bool) -> tuple[Path, float]:
    os.environ["CVFMU_CACHE"] = str(dest / "cache")
    started = time.perf_counter()
    if native:
        from cvfmu.native.build import build_native_fmu

        fmu = build_native_fmu(maker()(N), dest)
    else:
        from cvfmu.fmi.build import build_model_fmu

        fmu = build_model_fmu(maker()(N), dest)
    return fmu, time.perf_counter() - started


def mjcf(N: int, timestep: float) -> str:
    """Cranks hinged to the ground at x = i (their frames with the rod along +y at qpos 0),
    coupler j hinged to crank j's tip, its far end connected to crank j + 1's tip."""
    i12 = repr(1 / 12)  # a uniform 1 m, 1 kg rod about its centre, across the rod

    def crank(i, inner=""):
        return (f'<body name="crank{i}" pos="{i} 0 0"><joint name="a{i}" type="hinge" '
                f'axis="0 0 1"/><inertial pos="0 0.5 0" mass="1" '
                f'diaginertia="{i12} 1e-9 {i12}"/><site name="tip{i}" pos="0 1 0"/>{inner}'
                f'</body>')

    def coupler(j):
        return (f'<body name="coupler{j}" pos="0 1 0"><joint name="c{j}" type="hinge" '
                f'axis="0 0 1"/><inertial pos="0.5 0 0" mass="1" '
                f'diaginertia="1e-9 {i12} {i12}"/></body>')

    cranks = "".join(crank(i, coupler(i) if i < N else "") for i in range(N + 1))
    equalities = "".join(
        f'<connect body1="coupler{j}" body2="crank{j + 1}" anchor="1 0 0" '
        f'solref="{2 * timestep} 1" solimp="0.9999 0.9999 0.001 0.5 2"/>' for j in range(N))
    return (f'<mujoco><option timestep="{timestep}" integrator="RK4" gravity="0 -9.81 0">'
            f'<flag contact="disable"/></option><worldbody>{cranks}</worldbody>'
            f'<equality>{equalities}</equality></mujoco>')


def mujoco_run(N: int, t_end: float, timestep: float = 1e-3) -> dict:
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(N, timestep))
    data = mujoco.MjData(model)
    for i in range(N + 1):
        data.qvel[model.joint(f"a{i}").dofadr[0]] = -1.0   # a' = -1: B0 at 1 m/s along +x
    for j in range(N):
        data.qvel[model.joint(f"c{j}").dofadr[0]] = 1.0    # the coupler does not turn
    tip = model.site("tip0").id
    every = round(GRID / timestep)
    steps = round(t_end / timestep)
    samples = []
    started = time.process_time()
    for k in range(steps + 1):
        if k % every == 0:
            mujoco.mj_kinematics(model, data)
            samples.append((data.time, data.site_xpos[tip][0], data.site_xpos[tip][1]))
        if k < steps:
            mujoco.mj_step(model, data)
    cpu = time.process_time() - started
    t, x, y = np.array(samples).T
    xr, yr, _, _ = b0_history(t, N)
    return {"cpu": cpu, "steps": steps, "b0_error": float(np.max(np.hypot(x - xr, y - yr)))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=40)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--python", action="store_true", help="the Python FMU too (slow)")
    args = ap.parse_args()
    N, t_end = args.N, args.t_end
    with tempfile.TemporaryDirectory(prefix="nfourbar_peers_") as tmp:
        fmu, built = build(N, Path(tmp) / "native", native=True)
        native = fmu_run(fmu, t_end, N)
        print(f"cvfmu native FMU, N = {N}: build {built:.1f} s (empty cache); {t_end:g} s of "
              f"motion: CPU {native['cpu']:.3f} s, {native['steps']} steps, {native['rhs']} "
              f"rhs, max B0 error {native['b0_error']:.2e} m, energy drift "
              f"{native['energy_drift']:.2e} J", flush=True)
        mj = mujoco_run(N, t_end)
        print(f"MuJoCo RK4 1 ms stiff: CPU {mj['cpu']:.3f} s, {mj['steps']} steps, max B0 "
              f"error {mj['b0_error']:.2e} m", flush=True)
        print(f"ratio cvfmu native / MuJoCo: {native['cpu'] / mj['cpu']:.3f}")
        if args.python:
            fmu, built = build(N, Path(tmp) / "python", native=False)
            py = fmu_run(fmu, t_end, N)
            print(f"cvfmu Python FMU: build {built:.1f} s; CPU {py['cpu']:.3f} s, "
                  f"{py['steps']} steps, max B0 error {py['b0_error']:.2e} m; ratio to MuJoCo "
                  f"{py['cpu'] / mj['cpu']:.2f}")


if __name__ == "__main__":
    main()
