"""What accuracy costs in time: work-precision studies of a scene.

``cvfmu study SCENARIO`` sweeps methods x integrators x tolerances for the scene of a scenario
file, each point an FMU run through fmpy, in parallel over the machine's cores (or on a Dask
cluster with ``--scheduler ADDRESS``). Every point is one row: the inputs that define it
(FMU, stop time, step, every start value) and what it measured (CPU time, steps, RHS
evaluations, max ``|V|``, max ``|G u - g|``, the invariant errors, the error against a reference
solution). Finished rows are kept as files, so an interrupted study resumes where it
stopped, and any row can be run again from itself (:func:`run_point`).

The scenario's ``[study]`` table (all keys optional)::

    [study]
    methods = ["none", "baumgarte", "reimpose"]
    integrators = ["kutta_merson", "DOP853", "Radau"]
    rtols = [1e-5, 1e-7, 1e-9]
    atol_per_rtol = 1e-2              # atol = rtol * this
    compare = ["q1", "u1"]            # outputs compared with the reference
    reference = {integrator = "DOP853", rtol = 1e-12, method = "reimpose"}
    energy_balance = {energy = "energy", work = ["W_F"]}  # E - E0 - W + removed energy
    published = {beta = 15.81077119629904, Theta = -15.75637105984298}  # at stop_time
    step = 1.0                        # the communication step of every point (the scene's)

Accuracy at the end is also given as the test set's mixed significant correct digits,
``mescd = -log10(max_i |y_i - y_ref,i| / (atol/rtol + |y_ref,i|))`` over the ``compare``
outputs (or the ``published`` ones), against the `published` end values where given (a test set's
reference) and against the computed reference otherwise.

The reference is computed with its own integrator and tolerance (never the point's), cached
under a key made of everything it depends on, so it cannot be reused for other parameters.
"""
from __future__ import annotations

import contextlib
import copy
import csv
import dataclasses
import functools
import hashlib
import json
import math
import os
import re
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import runner
from . import scenario as scenarios
from ..errors import ScenarioError
from .measures import METRICS, TableRow
from .progress import Progress
from .schema import point_count_problem

def _default(value):
    return dataclasses.field(default_factory=lambda: copy.deepcopy(value))


@dataclasses.dataclass
class StudySpec:
    """A scene's [study] table with its defaults filled in (docs/studies.md, every key)."""
    methods: list[str] = _default(["none", "baumgarte", "reimpose"])
    integrators: list[str] = _default(["kutta_merson", "DOP853", "Radau"])
    rtols: list[float] = _default([1e-5, 1e-7, 1e-9])
    atol_per_rtol: float = 1e-2  # atol = rtol * this
    compare: list[str] | None = None  # outputs compared with the reference
    reference: dict = _default({"integrator": "DOP853", "rtol": 1e-12, "method": "reimpose"})
    energy_balance: dict | None = None  # {energy = ..., work = [...]}
    published: dict | None = None  # output -> its published value at stop_time
    step: float | None = None  # the communication step of every point (default the scene's)


#: the [study] keys and their defaults
DEFAULTS = dataclasses.asdict(StudySpec())


def study_spec(s: scenarios.Scenario, raw: dict) -> StudySpec:
    """The [study] table of a scenario with defaults filled in, checked."""
    where = f"{s.path}: study"
    spec = {**dataclasses.asdict(StudySpec()), **raw}
    for key, option in (("methods", "method"), ("integrators", "integrator")):
        allowed = _choices(s.fmu, option)
        if key not in raw and allowed:  # a default the FMU lacks (a native FMU has no
            # Radau) is no problem of the scene's: the defaults it has, or all its choices
            spec[key] = [x for x in DEFAULTS[key] if x in allowed] or allowed
    problems = [f"{where}: unknown key `{k}`; expected one of {', '.join(DEFAULTS)}"
                for k in raw if k not in DEFAULTS]
    for key in ("methods", "integrators", "rtols"):
        if not isinstance(spec[key], list) or not spec[key]:
            problems.append(f"{where}: key `{key}` = {spec[key]!r} must be a non-empty list")
    if not problems and not all(isinstance(r, (int, float)) and r > 0 for r in spec["rtols"]):
        problems.append(f"{where}: key `rtols` = {spec['rtols']!r} must hold positive numbers")
    for key, option in (("methods", "method"), ("integrators", "integrator")):
        allowed = _choices(s.fmu, option)
        unknown = [x for x in spec[key] if allowed and x not in allowed] \
            if isinstance(spec[key], list) else []
        if unknown:
            problems.append(f"{where}: key `{key}` names {unknown}, which {s.fmu.name} does not "
                            f"have; its {option} choices are {', '.join(allowed)}")
    step = spec["step"]
    if step is not None and not (isinstance(step, (int, float)) and not isinstance(step, bool)
                                 and 0 < step <= s.stop_time):
        problems.append(f"{where}: key `step` = {step!r} must be a communication step in s, "
                        f"positive and at most stop_time = {s.stop_time!r}")
    elif step is not None:
        problems += filter(None, [point_count_problem(where, "step", step, s.stop_time)])
    if spec["compare"] is None:
        spec["compare"] = [n for n in s.outputs if n.startswith(("q", "u", "x"))][:3]
    missing = [n for n in spec["compare"] if n not in s.outputs]
    if missing:
        problems.append(f"{where}: key `compare` names {missing}, which are not among the "
                        f"scenario's `outputs`")
    published = spec["published"]
    if published is not None:
        if not isinstance(published, dict) or not published or not all(
                isinstance(v, (int, float)) for v in published.values()):
            problems.append(f"{where}: key `published` = {published!r} must map outputs to "
                            f"their published values at stop_time")
        else:
            unknown = [n for n in published if n not in s.outputs]
            if unknown:
                problems.append(f"{where}: key `published` names {unknown}, which are not "
                                f"among the scenario's `outputs`")
    if problems:
        raise ScenarioError(problems)
    return StudySpec(**spec)


