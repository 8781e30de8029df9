"""What the native (C) FMUs buy in CPU time against the Python FMUs and against MuJoCo, side
by side in one run.

    .venv/bin/python -m benchmarks.native_speed [--rebuild] [--quick]

(--rebuild: build the native FMUs again even if the cached ones are newer than their sources;
--quick: a smaller search and shorter per-step runs, for trying the script out.)

1. The paper's four-bar (its default scene: no gravity, no damping, crank torque input 0, the
   consistent start from q1 = 60 deg, u1 = -0.1 rad/s) over 1000 s through
   fmpy.simulate_fmu, at |KE/KE0 - 1| <= 1e-8 and loop closure <= 1e-10 m on the whole output
   grid. Closure is |Phi(q)| with the paper's lengths computed here from the recorded q
   (max_residual is the velocity residual |G u|, reported beside it for the native FMU).
   Settings searched: integrator DOP853 or kutta_merson, rtol 1e-8..1e-11 (atol = rtol/100),
   project_positions on/off, communication step = output interval 1 s or 10 s. Every setting
   runs on the native FMU; the Python FMU (same algorithms, same steps) runs the cheapest
   settings that passed on the native one. Each FMU's cheapest passing setting is then timed
   best of 3. FMUs are extracted once beforehand, so the times are of instantiation and
   simulation, not of unzipping.
2. The same four-bar in MuJoCo (MJCF below: three uniform rods, hinges about z, the loop
   closed by an equality `connect` between the tip of C and the pin D, no gravity, no
   contacts, no damping or armature), RK4, from the FMU's consistent start (its outputs at
   t = 0). Settings are tried cheapest first (fewest steps) with a stiff equality (solimp at
   MuJoCo's ceiling 0.9999; timeconst 2 timesteps, MuJoCo's safe floor, or 1 timestep with
   refsafe off); a run is abandoned as soon as its KE drift passes 1e-8; KE and closure are
   sampled every 1 s of motion. The cheapest passing setting is timed best of 3.
   Ratio: native FMU CPU / MuJoCo CPU (aim <= 0.005).
3. CPU per accepted step. Each run is in a worker process that records process_time and
   n_steps at every communication point; the per-step cost is the slope between the first
   and the last communication point (instantiation, the first step and fmpy's setup left
   out) over a long run with a coarse communication step. Raw CPU / n_steps of the whole run
   is printed beside it. Four-bar: the native FMU with the setting of part 1, 1e5 s on a
   1000 s grid (aim <= 5 us). Tricycle (TricycleSym from models/tricycle.py, DOP853,
   rtol 1e-10; it has no holonomic constraints, so no position projection): native against
   Python. NFourBar N = 40 (models/benchmarks/nfourbar.py; DOP853, rtol 1e-10,
   project_positions, 2 s on a 0.05 s grid): the native FMU over the 2 s, within a wall-time
   limit; the Python FMU (seconds per step) only over 0.25 s, and the ratio is taken over that
   same window of both.

Process times on a shared machine: read the ratios of one run, not absolute times across runs.
Writes results/benchmarks/native_speed.json and native_speed.md. Native FMUs are cached in
build/native_speed/ (the N four-bar's first build derives and compiles for minutes).
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import fmpy
import numpy as np

from benchmarks.timing import Stopwatch, best_run

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results" / "benchmarks"
CACHE = ROOT / "build" / "native_speed"
CVFMU = ROOT / ".venv" / "bin" / "cvfmu"
NATIVE_SOURCES = (ROOT / "src" / "cvfmu" / "native", ROOT / "src" / "cvfmu" / "symbolic")

LENGTHS = np.array([0.2, 0.4, 0.2])  # the paper's lA, lB, lC [m]; lD = 0.6 m
LD = 0.6
RHO = 5.0                            # kg/m, uniform rods
T_FOURBAR = 1000.0
KE_BOUND = 1e-8
CLOSURE_BOUND = 1e-10

# native name, model file, --name, Python FMU
NATIVE = {"FourBar": ("models/fourbar.py", "FourBar", "fmus/FourBar.fmu"),
          "TricycleSym": ("models/tricycle.py", None, "fmus/TricycleSym.fmu"),
          "NFourBar": ("models/benchmarks/nfourbar.py", None, "fmus/NFourBar.fmu")}


# -- FMUs ---------------------------------------------------------------------------------------
def _newest_source(model: Path) -> float:
    times = [model.stat().st_mtime]
    for folder in NATIVE_SOURCES:
        times += [p.stat().st_mtime for p in folder.rglob("*") if p.suffix in (".py", ".c", ".h")]
    return max(times)


def native_fmu(name: str, rebuild: bool) -> Path:
    """The cached native FMU, built again when a source is newer (or asked to)."""
    model, alias, _ = NATIVE[name]
    fmu = CACHE / f"{name}.fmu"
    if rebuild or not fmu.exists() or fmu.stat().st_mtime < _newest_source(ROOT / model):
        CACHE.mkdir(parents=True, exist_ok=True)
        print(f"building native {name} (the N four-bar takes minutes) ...", flush=True)
        cmd = [str(CVFMU), "build", "--native", model, "--dest", str(CACHE)]
        subprocess.run(cmd + (["--name", alias] if alias else []), cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL)
    return fmu


def python_fmu(name: str) -> Path:
    model, _, path = NATIVE[name]
    fmu = ROOT / path
    if not fmu.exists():
        print(f"building Python {fmu.name} ...", flush=True)
        if name == "FourBar":
            subprocess.run([str(CVFMU), "build"], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        else:
            subprocess.run([str(CVFMU), "build", model, "--dest", "fmus"], cwd=ROOT, check=True,
                           stdout=subprocess.DEVNULL)
    return fmu


def extracted(fmu: Path, workdir: Path) -> str:
    """Unzip once, so fmpy does not unzip (and the timings do not include it) on every run."""
    return fmpy.extract(str(fmu), unzipdir=str(workdir / f"{fmu.parent.name}_{fmu.stem}"))


# -- part 1: the four-bar through fmpy ----------------------------------------------------------
OUTPUTS = ("q1", "q2", "q3", "u1", "u2", "u3", "KE", "n_steps", "n_rhs")


def closure(q: np.ndarray) -> np.ndarray:
    """|Phi(q)| with the paper's lengths, per row of q (angles q1, q2, q3)."""
    return np.maximum(np.abs(np.cos(q) @ LENGTHS - LD), np.abs(np.sin(q) @ LENGTHS))


