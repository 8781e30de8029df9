"""What solving the same constrained problem "the usual way" with scipy costs, against
cvfmu's FMU, at matched accuracy; every number from this one run.

    .venv/bin/python -m benchmarks.peers [--quick] [--verbose] [problem ...]

(--quick: every other rtol; --verbose: one line per run; problems by name, default all.)

Problems: IFToMM A01 (pendulum, 20 s of its 2000 s), the slider-crank (10 s), IFToMM A02 with
N = 2 and N = 5 (5 s, through the flat positions), and, when their model files exist,
Andrews' squeezer (0.03 s) and the car axis (3 s, a rheonomic constraint). Each is compared
with an independent reference: a closed form, a hand reduction, or the test set's published
end values.

Solvers, all on the same generated equations (the mechanism class of
cvfmu.symbolic.compile_model, which the FMU also runs), so only the method differs:

* cvfmu: the model's FMU through fmpy.simulate_fmu, method reimpose, with and without
  project_positions, DOP853 (and Kutta-Merson with projection);
* scipy: solve_ivp on the index-1 form y = (q, u), q' = qdot, u' from
  [[M, G^T], [G, 0]] [u'; -lambda] = [f; gamma], drift left alone, with Radau and BDF
  (finite-difference Jacobians, as a user who has no Jacobian gets) and, as a control with
  cvfmu's integrator, DOP853; and Radau and BDF with Baumgarte stabilization,
  gamma - 2 alpha (G u - g) - beta^2 Phi. The gains are critically damped (alpha = beta, so
  the violation obeys e'' + 2 a e' + a^2 e = 0 and decays without ringing) at a = 10 omega,
  omega the fastest angular frequency of the motion itself (listed per problem): the
  violation then decays ten times faster than anything it should follow.

Each solver sweeps rtol from 1e-3 to 1e-12 (atol = rtol / 100, the project's habit; a sweep
stops once it is past the tightest target, after a run slower than 3 s, or after two failures;
a peer run gives up after 10 s) and records the error against the reference (the maximum over
the output grid, or at the end time where the reference is an end value), CPU time
(time.process_time, the best of 5 repeats below 0.1 s, of 3 below 0.3 s), accepted steps,
right-hand-side evaluations (Jacobian differences included), max |G u - g| and max |Phi| on
the output grid, the energy drift where the energy is conserved, and, for the test-set
problems, mescd = -log10(max_i |y_i - y_ref,i| / (atol/rtol + |y_ref,i|)).

How to read the ratios: along each sweep log CPU is interpolated against log error (on the
sweep's Pareto front: a run that is slower and no more accurate than another is dropped); at a
target error the ratio is that peer's CPU divided by the best cvfmu configuration's CPU at the
same error. A ratio above 1 means the peer pays more than cvfmu for the same accuracy; "-" means
the peer never reached that error within the sweep (on the N four-bar: it left the
parallelogram branch at a flat position, error ~2 m, or failed there). A ratio marked "<="
uses a peer whose loosest run was already more accurate than the target (its CPU there is an
upper bound), one marked ">=" such a cvfmu run. Targets are 1e-6 and 1e-9, for Andrews 1e-6
and 1e-8 (its published reference holds 1.5e-9). The FMU's CPU includes fmpy's instantiation
and recording (a few ms per run) and its steps are cut at the output grid, which solve_ivp's
t_eval interpolates: both favour the peers slightly. Process times of this process on a shared
machine: read the ratios of one run, not absolute times across runs.

Writes results/benchmarks/peers.csv (every run) and peers.json (the ratios and settings).
"""
from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Callable

import fmpy
import numpy as np
import scipy.integrate
from scipy.integrate import solve_ivp

from cvfmu.engine.methods import as_dense
from cvfmu.fmi.build import build_model_fmu
from cvfmu.symbolic import compile_model, load_model_file

from benchmarks.timing import Stopwatch, repeat
from tests.references import nfourbar as reference_nfourbar
from tests.references import pendulum as reference_pendulum
from tests.references import slider_crank as reference_slider_crank

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"