def _choices(fmu, option: str) -> list[str]:
    """The values an FMU's string option takes, as its cvfmu annotation lists them."""
    from ..fmi import annotation

    return annotation.read(fmu)["choices"].get(option, [])


def load(path: Path | str, fmu_dir: Path | str = "fmus"
         ) -> tuple[scenarios.Scenario, StudySpec]:
    s = scenarios.load(path, fmu_dir)
    return s, study_spec(s, s.study)


@dataclasses.dataclass
class Point(Mapping):
    """One point of a study: everything its run depends on, so that its row file
    (``runs/<key>.json``, these fields) is all :func:`run_point` needs. A mapping of its
    fields, as the row files read back (plain dicts of the same keys) are."""
    scene: str
    fmu: str  # the FMU file, resolved
    stop_time: float
    step: float
    outputs: list[str]
    compare: list[str]
    invariants: dict[str, Any]
    energy_balance: dict | None
    start_values: dict[str, Any]
    reference: dict[str, Any]
    published: dict[str, float] | None
    inputs: dict[str, Any]
    scenario_dir: str  # where input files are read from
    # what the numbers depend on beyond the row's own values: the FMU built (its GUID, new
    # at every build) and the contents of every input file
    identity: dict[str, Any] = dataclasses.field(default_factory=dict)
    key: str = ""  # names the row file: a hash of everything above but the two paths
    note: str = ""  # what the point is in fact (:func:`same_as_another`)

    def __getitem__(self, name: str):
        if name not in self.__dataclass_fields__:
            raise KeyError(name)
        return getattr(self, name)

    def __iter__(self):
        return iter(self.__dataclass_fields__)

    def __len__(self) -> int:
        return len(self.__dataclass_fields__)

    @classmethod
    def of(cls, s: scenarios.Scenario, spec: StudySpec, start: dict) -> Point:
        """The point of a scene run from ``start``, with its identity and key."""
        p = cls(scene=s.name, fmu=str(Path(s.fmu).resolve()), stop_time=s.stop_time,
                step=float(spec.step or s.step), outputs=list(dict.fromkeys(s.outputs)),
                compare=spec.compare, invariants=s.invariants,
                energy_balance=spec.energy_balance, start_values=start,
                reference=spec.reference, published=spec.published, inputs=dict(s.inputs),
                scenario_dir=str(Path(s.path).resolve().parent),
                identity={"fmu_guid": _fmu_guid(s.fmu), "input_files": _input_files(s)})
        p.key = _key({k: v for k, v in p.items()
                      if k not in ("fmu", "scenario_dir", "key", "note")})
        return p


def points(s: scenarios.Scenario, spec: StudySpec) -> list[Point]:
    """One point per method x integrator x tolerance, holding what defines the run."""
    return [point(s, spec, method, integrator, rtol) for method in spec.methods
            for integrator in spec.integrators for rtol in spec.rtols]


