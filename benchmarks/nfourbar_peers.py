"""IFToMM A02 (the N four-bar) at N = 40 for 20 s: cvfmu's native FMU against MuJoCo and
Pinocchio, side by side in one run.

    .venv/bin/python -m benchmarks.nfourbar_peers [--N 40] [--t-end 20] [--python]
        [--skip-cvfmu] [--skip-mujoco] [--skip-pinocchio] [--no-sweep]

(--skip-*: leave that solver out, to iterate on the others quickly; --no-sweep: Pinocchio's
headline setting only; --python: the Python FMU too, slow.) The peers are installed for this
benchmark only (`.venv/bin/pip install mujoco pin`); one that is missing is said and skipped.

1. cvfmu: the native FMU of models/benchmarks/nfourbar.py's nfourbar(N), built with an empty
   derivation cache (its build time printed), through fmpy.simulate_fmu: DOP853, rtol 1e-10,
   atol 1e-12, method reimpose with project_positions, on two communication grids: 0.01 s
   (the peers' sampling: DOP853's steps, about 0.05 s long between flat positions, are cut at
   every communication point) and 0.05 s (the scene's, scenarios/benchmarks/nfourbar.toml);
   CPU of the run (instantiation included), accepted steps, rhs calls; the error of the tip B0
   against the one-DOF reduction (tests/references/nfourbar.py) over the grid and at the end,
   the energy drift. With --python also the Python FMU of the same model on the 0.05 s grid.
2. MuJoCo (RK4, 1 ms, the loops closed by stiff `connect` equalities: solref timeconst 2 ms,
   MuJoCo's safe floor of two time steps, solimp at its ceiling 0.9999): the same mechanism in
   joint coordinates (each coupler a child of the crank at its left end, its right end
   connected to the next crank's tip), from the same start (cranks vertical, a' = -1 rad/s,
   the couplers not turning), no contacts, no damping or armature; B0 sampled every 0.01 s
   against the same reference.
3. Pinocchio (`pin`, its Python API): the same tree (revolute joints about z; each coupler a
   child of its crank), each loop closed by a RigidConstraintModel CONTACT_3D between the
   coupler's far end and the next crank's tip (the z row is trivially satisfied in a planar
   motion: Pinocchio's proximal solver takes the redundant row, and the N rows lost at each
   flat position, without a mask); accelerations from pin.constraintDynamics (ProximalSettings
   accuracy 1e-12, mu 1e-8, at most 100 iterations: a few calls near the flat positions use
   all 100, and 1000 changes no digit of the errors; mu 1e-6 or more loses the branch or the
   accuracy at the flat positions), the drift held by the constraints'
   Baumgarte corrector (Kp = 100 1/s2, Kd = 20 1/s: critically damped at 10 rad/s, above the
   motion's fastest rate of about 7 rad/s). Fixed-step schemes written here in Python: RK4 at
   5 ms (the headline), and a sweep of RK4 and semi-implicit (symplectic) Euler, v += h a(q, v)
   then q += h v, at larger steps, for the cheapest setting with a B0 error of at most 1e-3 m.
   B0 every 0.01 s (every step where the step is longer) against the same reference.

Ratio: cvfmu CPU / peer CPU (the issue's aim against MuJoCo: <= 0.1, at most 0.3). Process
times (time.process_time) of this process and of the FMU run's worker on a shared machine: read
the ratios of one run.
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
GRID = 0.01
#: cvfmu's communication steps: the peers' sampling, and the N = 40 scene's step
COMM_STEPS = (0.01, 0.05)
TARGET = 1e-3  # m: the B0 error the cheapest Pinocchio setting must reach
PIN_HEADLINE = ("rk4", 5e-3)
PIN_SWEEP = [("rk4", 1e-2), ("rk4", 2e-2), ("rk4", 2.5e-2), ("euler", 1e-3), ("euler", 2e-3),
             ("euler", 2.5e-3), ("euler", 5e-3)]


def maker():
    spec = importlib.util.spec_from_file_location("nfourbar_maker", MAKER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.nfourbar


def _fmu_run(fmu: str, t_end: float, N: int, grid: float, queue) -> None:
    import fmpy

    watch = Stopwatch()
    r = fmpy.simulate_fmu(fmu, stop_time=t_end, output_interval=grid,
                          start_values={"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12,
                                        "method": "reimpose", "project_positions": True},
                          output=["xB0", "yB0", "energy", "n_steps", "n_rhs"])
    cpu = watch.cpu
    x, y, _, _ = b0_history(r["time"], N)
    error = np.hypot(r["xB0"] - x, r["yB0"] - y)
    queue.put({"cpu": cpu, "t": float(r["time"][-1]), "steps": int(r["n_steps"][-1]),
               "rhs": int(r["n_rhs"][-1]), "b0_error": float(np.max(error)),
               "b0_final": float(error[-1]),
               "energy_drift": float(np.max(np.abs(r["energy"] - r["energy"][0])))})


def fmu_run(fmu: Path, t_end: float, N: int, grid: float) -> dict:
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    worker = ctx.Process(target=_fmu_run, args=(str(fmu), t_end, N, grid, queue))
    worker.start()
    out = queue.get()
    worker.join()
    return out


def build(N: int, dest: Path, native: bool) -> tuple[Path, float]:
    os.environ["CVFMU_CACHE"] = str(dest / "cache")
    watch = Stopwatch()
    if native:
        from cvfmu.native.build import build_native_fmu

        fmu = build_native_fmu(maker()(N), dest)
    else:
        from cvfmu.fmi.build import build_model_fmu

        fmu = build_model_fmu(maker()(N), dest)
    return fmu, watch.wall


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


def mujoco_run(mujoco, N: int, t_end: float, timestep: float = 1e-3) -> dict:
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
    watch = Stopwatch()
    for k in range(steps + 1):
        if k % every == 0:
            mujoco.mj_kinematics(model, data)
            samples.append((data.time, data.site_xpos[tip][0], data.site_xpos[tip][1]))
        if k < steps:
            mujoco.mj_step(model, data)
    cpu = watch.cpu
    t, x, y = np.array(samples).T
    xr, yr, _, _ = b0_history(t, N)
    return {"cpu": cpu, "steps": steps, "b0_error": float(np.max(np.hypot(x - xr, y - yr))),
            "setting": f"RK4, {timestep * 1e3:g} ms, stiff connect"}

def pinocchio_model(pin, N: int):
    """The tree of mjcf(N) in Pinocchio and the N loop closures (CONTACT_3D, LOCAL frame)."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    i12 = 1 / 12

    def at(x, y):
        return pin.SE3(np.eye(3), np.array([x, y, 0.0]))

    crank_inertia = pin.Inertia(1.0, np.array([0.0, 0.5, 0.0]), np.diag([i12, 1e-9, i12]))
    coupler_inertia = pin.Inertia(1.0, np.array([0.5, 0.0, 0.0]), np.diag([1e-9, i12, i12]))
    cranks, couplers = [], []
    for i in range(N + 1):
        crank = model.addJoint(0, pin.JointModelRZ(), at(float(i), 0.0), f"a{i}")
        model.appendBodyToJoint(crank, crank_inertia, pin.SE3.Identity())
        cranks.append(crank)
        if i < N:
            coupler = model.addJoint(crank, pin.JointModelRZ(), at(0.0, 1.0), f"c{i}")
            model.appendBodyToJoint(coupler, coupler_inertia, pin.SE3.Identity())
            couplers.append(coupler)
    closures = pin.StdVec_RigidConstraintModel()
    for j in range(N):  # coupler j's far end on crank j + 1's tip
        closures.append(pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D, model, couplers[j], at(1.0, 0.0), cranks[j + 1],
            at(0.0, 1.0), pin.ReferenceFrame.LOCAL))
    return model, cranks, couplers, closures