RESULTS = ROOT / "results" / "benchmarks"
RTOLS = tuple(10.0 ** -k for k in (3, 4.5, 6, 7.5, 9, 10.5, 12))
ATOL_RATIO = 1e-2
TARGETS = (1e-6, 1e-9)
BAUMGARTE_FACTOR = 10.0   # alpha = beta = factor * omega
SWEEP_CAP = 3.0           # CPU s: a sweep stops after its first run slower than this
RUN_LIMIT = 10.0          # CPU s: a peer run still going after this gives up
REPEAT_BELOW = 0.3        # CPU s: runs faster than this are repeated (best of 3)


@dataclasses.dataclass
class Problem:
    """One benchmark: its model, run, compared quantities and reference."""

    name: str
    title: str
    model: Callable[[], object]      # -> a Model or a model file path
    t_end: float
    interval: float                  # output grid (the FMU's communication step)
    compared: tuple[str, ...]        # coordinates or outputs compared with the reference
    reference: Callable               # times -> (len(times), len(compared)), or end values
    error_text: str
    omega: float                     # fastest angular frequency of the motion [rad/s]
    at_end: bool = False             # the reference is an end value only
    norm: str = "max"                # "max": max abs over compared; "hypot": point distance
    energy: str | None = None        # a conserved output, for the drift
    targets: tuple[float, ...] = TARGETS
    source: Path | None = None       # the model file that must exist