def point(s: scenarios.Scenario, spec: StudySpec, method: str, integrator: str,
          rtol: float) -> Point:
    """The point of one run: the scene with this method, integrator and tolerance (atol tied
    to rtol by the spec's ``atol_per_rtol``); a ``note`` where the method's parameters make
    it another method (:func:`same_as_another`)."""
    start = {**s.parameters, "method": method, "integrator": integrator,
             "rtol": float(rtol), "atol": float(rtol) * spec.atol_per_rtol}
    start.update(_variant_parameters(s, method))
    p = Point.of(s, spec, start)
    p.note = (method == "baumgarte" and same_as_another(
        start, _gain_defaults(str(Path(s.fmu).resolve())))) or ""
    return p


#: an FMU's Baumgarte gains, alpha<k> and beta<k> for each constraint V_k
GAIN = re.compile(r"(alpha|beta)\d+")


@functools.lru_cache(maxsize=32)
def _gain_defaults(fmu: str) -> dict[str, float]:
    """The FMU's Baumgarte gains' start values (read once per FMU file)."""
    from fmpy import read_model_description

    return {v.name: float(v.start) for v in read_model_description(str(fmu)).modelVariables
            if GAIN.fullmatch(v.name)}


def same_as_another(start: dict, gain_defaults: dict) -> str | None:
    """What a run is in fact, where its method's parameters make it another method: Baumgarte
    stabilization with every gain zero is the unstabilized ``none`` (Eq. 4 with alpha = beta
    = 0), step for step."""
    if start.get("method") != "baumgarte" or not gain_defaults:
        return None
    gains = {**gain_defaults, **{k: v for k, v in start.items() if GAIN.fullmatch(k)}}
    if all(float(g) == 0.0 for g in gains.values()):
        return "zero gains = none"
    return None


def _variant_parameters(s, method):
    """Parameters a scenario's variant of the same name adds (Baumgarte gains, say)."""
    for v in s.variants:
        if v.name == method:
            return {k: x for k, x in v.parameters.items() if k != "method"}
    return {}


def _fmu_guid(fmu) -> str:
    from fmpy import read_model_description

    return read_model_description(str(fmu)).guid


def _input_files(s) -> dict[str, str]:
    """sha256 of each input CSV file's contents, by input."""
    return {name: hashlib.sha256((Path(s.path).parent / spec).read_bytes()).hexdigest()
            for name, spec in s.inputs.items() if isinstance(spec, str)}


def _key(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _simulate(row: Mapping, start_values: dict) -> tuple[np.ndarray, float]:
    """An fmpy run of the row's scene with these start values: (result, CPU seconds)."""
    from fmpy import read_model_description

    md = read_model_description(row["fmu"])  # read before the clock starts
    started = time.process_time()
    result = runner.simulate(row["fmu"], start_values, stop_time=row["stop_time"],
                             step=row["step"], outputs=row["outputs"], inputs=row["inputs"],
                             input_folder=row["scenario_dir"], md=md)
    return result, time.process_time() - started


def reference(row: Mapping, spec_reference: dict, cache: Path) -> np.ndarray:
    """The reference solution for a row's scene, from the cache when its key matches."""
    start = {k: v for k, v in row["start_values"].items()
             if k not in ("method", "integrator", "rtol", "atol")
             and not k.startswith(("alpha", "beta"))}
    ref_start = {**start, **spec_reference,
                 "atol": spec_reference.get("atol", spec_reference["rtol"] * 1e-2)}
    identity = {"fmu_model": Path(row["fmu"]).stem, "stop_time": row["stop_time"],
                "step": row["step"], "inputs": row["inputs"], "start_values": ref_start,
                "outputs": row["outputs"], **row["identity"]}
    key = _key(identity)
    path = cache / f"{row['scene']}-{key}.json"
    if path.exists():
        stored = json.loads(path.read_text())
        if stored["identity"] == identity:  # never a stale reference for other parameters
            return _as_array(stored["result"])
    result, _ = _simulate(row, ref_start)
    cache.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"identity": identity, "result": _as_lists(result)}))
    return result


def _as_lists(result):
    return {n: result[n].tolist() for n in result.dtype.names}


def _as_array(columns):
    names = list(columns)
    return np.array(list(zip(*(columns[n] for n in names))),
                    dtype=[(n, float) for n in names])