def fourbar_run(fmu: str, setting: dict, native: bool, t_end: float = T_FOURBAR) -> dict:
    dt = setting["dt"]
    outputs = OUTPUTS + (("max_residual",) if native else ())  # native tracks it anyway
    start = {"integrator": setting["integrator"], "rtol": setting["rtol"],
             "atol": setting["rtol"] * 1e-2, "project_positions": setting["project_positions"],
             # the Python FMU computes only what is named; max_residual costs it a solve
             "outputs": " ".join(outputs)}
    watch = Stopwatch()
    r = fmpy.simulate_fmu(fmu, stop_time=t_end, step_size=dt, output_interval=dt,
                          start_values=start, output=list(outputs))
    cpu = watch.cpu
    q = np.column_stack([r["q1"], r["q2"], r["q3"]])
    ke = np.asarray(r["KE"])
    out = {"cpu": cpu, "t_end": float(r["time"][-1]),
           "ke_drift": float(np.max(np.abs(ke / ke[0] - 1))),
           "closure": float(np.max(closure(q))), "n_steps": int(r["n_steps"][-1]),
           "n_rhs": int(r["n_rhs"][-1]), "start": {k: float(r[k][0]) for k in OUTPUTS[:6]},
           "KE0": float(ke[0])}
    if native:
        out["max_residual"] = float(r["max_residual"][-1])
    out["passes"] = (out["t_end"] >= t_end - 1e-9 and out["ke_drift"] <= KE_BOUND
                     and out["closure"] <= CLOSURE_BOUND)
    return out


def best_of(fn, repeat=3) -> dict:
    """The run of least CPU (each run measures itself), with every run's under cpu_all."""
    return best_run(fn, repeat, key="cpu")


def settings(quick: bool) -> list[dict]:
    rtols = (1e-9, 1e-10) if quick else (1e-8, 1e-9, 1e-10, 1e-11)
    return [dict(integrator=i, rtol=r, project_positions=p, dt=dt)
            for i in ("DOP853", "kutta_merson") for r in rtols for p in (True, False)
            for dt in (1.0, 10.0)]