def pinocchio_run(pin, N: int, t_end: float, scheme: str, h: float, Kp: float = 100.0,
                  Kd: float = 20.0) -> dict:
    """Fixed steps h of RK4 or semi-implicit Euler on pin.constraintDynamics."""
    model, cranks, couplers, closures = pinocchio_model(pin, N)
    for closure in closures:
        closure.m_baumgarte_parameters.Kp = Kp
        closure.m_baumgarte_parameters.Kd = Kd
    data = model.createData()
    datas = pin.StdVec_RigidConstraintData()
    for closure in closures:
        datas.append(closure.createData())
    pin.initConstraintDynamics(model, data, closures, datas)
    prox = pin.ProximalSettings(1e-12, 1e-8, 100)
    tau = np.zeros(model.nv)
    q, v = pin.neutral(model), np.zeros(model.nv)  # q = 0: cranks vertical, couplers along +x
    for i in cranks:
        v[model.joints[i].idx_v] = -1.0   # a' = -1: B0 at 1 m/s along +x
    for j in couplers:
        v[model.joints[j].idx_v] = 1.0    # relative to its crank: the coupler does not turn

    def acc(q, v):
        return pin.constraintDynamics(model, data, q, v, tau, closures, datas, prox)

    every = max(1, round(GRID / h))
    steps = round(t_end / h)
    tip = cranks[0]
    samples = []
    watch = Stopwatch()
    for k in range(steps + 1):
        if k % every == 0:
            pin.forwardKinematics(model, data, q)
            p = data.oMi[tip].act(np.array([0.0, 1.0, 0.0]))
            samples.append((k * h, p[0], p[1]))
        if k == steps:
            break
        if scheme == "rk4":
            a1 = acc(q, v)
            v2 = v + h / 2 * a1
            a2 = acc(pin.integrate(model, q, h / 2 * v), v2)
            v3 = v + h / 2 * a2
            a3 = acc(pin.integrate(model, q, h / 2 * v2), v3)
            v4 = v + h * a3
            a4 = acc(pin.integrate(model, q, h * v3), v4)
            q = pin.integrate(model, q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
            v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        else:  # semi-implicit Euler
            v = v + h * acc(q, v)
            q = pin.integrate(model, q, h * v)
    cpu = watch.cpu
    t, x, y = np.array(samples).T
    xr, yr, _, _ = b0_history(t, N)
    error = float(np.max(np.hypot(x - xr, y - yr)))  # nan once the run has blown up
    name = "RK4" if scheme == "rk4" else "semi-implicit Euler"
    grid = f" (B0 every {every * h:g} s)" if every * h > GRID * (1 + 1e-9) else ""
    return {"cpu": cpu, "steps": steps, "b0_error": error if np.isfinite(error) else np.inf,
            "setting": f"{name}, {h * 1e3:g} ms, Baumgarte Kp {Kp:g} Kd {Kd:g}{grid}"}


def _peer(name: str):
    try:
        return importlib.import_module(name)
    except ImportError:
        print(f"{name} is not installed (.venv/bin/pip install "
              f"{'pin' if name == 'pinocchio' else name}): left out")
        return None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=40)
    ap.add_argument("--t-end", type=float, default=20.0)
    ap.add_argument("--python", action="store_true", help="the Python FMU too (slow)")
    ap.add_argument("--skip-cvfmu", action="store_true", help="the peers only")
    ap.add_argument("--skip-mujoco", action="store_true")
    ap.add_argument("--skip-pinocchio", action="store_true")
    ap.add_argument("--no-sweep", action="store_true",
                    help="Pinocchio's headline setting (RK4, 5 ms) only")
    args = ap.parse_args()
    N, t_end = args.N, args.t_end
    rows = []  # (solver, setting, run)
    with tempfile.TemporaryDirectory(prefix="nfourbar_peers_") as tmp:
        if not args.skip_cvfmu:
            fmu, built = build(N, Path(tmp) / "native", native=True)
            print(f"cvfmu native FMU, N = {N}: build {built:.1f} s (empty cache)", flush=True)
            for grid in COMM_STEPS:
                native = fmu_run(fmu, t_end, N, grid)
                print(f"cvfmu native, {grid:g} s communication step, {t_end:g} s of motion: "
                      f"CPU {native['cpu']:.3f} s, {native['steps']} steps, {native['rhs']} "
                      f"rhs, B0 error max {native['b0_error']:.2e} m, at the end "
                      f"{native['b0_final']:.2e} m, energy drift {native['energy_drift']:.2e} J",
                      flush=True)
                rows.append(("cvfmu native", f"DOP853, rtol 1e-10, reimpose + positions, "
                                             f"{grid:g} s communication step", native))
        if args.python:
            fmu, built = build(N, Path(tmp) / "python", native=False)
            py = fmu_run(fmu, t_end, N, COMM_STEPS[-1])
            print(f"cvfmu Python FMU: build {built:.1f} s; CPU {py['cpu']:.3f} s, "
                  f"{py['steps']} steps, B0 error max {py['b0_error']:.2e} m, at the end "
                  f"{py['b0_final']:.2e} m, energy drift {py['energy_drift']:.2e} J", flush=True)
            rows.append(("cvfmu Python", f"the same, {COMM_STEPS[-1]:g} s communication step",
                         py))
    mujoco = None if args.skip_mujoco else _peer("mujoco")
    if mujoco is not None:
        mj = mujoco_run(mujoco, N, t_end)
        print(f"MuJoCo {mujoco.__version__} {mj['setting']}: CPU {mj['cpu']:.3f} s, "
              f"{mj['steps']} steps, max B0 error {mj['b0_error']:.2e} m", flush=True)
        rows.append((f"MuJoCo {mujoco.__version__}", mj["setting"], mj))
    pin = None if args.skip_pinocchio else _peer("pinocchio")
    if pin is not None:
        settings = [PIN_HEADLINE] + ([] if args.no_sweep else PIN_SWEEP)
        runs = []
        for scheme, h in settings:
            r = pinocchio_run(pin, N, t_end, scheme, h)
            runs.append(r)
            print(f"Pinocchio {pin.__version__} {r['setting']}: CPU {r['cpu']:.3f} s, "
                  f"{r['steps']} steps, max B0 error {r['b0_error']:.2e} m", flush=True)
        rows.append((f"Pinocchio {pin.__version__}", runs[0]["setting"], runs[0]))
        good = [r for r in runs if r["b0_error"] <= TARGET]
        if good:
            cheapest = min(good, key=lambda r: r["cpu"])
            rows.append((f"Pinocchio {pin.__version__}",
                         f"cheapest at B0 error <= {TARGET:g} m: {cheapest['setting']}", cheapest))
        else:
            print(f"no Pinocchio setting tried reached a B0 error of {TARGET:g} m")
    natives = [r["cpu"] for solver, _, r in rows if solver == "cvfmu native"]
    print(f"\nIFToMM A02, N = {N}, {t_end:g} s (max B0 error over each run's grid):")
    head = " | ".join(f"cvfmu native {g:g} s / this" for g in COMM_STEPS[:len(natives)])
    print(f"| solver | setting | CPU s | steps | max B0 error m | {head} |")
    print("|---|---|---|---|---|" + "---|" * len(natives))
    for solver, setting, r in rows:
        ratios = " | ".join(f"{cpu / r['cpu']:.3f}" for cpu in natives)
        print(f"| {solver} | {setting} | {r['cpu']:.3f} | {r['steps']} | {r['b0_error']:.2e} "
              f"| {ratios} |")


if __name__ == "__main__":
    main()