def run_point(row: Mapping, cache: Path | str) -> dict:
    """Run one row and return it with its measurements (the row is all it needs)."""
    cache = Path(cache)
    out = dict(row)
    try:
        result, cpu = _simulate(row, row["start_values"])
    except Exception as exc:  # a point that fails is a finding, not a crash of the study
        out.update(status="failed", message=str(exc), cpu_time=math.nan)
        return out
    spec_reference = row.get("reference") or DEFAULTS["reference"]
    ref = reference(row, spec_reference, cache)
    out.update(status="ok", message="", cpu_time=cpu,
               t_end=float(result["time"][-1]), n_steps=int(result["n_steps"][-1]),
               n_rhs=int(result["n_rhs"][-1]), max_abs_V=float(result["max_abs_V"][-1]),
               max_residual=float(result["max_residual"][-1]))
    if result["time"][-1] < row["stop_time"] * (1 - 1e-12) and not (
            "stopped" in result.dtype.names and result["stopped"][-1]):
        out.update(status="failed", message=f"stopped at t = {result['time'][-1]:.9g} s")
    out["reference_error"] = _reference_error(result, ref, row["compare"])
    out["mescd"] = _mescd(result, ref, row)
    out["invariant_errors"] = {}
    for name, target in row["invariants"].items():
        err = scenarios.invariant_error(result[name], target)  # x(0) = 0 in a refused run
        out["invariant_errors"][name] = float(np.max(np.abs(err)))
    balance = row.get("energy_balance")
    if balance:
        E = result[balance["energy"]]
        work = sum(result[w] for w in balance["work"])
        out["invariant_errors"]["energy_balance"] = float(np.max(np.abs(
            E - E[0] - work + result["projection_energy"])))
    if out["status"] == "failed":  # measured over a run that did not reach stop_time:
        # no accuracy to report (a refused run's zeros would read as perfect)
        out.update({m: math.nan for m in METRICS if m != "cpu_time"})
        out["invariant_errors"] = {k: math.nan for k in out["invariant_errors"]}
    return out


def _reference_error(result, ref, names) -> float:
    """Largest |x - x_ref| over the communication points both runs reached."""
    n = min(len(result), len(ref))
    t_ok = np.isclose(result["time"][:n], ref["time"][:n], rtol=0, atol=1e-9)
    if "stopped" in result.dtype.names:  # rows after an end event hold the event's state
        t_ok &= (result["stopped"][:n] == 0) & (ref["stopped"][:n] == 0)
    err = [np.max(np.abs(result[k][:n][t_ok] - ref[k][:n][t_ok]), initial=0.0) for k in names]
    return float(max(err, default=0.0))


def _mescd(result, ref, row) -> float:
    """The test set's mixed significant correct digits at the end of the run."""
    if result["time"][-1] < row["stop_time"] * (1 - 1e-12):
        return math.nan
    published = row.get("published")
    if published:
        names, y_ref = list(published), np.array(list(published.values()), dtype=float)
    else:
        names = row["compare"]
        y_ref = np.array([ref[n][-1] for n in names])
    y = np.array([result[n][-1] for n in names])
    ratio = row["start_values"]["atol"] / row["start_values"]["rtol"]
    worst = float(np.max(np.abs(y - y_ref) / (ratio + np.abs(y_ref))))
    return -math.log10(worst) if worst > 0 else math.inf


def run_study(path: Path | str, results: Path | str = "results", fmu_dir="fmus",
              workers: int | None = None, scheduler: str | None = None,
              progress: bool = True) -> list[dict]:
    """Run (or resume) a study; write its rows, CSV, Markdown table and diagrams; with
    ``progress``, say each point as it finishes (:mod:`.progress`)."""
    s, spec = load(path, fmu_dir)
    out = Path(results) / "study" / s.name
    runs = out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    cache = Path(results) / "study" / "references"
    rows = points(s, spec)
    for note in dict.fromkeys(r["note"] for r in rows if r.get("note")):
        print(f"study {s.name}: warning: method baumgarte has {note} (every alpha, beta is "
              f"0: Baumgarte's terms vanish); give it gains in a variant named 'baumgarte'",
              file=sys.stderr)
    with Points(runs, cache, workers, scheduler) as pool:
        kept = len(rows) - len(pool.todo(rows))
        with Progress(f"study {s.name}", len(rows), done=kept, enabled=progress) as shown:
            if kept:
                shown.say(f"{kept} of {len(rows)} points kept from before (runs/)")
            if kept < len(rows):
                ref = spec.reference
                shown.say(f"{len(rows) - kept} points to run, the reference first "
                          f"({ref.get('method')}/{ref.get('integrator')}/rtol "
                          f"{ref.get('rtol'):g}, kept for the next study)")
            finished = pool.run(rows, done=lambda row: shown.finished(point_label(row),
                                                                      outcome(row)))
    finished = [{**f, "note": r.get("note", "")} for f, r in zip(finished, rows)]
    write_outputs(finished, out, s.name)
    return finished


def point_label(row: Mapping) -> str:
    """A point by what sets it apart: ``reimpose/DOP853/rtol 1e-07`` (a tuning's timing
    copies of a pick add ``repeat 1``...)."""
    v = row["start_values"]
    repeat = f" repeat {row['repeat']}" if row.get("repeat") else ""
    return f"{v.get('method')}/{v.get('integrator')}/rtol {v.get('rtol'):g}{repeat}"