def label(s: dict, grid: bool = True) -> str:
    text = f"{s['integrator']} rtol {s['rtol']:.0e} pp {'on' if s['project_positions'] else 'off'}"
    return text + (f" dt {s['dt']:g} s" if grid else "")


def part1(native: str, python: str, quick: bool) -> dict:
    fourbar_run(native, settings(True)[0], True, 10.0)   # first instantiations: not timed
    fourbar_run(python, settings(True)[0], False, 10.0)
    sweep = []
    for s in settings(quick):
        sweep.append({"setting": s, **fourbar_run(native, s, True)})
    passing = sorted((r for r in sweep if r["passes"]), key=lambda r: r["cpu"])
    if not passing:
        raise SystemExit("no setting of the native four-bar met both bounds")
    # the three cheapest single runs again, best of 3, to pick the cheapest robustly
    native_best = min((best_of(lambda s=r["setting"]: {"setting": s,
                                                       **fourbar_run(native, s, True)})
                       for r in passing[:3]), key=lambda r: r["cpu"])
    # the Python FMU takes the same steps; its cost per communication point differs, so the
    # few cheapest native settings are tried on it
    tried = [{"setting": r["setting"], **fourbar_run(python, r["setting"], False)}
             for r in passing[:2 if quick else 5]]
    pick = min((r for r in tried if r["passes"]), key=lambda r: r["cpu"])
    python_best = best_of(lambda: {"setting": pick["setting"],
                                   **fourbar_run(python, pick["setting"], False)})
    return {"sweep_native": sweep, "tried_python": tried, "native": native_best,
            "python": python_best, "python_over_native": python_best["cpu"] / native_best["cpu"]}


# -- part 2: MuJoCo -----------------------------------------------------------------------------
def mjcf(timestep: float, timeconst: float, refsafe: bool) -> str:
    """The four-bar as MJCF: absolute angles q_i become hinge angles relative to the parent."""
    def rod(name, length, offset, inner=""):
        mass = RHO * length
        inertia = mass * length ** 2 / 12  # uniform rod about its centre; only Izz acts
        return (f'<body name="{name}" pos="{offset} 0 0">'
                f'<joint name="pin{name}" type="hinge" axis="0 0 1"/>'
                f'<inertial pos="{length / 2} 0 0" mass="{mass}" '
                f'diaginertia="{inertia} {inertia} {inertia}"/>{inner}</body>')

    lA, lB, lC = LENGTHS
    tip = f'<site name="tip" pos="{lC} 0 0"/>'
    chain = rod("A", lA, 0, rod("B", lB, lA, rod("C", lC, lB, tip)))
    return f"""<mujoco model="fourbar">
  <option timestep="{timestep}" integrator="RK4" gravity="0 0 0" tolerance="1e-12">
    <flag contact="disable" energy="enable" refsafe="{'enable' if refsafe else 'disable'}"/>
  </option>
  <worldbody><site name="pinD" pos="{LD} 0 0"/>{chain}</worldbody>
  <equality>
    <connect site1="tip" site2="pinD" solref="{timeconst} 1" solimp="0.9999 0.9999 0.001"/>
  </equality>
</mujoco>"""


def mujoco_run(mujoco, setting: dict, start: dict, abandon: bool) -> dict:
    model = mujoco.MjModel.from_xml_string(mjcf(**setting))
    data = mujoco.MjData(model)
    q = np.array([start["q1"], start["q2"], start["q3"]])
    u = np.array([start["u1"], start["u2"], start["u3"]])
    data.qpos[:] = np.diff(q, prepend=0.0)  # relative hinge angles and rates
    data.qvel[:] = np.diff(u, prepend=0.0)
    mujoco.mj_forward(model, data)
    ke0 = float(data.energy[1])
    per_second = int(round(1.0 / setting["timestep"]))
    drift = worst_closure = 0.0
    watch = Stopwatch()
    for _ in range(int(T_FOURBAR)):
        mujoco.mj_step(model, data, nstep=per_second)
        mujoco.mj_energyVel(model, data)
        drift = max(drift, abs(float(data.energy[1]) / ke0 - 1))
        worst_closure = max(worst_closure, float(closure(np.cumsum(data.qpos)[None, :])[0]))
        if abandon and not drift <= KE_BOUND:  # NaN counts as failing
            break
    cpu = watch.cpu
    done = data.time >= T_FOURBAR - 1e-6
    return {"setting": setting, "cpu": cpu, "t_end": float(data.time), "KE0": ke0,
            "ke_drift": drift, "closure": worst_closure,
            "n_steps": int(round(data.time / setting["timestep"])),
            "passes": bool(done and drift <= KE_BOUND and worst_closure <= CLOSURE_BOUND)}