def _load_maker(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(f"peers_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return getattr(module, name)


def _nfourbar(N: int) -> Problem:
    def reference(t):
        x, y, _, _ = reference_nfourbar.b0_history(np.asarray(t), N=N)
        return np.column_stack([x, y])

    return Problem(
        f"nfourbar{N}", f"IFToMM A02, N = {N}, 5 s through the flat positions",
        lambda: _load_maker(MODELS / "benchmarks" / "nfourbar.py", "nfourbar")(N), 5.0, 0.25,
        ("xB0", "yB0"), reference, "max |B0 - hand reduction| [m] on a 0.25 s grid",
        omega=math.sqrt(9.81), norm="hypot", energy="energy",
        source=MODELS / "benchmarks" / "nfourbar.py")


def _slider_reference(t):
    p = reference_slider_crank
    theta, _ = p.theta_history(np.asarray(t), p.THETA0, p.OMEGA0, **p.DEFAULTS)
    return p.position(theta, p.DEFAULTS["r"], p.DEFAULTS["l"])[1][:, None]


# the test set's published end values: Andrews' from tests/references/andrews.py (PSIDE at 1e-14,
# good to about 1.5e-9 in beta, Theta), the car axis' 21-digit ones (deTestSet's
# R/ex_reference.R)
try:
    from tests.references.andrews import TEST_SET_Q as ANDREWS_Q
except ImportError:  # the model and its reference arrive together
    ANDREWS_Q = None
CARAXIS_P = np.array([0.493455784275402809122e-1, 0.496989460230171153861,
                      0.104174252488542151681e1, 0.373911027265361256927])

PROBLEMS = [
    Problem("pendulum", "IFToMM A01, 20 s (8.4 periods)",
            lambda: MODELS / "benchmarks" / "pendulum.py", 20.0, 0.5, ("x", "y"),
            lambda t: np.column_stack(reference_pendulum.position(np.asarray(t))),
            "max |(x, y) - closed form| [m] on a 0.5 s grid", omega=math.sqrt(9.81),
            norm="hypot", energy="energy"),
    Problem("slider_crank", "slider-crank, 10 s (16 turns), no torque",
            lambda: MODELS / "slider_crank.py", 10.0, 0.25, ("x_slider",), _slider_reference,
            "max |x_slider - 1-dof reduction| [m] on a 0.25 s grid", omega=10.0,
            energy="KE"),
    _nfourbar(2),
    _nfourbar(5),
    Problem("andrews", "Andrews' squeezer, 0.03 s",
            lambda: MODELS / "benchmarks" / "andrews.py", 0.03, 0.003,
            ("beta", "Theta", "gamma", "Phi", "delta", "Omega", "epsilon"),
            lambda t: ANDREWS_Q, "max |q(0.03) - test set| [rad]",
            omega=2 * math.pi * 2.5 / 0.03, at_end=True, energy="energy",
            targets=(1e-6, 1e-8),  # the reference holds 1.5e-9: no tighter target
            source=MODELS / "benchmarks" / "andrews.py"),
    Problem("caraxis", "car axis, 3 s, rheonomic constraint",
            lambda: MODELS / "benchmarks" / "caraxis.py", 3.0, 0.1, ("xl", "yl", "xr", "yr"),
            lambda t: CARAXIS_P, "max |p(3) - test set| [m]",
            omega=math.sqrt(1 / 5e-4),  # the unit springs on the 5e-4 kg masses
            at_end=True, source=MODELS / "benchmarks" / "caraxis.py"),
]

CVFMU = {  # label -> FMU start values besides the tolerances
    "cvfmu reimpose DOP853": {"method": "reimpose", "integrator": "DOP853"},
    "cvfmu reimpose+pp DOP853": {"method": "reimpose", "integrator": "DOP853",
                                 "project_positions": True},
    "cvfmu reimpose+pp K-M": {"method": "reimpose", "integrator": "kutta_merson",
                              "project_positions": True},
}
PEERS = {  # label -> (solve_ivp method, Baumgarte)
    "scipy Radau": ("Radau", False),
    "scipy BDF": ("BDF", False),
    "scipy Radau+Baumgarte": ("Radau", True),
    "scipy BDF+Baumgarte": ("BDF", True),
    "scipy DOP853 (control)": ("DOP853", False),
}


# -- one run of each kind ----------------------------------------------------------------------
@dataclasses.dataclass
class Run:
    problem: str
    solver: str
    rtol: float
    status: str = "ok"
    message: str = ""
    cpu: float = math.nan
    steps: int = 0
    n_rhs: int = 0
    error: float = math.nan
    mescd: float = math.nan
    max_residual: float = math.nan    # max |G u - g| on the output grid
    max_phi: float = math.nan         # max |Phi| on the output grid
    energy_drift: float = math.nan    # max |E - E(0)| on the output grid


def best_of(run_once):
    """(result, best CPU) of repeated calls: five below 0.1 s (the fastest runs are the
    noisiest), three below REPEAT_BELOW, else one."""
    runs = repeat(run_once, times=5, until=lambda runs: (
        runs.best > REPEAT_BELOW or getattr(runs.result, "failed", False)
        or (len(runs.cpu) >= 3 and runs.best > 0.1)))
    return runs.result, runs.best


class History:
    """(t, q, u) rows of a run on the output grid, or the reason it has none."""

    def __init__(self, t, q, u, steps, n_rhs, failed=False, message=""):
        self.t, self.q, self.u = t, q, u
        self.steps, self.n_rhs, self.failed, self.message = steps, n_rhs, failed, message


def start_state(mech):
    q = np.array([s.start for s in mech.coordinates], dtype=float)
    u = np.array([s.start for s in mech.speeds], dtype=float)
    if type(mech).consistent_start_default:  # as the FMU starts it
        q, u = mech.consistent_start(q, u, mech.input_start())
    return q, u


def grid(problem: Problem) -> np.ndarray:
    n = int(round(problem.t_end / problem.interval))
    return np.linspace(0.0, problem.t_end, n + 1)


def run_fmu(folder, md, mech, problem: Problem, options: dict, rtol: float) -> History:
    q_names = [s.name for s in mech.coordinates]
    u_names = [s.name for s in mech.speeds]
    names = q_names + u_names + ["n_steps", "n_rhs"]
    try:
        r = fmpy.simulate_fmu(folder, model_description=md, stop_time=problem.t_end,
                              output_interval=problem.interval, output=names,
                              start_values={**options, "rtol": rtol, "atol": rtol * ATOL_RATIO,
                                            "outputs": " ".join(names)})
    except Exception as exc:  # noqa: BLE001 - fmpy raises bare Exception on an FMI error
        return History(None, None, None, 0, 0, True, f"{type(exc).__name__}: {exc}")
    t = np.asarray(r["time"])
    q = np.column_stack([r[n] for n in q_names])
    u = np.column_stack([r[n] for n in u_names])
    done = math.isclose(t[-1], problem.t_end, rel_tol=1e-9)
    return History(t, q, u, int(r["n_steps"][-1]), int(r["n_rhs"][-1]), not done,
                   "" if done else f"the FMU stopped at t = {t[-1]:.6g} s")


class GaveUp(Exception):
    pass


def run_peer(mech, problem: Problem, method: str, baumgarte: bool, rtol: float) -> History:
    """solve_ivp on the index-1 form, optionally Baumgarte-stabilized."""
    w = mech.input_start()
    nq, n = len(mech.coordinates), len(mech.speeds)
    h = mech.n_holonomic
    a = BAUMGARTE_FACTOR * problem.omega
    q0, u0 = start_state(mech)
    calls = [0]
    watch = Stopwatch()

    def rhs(t, y):
        calls[0] += 1
        if calls[0] % 1000 == 0 and watch.cpu > RUN_LIMIT:
            raise GaveUp(f"gave up after {RUN_LIMIT:.0f} s CPU at t = {t:.6g} s")
        q, u = y[:nq], y[nq:]
        qdot, M, f, G, gamma = mech.dynamics(t, q, u, w)
        M, G = as_dense(M), as_dense(G)  # a large model's sparse path: the KKT matrix is dense
        if baumgarte:
            _, g = mech.constraints(t, q, w)
            gamma = gamma - 2.0 * a * (G @ u - g)
            if h:
                gamma[:h] -= a * a * mech.holonomic(t, q, w)[0]
        m = G.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n], K[:n, n:], K[n:, :n] = M, G.T, G
        x = np.linalg.solve(K, np.concatenate([f, gamma]))
        return np.concatenate([qdot, x[:n]])

    accepted = [0]

    class Counting(getattr(scipy.integrate, method)):  # solve_ivp does not report accepted steps
        def _step_impl(self):
            ok, message = super()._step_impl()
            accepted[0] += ok
            return ok, message

    t_eval = grid(problem)
    try:
        # near a singular saddle-point matrix the difference Jacobian overflows: the run's
        # failure is reported below, the warnings would only repeat it
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            sol = solve_ivp(rhs, (0.0, problem.t_end), np.concatenate([q0, u0]),
                            method=Counting, rtol=rtol, atol=rtol * ATOL_RATIO, t_eval=t_eval)
    except (GaveUp, np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
        return History(None, None, None, accepted[0], calls[0], True,
                       f"{type(exc).__name__}: {exc}")
    if sol.status != 0 or len(sol.t) < len(t_eval):
        return History(None, None, None, accepted[0], calls[0], True,
                       f"solve_ivp: {sol.message}")
    return History(sol.t, sol.y[:nq].T, sol.y[nq:].T, accepted[0], calls[0])


# -- what a run reached ------------------------------------------------------------------------
def value_of(mech, name, t, q, u, w):
    coords = [s.name for s in mech.coordinates]
    if name in coords:
        return q[coords.index(name)]
    return mech.outputs(t, q, u, w, {name})[name]


def assess(run: Run, hist: History, mech, problem: Problem, reference) -> Run:
    run.steps, run.n_rhs = hist.steps, hist.n_rhs
    if hist.failed:
        run.status, run.message = "failed", hist.message
        return run
    w = mech.input_start()
    rows = range(len(hist.t))
    values = np.array([[value_of(mech, name, hist.t[i], hist.q[i], hist.u[i], w)
                        for name in problem.compared] for i in rows])
    if not np.all(np.isfinite(values)):
        run.status, run.message = "failed", "non-finite outputs"
        return run
    if problem.at_end:
        diff, ref = values[-1:] - reference, np.atleast_2d(reference)
    else:
        diff, ref = values - reference, reference
    dist = np.hypot.reduce(diff, axis=1) if problem.norm == "hypot" else np.abs(diff).max(1)
    run.error = float(dist.max())
    scaled = np.abs(diff) / (ATOL_RATIO + np.abs(ref))
    run.mescd = float(-np.log10(max(scaled.max(), 1e-300)))
    residual, phi = [], []
    for i in rows:
        G, g = mech.constraints(hist.t[i], hist.q[i], w)
        residual.append(np.max(np.abs(G @ hist.u[i] - g), initial=0.0))
        hol = mech.holonomic(hist.t[i], hist.q[i], w)
        phi.append(np.max(np.abs(hol[0]), initial=0.0) if hol is not None else 0.0)
    run.max_residual, run.max_phi = float(max(residual)), float(max(phi))
    if problem.energy:
        e = np.array([value_of(mech, problem.energy, hist.t[i], hist.q[i], hist.u[i], w)
                      for i in rows])
        run.energy_drift = float(np.max(np.abs(e - e[0])))
    return run


# -- matched accuracy --------------------------------------------------------------------------
def pareto(runs: list[Run]) -> list[tuple[float, float]]:
    """(error, CPU) of the runs no other run beats in both, by increasing CPU."""
    points = sorted((r.cpu, r.error) for r in runs
                    if r.status == "ok" and r.error > 0 and math.isfinite(r.error))
    front, best = [], math.inf
    for cpu, err in points:
        if err < best:
            front.append((err, cpu))
            best = err
    return front


def cpu_at(runs: list[Run], target: float) -> tuple[float, str]:
    """(CPU at error ``target`` interpolated in log-log along the front, "" or "<=" where
    even the cheapest run was more accurate than the target); NaN if never reached."""
    front = pareto(runs)
    if not front or front[-1][0] > target:
        return math.nan, ""
    if front[0][0] <= target:
        return front[0][1], "<="
    for (e0, c0), (e1, c1) in zip(front, front[1:]):
        if e0 > target >= e1:
            x = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(c0) + x * (math.log(c1) - math.log(c0))), ""
    return math.nan, ""


# -- the sweep ---------------------------------------------------------------------------------
def sweep(problem: Problem, dest: Path, rtols, log) -> list[Run] | str:
    if problem.source is not None and not problem.source.is_file():
        return f"not built: file missing ({problem.source.relative_to(ROOT)})"
    model = problem.model()
    if isinstance(model, Path):
        if not model.is_file():
            return f"not built: file missing ({model.relative_to(ROOT)})"
        model = load_model_file(model)
    cls, _ = compile_model(model)
    fmu = build_model_fmu(model, dest)
    folder = fmpy.extract(str(fmu), unzipdir=str(dest / f"{problem.name}_unzipped"))
    md = fmpy.read_model_description(folder)
    mech = cls()
    times = grid(problem)
    reference = problem.reference(times)
    runs = []
    solvers = [(label, lambda r, o=opts: run_fmu(folder, md, mech, problem, o, r))
               for label, opts in CVFMU.items()]
    solvers += [(label, lambda r, m=m, b=b: run_peer(mech, problem, m, b, r))
                for label, (m, b) in PEERS.items()]
    for label, solve in solvers:
        for rtol in rtols:
            hist, cpu = best_of(lambda: solve(rtol))
            run = assess(Run(problem.name, label, rtol), hist, mech, problem, reference)
            run.cpu = cpu
            runs.append(run)
            log(f"   {label:24} rtol {rtol:7.1e}  {run.status:6}  err {run.error:8.1e}  "
                f"CPU {cpu * 1e3:8.1f} ms  steps {run.steps:6d}  rhs {run.n_rhs:7d}  "
                f"|Gu-g| {run.max_residual:8.1e}  |Phi| {run.max_phi:8.1e}  "
                f"dE {run.energy_drift:8.1e}  {run.message[:60]}")
            failed_twice = run.status != "ok" and (rtol < RTOLS[1] or runs[-2].status != "ok")
            if cpu > SWEEP_CAP or failed_twice or run.error < min(problem.targets) / 3:
                break  # tighter tolerances would only cost more, or tell nothing new
    return runs


def ratios(problem: Problem, runs: list[Run]) -> dict:
    by_solver = {}
    for r in runs:
        by_solver.setdefault(r.solver, []).append(r)
    out = {}
    for target in problem.targets:
        cv = {label: cpu_at(by_solver.get(label, []), target) for label in CVFMU}
        reached = {k: v for k, v in cv.items() if math.isfinite(v[0])}
        entry = {"cvfmu_cpu": {k: v[0] for k, v in cv.items()}}
        if reached:
            best = min(reached, key=lambda k: reached[k][0])
            base, base_flag = reached[best]
            entry.update(cvfmu_best=best, cvfmu_best_cpu=base, cvfmu_bound=base_flag)
        else:
            best, base, base_flag = None, math.nan, ""
            entry.update(cvfmu_best=None, cvfmu_best_cpu=math.nan, cvfmu_bound="")
        entry["peers"] = {}
        for label in PEERS:
            cpu, flag = cpu_at(by_solver.get(label, []), target)
            entry["peers"][label] = {"cpu": cpu, "ratio": cpu / base if base else math.nan,
                                     "bound": flag}
        out[f"{target:.0e}"] = entry
    return out


def fmt_ratio(value: dict, base_flag: str) -> str:
    r = value["ratio"]
    if not math.isfinite(r):
        return "-"
    mark = ">=" if base_flag == "<=" and value["bound"] != "<=" else (
        "<=" if value["bound"] == "<=" and base_flag != "<=" else "")
    return f"{mark}{r:.3g}x"


def report(problem: Problem, runs: list[Run], table: dict) -> None:
    print(f"{problem.name}: {problem.title}; error = {problem.error_text}; Baumgarte "
          f"alpha = beta = {BAUMGARTE_FACTOR * problem.omega:.3g} 1/s")
    short = {label: label.replace("scipy ", "").replace("+Baumgarte", "+B")
             .replace(" (control)", "") for label in PEERS}
    print(f"   {'target':>7} {'cvfmu best':>27} {'CPU ms':>8} "
          + " ".join(f"{short[p]:>10}" for p in PEERS))
    for target, entry in table.items():
        best = entry["cvfmu_best"] or "none reached"
        print(f"   {target:>7} {best.replace('cvfmu ', ''):>27} "
              f"{entry['cvfmu_best_cpu'] * 1e3:8.1f} "
              + " ".join(f"{fmt_ratio(entry['peers'][p], entry['cvfmu_bound']):>10}"
                         for p in PEERS))
    # what each solver leaves of the constraints and the energy at rtol 1e-9 (or the nearest)
    print(f"   at rtol 1e-9 (or the nearest run):  {'solver':24} {'err':>8} {'|Gu-g|':>8} "
          f"{'|Phi|':>8} {'dE':>8} {'mescd':>6}")
    for label in list(CVFMU) + list(PEERS):
        mine = [r for r in runs if r.solver == label and r.status == "ok"]
        if not mine:
            failed = [r for r in runs if r.solver == label]
            print(f"   {'':36}{label:24} failed: {failed[0].message[:70] if failed else ''}")
            continue
        r = min(mine, key=lambda r: abs(math.log(r.rtol / 1e-9)))
        print(f"   {'':36}{label:24} {r.error:8.1e} {r.max_residual:8.1e} {r.max_phi:8.1e} "
              f"{r.energy_drift:8.1e} {r.mescd:6.2f}" + ("" if r.rtol == 1e-9 else
                                                     f"  (rtol {r.rtol:.0e})"))


def finite(value):
    """``value`` with NaN and infinities as null, so the JSON is standard."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv):
    quick = "--quick" in argv
    rtols = RTOLS[::2] if quick else RTOLS
    verbose = "--verbose" in argv
    log = print if verbose else (lambda *_: None)
    RESULTS.mkdir(parents=True, exist_ok=True)
    wall = Stopwatch()
    all_runs, summary = [], {"settings": {
        "rtols": list(rtols), "atol": "rtol * 1e-2", "targets": list(TARGETS),
        "baumgarte": f"alpha = beta = {BAUMGARTE_FACTOR:g} * omega (critically damped)",
        "cpu": "time.process_time in this process; best of 5 repeats below 0.1 s, of 3 "
               "below 0.3 s"}, "problems": {}}
    with tempfile.TemporaryDirectory(prefix="cvfmu_peers_") as tmp:
        chosen = [a for a in argv if not a.startswith("--")]
        for problem in (p for p in PROBLEMS if not chosen or p.name in chosen):
            problem_watch = Stopwatch()
            runs = sweep(problem, Path(tmp), rtols, log)
            if isinstance(runs, str):
                print(f"{problem.name}: {runs}")
                summary["problems"][problem.name] = {"skipped": runs}
                continue
            table = ratios(problem, runs)
            report(problem, runs, table)
            print(f"   ({problem_watch.wall:.0f} s)", flush=True)
            all_runs += runs
            summary["problems"][problem.name] = {
                "title": problem.title, "error": problem.error_text,
                "baumgarte_gain": BAUMGARTE_FACTOR * problem.omega, "at_matched_error": table}
    fields = [f.name for f in dataclasses.fields(Run)]
    with open(RESULTS / "peers.csv", "w", newline="") as out:
        writer = csv.DictWriter(out, fieldnames=fields)
        writer.writeheader()
        for r in all_runs:
            writer.writerow(dataclasses.asdict(r))
    summary["wall_time_s"] = wall.wall
    (RESULTS / "peers.json").write_text(json.dumps(finite(summary), indent=1) + "\n")
    print(f"wrote {RESULTS.relative_to(ROOT)}/peers.csv and peers.json "
          f"({summary['wall_time_s']:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