def outcome(row: Mapping) -> str:
    """How a finished point ended, in a few words: ``ok (CPU 0.41 s)``, ``failed: ...``."""
    if row.get("status") == "ok":
        return f"ok (CPU {row.get('cpu_time', math.nan):.2f} s)"
    return f"failed: {str(row.get('message', ''))[:80]}"


class Points:
    """Runs rows (:func:`run_point`) on the machine's cores or a Dask cluster, each finished
    one kept as ``runs/<key>.json`` and never run again (a study or a search resumes where
    it stopped). A context manager: the workers live as long as it is open; :meth:`run` may
    be called from several threads at once (one search per thread).

    ``runner`` runs other rows (a chain's, :mod:`cvfmu.chains.tune`): a module-level
    ``run_point(row, cache)`` with a ``reference(row, spec_reference, cache)`` beside it, which
    the first row of each reference runs once before the others go out in parallel."""

    def __init__(self, runs: Path, cache: Path, workers: int | None = None,
                 scheduler: str | None = None, runner=None):
        self.runs, self.cache = Path(runs), Path(cache)
        self.workers, self.scheduler = workers, scheduler
        self.runner = runner or sys.modules[__name__]
        self.runs.mkdir(parents=True, exist_ok=True)
        self._stack = contextlib.ExitStack()

    def __enter__(self):
        if self.scheduler:
            from ..extras import require

            distributed = require("dask.distributed", "dask", "a study with --scheduler")
            client = self._stack.enter_context(distributed.Client(self.scheduler))
            self._submit = lambda row: client.submit(self.runner.run_point, row,
                                                     cache=str(self.cache.resolve()),
                                                     pure=False)
            self._completed = distributed.as_completed
        else:
            pool = self._stack.enter_context(
                ProcessPoolExecutor(max_workers=self.workers or os.cpu_count()))
            self._submit = lambda row: pool.submit(self.runner.run_point, row, self.cache)
            self._completed = as_completed
        self._reference_lock = threading.Lock()
        self._references = set()
        return self

    def __exit__(self, *exc):
        return self._stack.__exit__(*exc)

    def finished(self, row: dict) -> dict | None:
        path = self.runs / f"{row['key']}.json"
        return json.loads(path.read_text()) if path.is_file() else None

    def todo(self, rows: list[dict]) -> list[dict]:
        return [r for r in rows if self.finished(r) is None]

    def run(self, rows: list[dict], done=None) -> list[dict]:
        """The rows with their measurements, in their order: kept ones read, the others
        run in parallel (``done(row)`` called as each finishes)."""
        todo = self.todo(rows)
        if todo:  # the reference first, once, so parallel points do not compute it twice
            self._ensure_reference(todo[0])
        futures = [self._submit(r) for r in todo]
        for future in self._completed(futures):  # each kept as it finishes
            finished = future.result()
            (self.runs / f"{finished['key']}.json").write_text(json.dumps(finished))
            if done:
                done(finished)
        return [self.finished(r) for r in rows]

    def _ensure_reference(self, row):
        with self._reference_lock:
            # rows of one reference differ only in their own settings
            key = _key({k: v for k, v in row.items() if k not in ("start_values", "key",
                                                                  "note", "repeat")})
            if key not in self._references:
                self.runner.reference(row, row["reference"], self.cache)
                self._references.add(key)


def table_rows(rows: list[Mapping]) -> list[dict]:
    """The finished rows as study.csv's lines (:class:`.measures.TableRow`)."""
    return [TableRow.of(r).columns() for r in rows]


def write_outputs(rows: list[dict], out: Path, name: str) -> None:
    from . import study_figure

    flat = table_rows(rows)
    columns = list(dict.fromkeys(k for e in flat for k in e))
    with open(out / "study.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(flat)
    lines = [f"# Work-precision study: {name}", "",
             "Each row is one FMU run through fmpy; `key` names its row file in `runs/`, from "
             "which `cvfmu study --regenerate` runs it again.", "",
             "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for e in flat:
        lines.append("| " + " | ".join(_cell(e.get(c, "")) for c in columns) + " |")
    (out / "study.md").write_text("\n".join(lines) + "\n")
    study_figure.work_precision_plot(
        flat, out / "work_precision.png", title=name,
        labels=study_figure.study_axis_labels(rows[0]) if rows else None)


def _cell(x) -> str:
    if isinstance(x, float):
        return "" if math.isnan(x) else f"{x:.3g}"
    return str(x)