def part2(start: dict, ke0_fmu: float, quick: bool) -> dict:
    try:
        import mujoco
    except ImportError:
        print("MuJoCo is not installed (.venv/bin/pip install mujoco): part 2 skipped")
        return {"skipped": "mujoco not installed"}
    candidates = [dict(timestep=h, timeconst=c * h, refsafe=c >= 2)
                  for h in ((2e-3, 1e-3) if quick else (5e-3, 2e-3, 1e-3, 5e-4)) for c in (2, 1)]
    tried = []
    for s in candidates:  # cheapest first: the first that passes is the answer
        tried.append(mujoco_run(mujoco, s, start, abandon=True))
        if tried[-1]["passes"]:
            break
    passing = [r for r in tried if r["passes"]]
    if passing:
        best = best_of(lambda: mujoco_run(mujoco, passing[0]["setting"], start, abandon=False))
    else:  # none holds KE to the bound: the most accurate one tried, run to the end
        closest = min(tried, key=lambda r: r["ke_drift"])
        best = mujoco_run(mujoco, closest["setting"], start, abandon=False)
    return {"version": mujoco.__version__, "tried": tried, "best": best,
            "KE0_over_fmu": best["KE0"] / ke0_fmu}


def mujoco_label(s: dict) -> str:
    return (f"RK4 h {s['timestep'] * 1e3:g} ms timeconst {s['timeconst'] * 1e3:g} ms"
            f"{'' if s['refsafe'] else ' (refsafe off)'}")


# -- part 3: CPU per accepted step ---------------------------------------------------------------
WORKER = r"""
import json, sys
import fmpy
from benchmarks.timing import Stopwatch
fmu, t_end, dt, start = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), json.loads(sys.argv[4])
watch = Stopwatch()
def point(t, recorder):
    row = recorder.rows[-1]
    print(json.dumps([t, watch.cpu, int(row[1]), int(row[2])]), flush=True)
    return True
fmpy.simulate_fmu(fmu, stop_time=t_end, step_size=dt, output_interval=dt, start_values=start,
                  output=["n_steps", "n_rhs"], step_finished=point)
"""


def per_step(fmu: str, t_end: float, dt: float, start: dict, wall_limit: float) -> dict:
    """Run in a worker (a native step can take minutes) and take the slope of CPU over steps."""
    start = {**start, "outputs": "n_steps n_rhs"}
    try:
        done = subprocess.run([sys.executable, "-c", WORKER, fmu, str(t_end), str(dt),
                               json.dumps(start)], capture_output=True, text=True,
                              timeout=wall_limit, cwd=ROOT)  # the root: benchmarks.timing
        text, finished, error = done.stdout, done.returncode == 0, done.stderr.strip()[-300:]
    except subprocess.TimeoutExpired as timeout:
        text = timeout.stdout or ""
        text = text.decode() if isinstance(text, bytes) else text
        finished, error = False, f"stopped after {wall_limit:g} s wall time"
    rows = [json.loads(line) for line in text.splitlines() if line.startswith("[")]
    out = {"t_end": t_end, "dt": dt, "reached": rows[-1][0] if rows else 0.0,
           "finished": finished and bool(rows) and rows[-1][0] >= t_end - 1e-9,
           "error": None if finished else error, "rows": rows}
    if rows:
        out.update(cpu=rows[-1][1], n_steps=rows[-1][2], n_rhs=rows[-1][3],
                   raw_us=rows[-1][1] / max(rows[-1][2], 1) * 1e6)
    if len(rows) >= 2 and rows[-1][2] > rows[0][2]:
        out["slope_us"] = (rows[-1][1] - rows[0][1]) / (rows[-1][2] - rows[0][2]) * 1e6
    return out


def window(run: dict, t_to: float) -> float | None:
    """The slope between the first communication point and t_to (within one run)."""
    rows = [r for r in run["rows"] if r[0] <= t_to + 1e-9]
    if len(rows) < 2 or rows[-1][0] < t_to - 1e-9 or rows[-1][2] <= rows[0][2]:
        return None
    return (rows[-1][1] - rows[0][1]) / (rows[-1][2] - rows[0][2]) * 1e6


def best_slope(fn, repeat=3) -> dict:
    """The run of least CPU per step, with every run's under slope_us_all."""
    return best_run(fn, repeat, key="slope_us")


def part3(fmus: dict, fourbar_setting: dict, quick: bool) -> dict:
    s = fourbar_setting
    fourbar_start = {"integrator": s["integrator"], "rtol": s["rtol"], "atol": s["rtol"] * 1e-2,
                     "project_positions": s["project_positions"]}
    span = 1e4 if quick else 1e5
    out = {"fourbar_native": best_slope(lambda: per_step(fmus["FourBar"][0], span, span / 100,
                                                         fourbar_start, 120))}
    tricycle = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12}
    # steps shorten as the tricycle speeds up; each FMU gets a run of a few seconds' CPU
    tricycle_span = 5.0 if quick else 20.0
    out["tricycle_native"] = best_slope(lambda: per_step(fmus["TricycleSym"][0], tricycle_span, 0.5,
                                                         tricycle, 120))
    out["tricycle_python"] = best_slope(lambda: per_step(fmus["TricycleSym"][1], 2.0, 0.5,
                                                         tricycle, 120), 1 if quick else 3)
    out["tricycle_python_over_native"] = (out["tricycle_python"]["slope_us"]
                                          / out["tricycle_native"]["slope_us"])
    nfourbar = {"integrator": "DOP853", "rtol": 1e-10, "atol": 1e-12, "project_positions": True}
    span_python = 0.15 if quick else 0.25
    native = per_step(fmus["NFourBar"][0], 2.0, 0.05, nfourbar, 60 if quick else 150)
    python = per_step(fmus["NFourBar"][1], span_python, 0.05, nfourbar, 120 if quick else 240)
    native["window_us"], python["window_us"] = window(native, span_python), window(python,
                                                                                    span_python)
    out.update(nfourbar_native=native, nfourbar_python=python, nfourbar_window=span_python)
    if native["window_us"] and python["window_us"]:
        out["nfourbar_python_over_native"] = python["window_us"] / native["window_us"]
    return out


# -- report -------------------------------------------------------------------------------------
def fmt(x, spec=".3g", none="-"):
    return none if x is None else format(x, spec)


def table(res: dict) -> list[str]:
    p1, p2, p3 = res["fourbar"], res["mujoco"], res["per_step"]
    rows = ["| what | setting | CPU [s] | ratio | KE drift | closure [m] | steps |",
            "|---|---|---|---|---|---|---|"]
    for key, name in (("native", "four-bar 1000 s, native FMU"),
                      ("python", "four-bar 1000 s, Python FMU")):
        r = p1[key]
        ratio = "1" if key == "native" else f"{p1['python_over_native']:.1f}x native"
        rows.append(f"| {name} | {label(r['setting'])} | {r['cpu']:.4f} | {ratio} | "
                    f"{r['ke_drift']:.2e} | {r['closure']:.2e} | {r['n_steps']} |")
    if "best" in p2:
        b = p2["best"]
        note = "" if b["passes"] else " (misses the bounds: the best reached)"
        rows.append(f"| four-bar 1000 s, MuJoCo {p2['version']} | "
                    f"{mujoco_label(b['setting'])}{note} | "
                    f"{b['cpu']:.3f} | native/MuJoCo {res['native_over_mujoco']:.5f} | "
                    f"{b['ke_drift']:.2e} | {b['closure']:.2e} | {b['n_steps']} |")
    else:
        rows.append(f"| four-bar 1000 s, MuJoCo | skipped: {p2['skipped']} | | | | | |")
    rows += ["", "| CPU per accepted step | native [us] | Python [us] | Python/native | how |",
             "|---|---|---|---|---|"]
    fb = p3["fourbar_native"]
    rows.append(f"| four-bar ({label(res['fourbar']['native']['setting'], grid=False)}) | "
                f"{fmt(fb.get('slope_us'))} (raw {fmt(fb.get('raw_us'))}) | "
                f"{fmt(p1['python']['cpu'] / p1['python']['n_steps'] * 1e6)} "
                f"(raw, 1000 s) | | native: {fb['t_end']:g} s on a {fb['dt']:g} s grid, "
                f"{fb.get('n_steps')} steps, slope best of 3 |")
    tn, tp = p3["tricycle_native"], p3["tricycle_python"]
    rows.append(f"| tricycle (DOP853 rtol 1e-10) | {fmt(tn.get('slope_us'))} (raw "
                f"{fmt(tn.get('raw_us'))}) | {fmt(tp.get('slope_us'))} "
                f"(raw {fmt(tp.get('raw_us'))}) | "
                f"{fmt(p3['tricycle_python_over_native'], '.1f')} | native {tn['t_end']:g} s "
                f"({tn.get('n_steps')} steps), Python {tp['t_end']:g} s ({tp.get('n_steps')} "
                f"steps), 0.5 s grid |")
    nn, npy, w = p3["nfourbar_native"], p3["nfourbar_python"], p3["nfourbar_window"]
    state = ("2 s done" if nn["finished"] else f"2 s NOT done: reached {nn['reached']:g} s "
             f"({nn['error']})")
    rows.append(f"| NFourBar N = 40 (DOP853 rtol 1e-10, pp), 0.05-{w:g} s | "
                f"{fmt(nn.get('window_us'))} | {fmt(npy.get('window_us'))} | "
                f"{fmt(p3.get('nfourbar_python_over_native'), '.1f')} | same window of both runs |")
    rows.append(f"| NFourBar N = 40, native over its run | {fmt(nn.get('slope_us'))} | | | "
                f"{state}; {nn.get('n_steps')} steps, CPU {fmt(nn.get('cpu'))} s |")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rebuild", action="store_true")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    wall = Stopwatch()
    workdir = Path(tempfile.mkdtemp(prefix="native_speed_"))
    try:
        fmus = {name: (extracted(native_fmu(name, args.rebuild), workdir),
                       extracted(python_fmu(name), workdir)) for name in NATIVE}
        print("part 1: the four-bar over 1000 s, native and Python FMU ...", flush=True)
        p1 = part1(*fmus["FourBar"], args.quick)
        start = p1["native"]["start"]
        print("part 2: MuJoCo ...", flush=True)
        p2 = part2(start, p1["native"]["KE0"], args.quick)
        print("part 3: CPU per accepted step ...", flush=True)
        p3 = part3(fmus, p1["native"]["setting"], args.quick)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    res = {"fourbar": p1, "mujoco": p2, "per_step": p3,
           "start": start, "bounds": {"ke_drift": KE_BOUND, "closure": CLOSURE_BOUND},
           "quick": args.quick}
    if "best" in p2:
        res["native_over_mujoco"] = p1["native"]["cpu"] / p2["best"]["cpu"]
    res["runtime_s"] = wall.wall

    lines = table(res)
    print("\n".join(lines))
    print("start (the FMU's t = 0 outputs): "
          + ", ".join(f"{k} = {v:.17g}" for k, v in start.items()))
    if "best" in p2:
        print(f"MuJoCo KE0 / FMU KE0 = {p2['KE0_over_fmu']:.15f}")
        print("MuJoCo tried: " + "; ".join(f"{mujoco_label(r['setting'])}: "
                                           f"{'pass' if r['passes'] else 'fail'} "
                                           f"(KE {r['ke_drift']:.1e} "
                                           f"at {r['t_end']:g} s, closure {r['closure']:.1e}, "
                                           f"{r['cpu']:.2f} s)" for r in p2["tried"]))
    print(f"native max_residual (|G u|) of the chosen run: {p1['native']['max_residual']:.1e}")
    print(f"runtime {res['runtime_s']:.0f} s")

    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "native_speed.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    md = ["# Native FMUs against the Python FMUs and MuJoCo (one run of "
          "`benchmarks/native_speed.py`)", "",
          f"Bounds over 1000 s: |KE/KE0 - 1| <= {KE_BOUND:g}, "
          f"closure |Phi(q)| <= {CLOSURE_BOUND:g} m "
          "on the output grid. CPU = time.process_time, best of 3.", ""] + lines + [
          "", f"Runtime {res['runtime_s']:.0f} s."]
    (RESULTS / "native_speed.md").write_text("\n".join(md) + "\n")


if __name__ == "__main__":
    main()
