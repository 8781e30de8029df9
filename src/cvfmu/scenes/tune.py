"""The accuracy a scene needs at the least cost: ``cvfmu tune`` searches, for each method x
integrator, the loosest tolerance that meets the scene's targets, picks the cheapest, and
proves the pick in a fresh process.

Targets bound the measures a study computes of a run (:func:`.measures.measure_names`):
``err_KE <= 1e-8``, ``max_abs_V <= 1e-10``, ``mescd >= 8``. The tolerance is searched in log
space between the loosest and the tightest rtol of the range (atol tied to it as in the
study), by scipy's Brent root finder on the worst target's margin in digits: the boundary
where the targets start to hold, bracketed to ``resolution`` decades. Every run is a study
point (:func:`.study.point`), run and kept by the study's :class:`.study.Points` (cache,
resume, cores or Dask), so a search resumes after a kill and shares its runs with a study.
:func:`tune_space` searches any rows made and run alike: a chain's component's
(:mod:`cvfmu.chains.tune`) are.

The cost is the run's right-hand-side evaluations (``rhs``, deterministic) or its CPU time
(``cpu``: the median of ``repeats`` runs of each candidate pick). Each method x integrator
is one search, the searches run side by side.
"""
from __future__ import annotations

import csv
import json
import math
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from scipy.optimize import brentq

from . import scenario as scenarios
from . import study
from . import targets as targeting
from .measures import measure_names
from .progress import Progress
from .schema import TUNE
from ..errors import ScenarioError

COSTS = {"rhs": "right-hand-side evaluations", "cpu": "CPU time [s]"}


@dataclass
class Search:
    """The search of one method x integrator: every run tried (by -log10 rtol), the pick
    (the loosest run that meets every target) and the run just looser that misses one."""
    method: str
    integrator: str
    tried: dict[float, dict] = field(default_factory=dict)
    pick: dict | None = None
    looser: dict | None = None
    cost: float = math.nan

    @property
    def name(self) -> str:
        return f"{self.method}/{self.integrator}"


def load(path: Path | str, fmu_dir: Path | str = "fmus", targets: list[str] | None = None,
         space: dict | None = None) -> tuple[scenarios.Scenario, dict, dict]:
    """(scene, study spec, tune spec) of a scene; ``targets`` (the command line's) replace
    the [tune] table's, and so do the keys of ``space`` (``methods``, ``integrators``,
    ``rtols``). Raises :class:`ScenarioError` with every problem, one line each."""
    examined = scenarios.examine(path, fmu_dir)
    problems = examined.problems
    s = examined.scenario
    if s is None:
        raise ScenarioError(problems)
    table = {**TUNE.defaults, **s.tune}
    given = {k: v for k, v in (space or {}).items() if v is not None}
    if targets:
        given["targets"] = list(targets)
    if given:
        table.update(given)
        problems += targeting.tune_problems(s, given)
    if not table["targets"]:
        problems.append(f"{s.path}: tune: no targets: give them in the scene's [tune] table "
                        f"(targets = [\"{measure_names(s)[0]} <= 1e-10\"]) or with "
                        f"--target")
    choices = study._choices(s.fmu, "method"), study._choices(s.fmu, "integrator")
    table["methods"] = table["methods"] or choices[0]
    table["integrators"] = table["integrators"] or choices[1]
    try:
        spec = study.study_spec(s, {**s.study, "methods": table["methods"],
                                    "integrators": table["integrators"]})
    except ScenarioError as exc:
        problems += [p for p in exc.problems if p not in problems]
        spec = None
    if problems:
        raise ScenarioError(problems)
    table["targets"] = [targeting.parse_target(t) for t in table["targets"]]
    return s, spec, table


def measures(row: dict) -> dict[str, float]:
    """A finished row's measures by the names of study.csv's columns."""
    return study.table_rows([row])[0]


def margin(row: dict, targets) -> float:
    """The worst target's margin in digits: > 0 where the run misses one."""
    values = measures(row)
    return max(t.margin(values.get(t.measure, math.nan)) for t in targets)


def meets(row: dict, targets) -> bool:
    values = measures(row)
    return row.get("status") == "ok" and all(t.met(values.get(t.measure, math.nan))
                                             for t in targets)


def _rtol(x: float) -> float:
    """The tolerance at -log10 rtol = x, to three digits (a setting a person can write)."""
    return float(f"{10.0 ** -x:.3g}")


def search(make_row, tune, method, integrator, pool: study.Points,
           shown: Progress | None = None) -> Search:
    """The loosest rtol of the range at which this method x integrator meets every target,
    bracketed to the tune spec's resolution (in decades); ``make_row(method, integrator,
    rtol)`` is the row of one run (a study point, or a chain's); ``shown`` the progress
    each run is said to."""
    found = Search(method, integrator)
    targets = tune["targets"]
    shown = shown or Progress("", enabled=False)

    def run(x: float) -> dict:
        rtol = _rtol(x)
        row = make_row(method, integrator, rtol)
        shown.running(study.point_label(row))
        row = pool.run([row], done=_said(shown))[0]
        found.tried[-math.log10(rtol)] = row
        return row

    def worst(x: float) -> float:
        row = run(x)
        return margin(row, targets) if row.get("status") == "ok" else targeting.MARGIN_CAP

    loose, tight = (-math.log10(r) for r in tune["rtols"])
    if worst(loose) > 0:
        # a tolerance too tight for the integrator fails the run (it says nothing of the
        # targets): the tight end steps back by half-decades to one that finishes
        while run(tight).get("status") != "ok" and tight - 0.5 > loose:
            tight -= 0.5
        if worst(tight) <= 0:
            brentq(worst, loose, tight, xtol=tune["resolution"])  # bracket < resolution
    ok = sorted(x for x, r in found.tried.items() if meets(r, targets))
    if ok:
        found.pick = found.tried[ok[0]]
        missing = [x for x in found.tried if x < ok[0]]
        found.looser = found.tried[max(missing)] if missing else None
    return found


def _said(shown: Progress):
    """``done(row)`` for :meth:`.study.Points.run`: each finished row said to ``shown``."""
    return lambda row: shown.finished(study.point_label(row), study.outcome(row))


def cost(make_row, found: Search, kind: str, repeats: int, pool: study.Points,
         shown: Progress | None = None) -> float:
    """The cost of a search's pick: its RHS evaluations, or the median CPU time of
    ``repeats`` runs (the pick and copies of its row that differ in their repeat number)."""
    if kind == "rhs":
        return float(found.pick["n_rhs"])
    base = make_row(found.method, found.integrator, found.pick["start_values"]["rtol"])
    copies = [dict(base, repeat=i, key=study._key([base["key"], i])) for i in range(1, repeats)]
    again = pool.run(copies, done=_said(shown) if shown else None) if copies else []
    return statistics.median([found.pick["cpu_time"]] + [r["cpu_time"] for r in again])


def prove(rows: list[dict], out: Path, results: Path) -> list[dict]:
    """The rows run again in a fresh process (``cvfmu study --regenerate``): their measures
    as that process prints them."""
    folder = out / "proof"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for row in rows:
        files.append(folder / f"{row['key']}.json")
        files[-1].write_text(json.dumps(row))
    done = subprocess.run([sys.executable, "-m", "cvfmu.cli", "study", "--regenerate",
                           "--results", str(results), *map(str, files)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"the proving run failed: {done.stderr.strip()[-2000:]}")
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


def check_cost(cost_kind: str, repeats: int) -> None:
    if cost_kind not in COSTS:
        raise ValueError(f"cost {cost_kind!r} must be one of {', '.join(COSTS)}")
    if repeats < 1:
        raise ValueError(f"repeats = {repeats!r} must be at least 1")


def run_tune(path: Path | str, results: Path | str = "results", fmu_dir="fmus",
             targets: list[str] | None = None, cost_kind: str = "rhs", repeats: int = 3,
             workers: int | None = None, scheduler: str | None = None,
             space: dict | None = None, progress: bool = True) -> dict:
    """Search, pick, prove; write the table, the TOML snippet, the start values and the
    figure to ``results/tune/<scene>/``; return what was found (see ``tune.json``); with
    ``progress``, say what it tries and each run as it finishes (:mod:`.progress`)."""
    check_cost(cost_kind, repeats)
    s, spec, tune = load(path, fmu_dir, targets, space)
    return tune_space(s.name, lambda m, i, r: study.point(s, spec, m, i, r), tune,
                      Path(results), cost_kind, repeats, workers, scheduler,
                      progress=progress)


def tune_space(name: str, make_row, tune: dict, results: Path, cost_kind: str = "rhs",
               repeats: int = 3, workers: int | None = None, scheduler: str | None = None,
               runner=None, progress: bool = True) -> dict:
    """The search over ``tune``'s methods x integrators, its pick proved; the outputs in
    ``results/tune/<name>/``. ``make_row`` and ``runner`` (:class:`.study.Points`) make
    and run one run's row: a scene's study points by default, a chain's otherwise."""
    out = Path(results) / "tune" / name
    combos = [(m, i) for m in tune["methods"] for i in tune["integrators"]]
    shown = Progress(f"tune {name}", unit="run", enabled=progress)
    shown.say(_plan(combos, tune))  # said at once: the first run may take minutes
    with shown, study.Points(out / "runs", Path(results) / "study" / "references", workers,
                             scheduler, runner=runner) as pool:
        with ThreadPoolExecutor(max_workers=len(combos)) as threads:
            searches = list(threads.map(lambda c: search(make_row, tune, *c, pool, shown),
                                        combos))
        reached = [f for f in searches if f.pick is not None]
        if reached and cost_kind == "cpu" and repeats > 1:
            shown.say(f"timing {len(reached)} picks: the median CPU time of {repeats} runs "
                      f"each")
        for found in reached:
            found.cost = cost(make_row, found, cost_kind, repeats, pool, shown)
        best = min(reached, key=lambda f: f.cost) if reached else None
        if best is not None:
            shown.say(f"pick {best.name}/rtol {best.pick['start_values']['rtol']:g}: proving "
                      f"it in a fresh process")
    summary = {"scene": name, "targets": [t.describe() for t in tune["targets"]],
               "cost": cost_kind, "cost_label": COSTS[cost_kind], "repeats": repeats,
               "runs": sum(len(f.tried) for f in searches),
               "searches": [_search_entry(f, tune) for f in searches]}
    if best is None:
        summary["unreachable"] = _out_of_reach(searches, tune["targets"])
    else:
        proved = prove([best.pick] + ([best.looser] if best.looser else []), out,
                       Path(results))
        summary["pick"] = _pick_entry(best, tune, proved)
        write_pick(best.pick, out, name, summary)
    write_outputs(searches, summary, tune["targets"], out)
    return summary


def _plan(combos: list[tuple[str, str]], tune: dict) -> str:
    """What a tuning is about to try, in one line: the searches and their first runs."""
    loose, tight = tune["rtols"]
    first = ", ".join(f"{m}/{i}/rtol {loose:g}" for m, i in combos[:3])
    return (f"{len(combos)} searches side by side ({', '.join(tune['methods'])} x "
            f"{', '.join(tune['integrators'])}), each from rtol {loose:g} toward {tight:g} "
            f"for {', '.join(t.describe() for t in tune['targets'])}; trying {first}"
            + (", ..." if len(combos) > 3 else "") + " (the reference run first, where none is kept)")


def _search_entry(f: Search, tune) -> dict:
    entry = {"method": f.method, "integrator": f.integrator, "runs": len(f.tried),
             "rtol": f.pick["start_values"]["rtol"] if f.pick else None, "cost": f.cost,
             "looser_rtol": f.looser["start_values"]["rtol"] if f.looser else None}
    if f.pick and f.looser:
        entry["bracket_decades"] = math.log10(entry["looser_rtol"] / entry["rtol"])
    return entry


def _pick_entry(best: Search, tune, proved: list[dict]) -> dict:
    targets = tune["targets"]
    fresh = proved[0]
    entry = {"method": best.method, "integrator": best.integrator,
             "rtol": best.pick["start_values"]["rtol"],
             "atol": best.pick["start_values"]["atol"], "cost": best.cost,
             "n_rhs": best.pick["n_rhs"], "cpu_time": best.pick["cpu_time"],
             "start_values": _start_values(best.pick),
             "measures": {t.measure: measures(best.pick)[t.measure] for t in targets},
             "proof": {"measures": {t.measure: fresh.get(t.measure) for t in targets},
                       "meets": fresh.get("status") == "ok" and all(
                           t.met(fresh.get(t.measure, math.nan)) for t in targets)}}
    if best.looser is None:
        entry["looser"] = (f"the pick is the loosest rtol of the range "
                           f"({tune['rtols'][0]:g}): a looser one may meet the targets too")
    else:
        again = proved[1]
        missed = [t.describe() for t in targets if not t.met(again.get(t.measure, math.nan))]
        entry["looser"] = {"rtol": best.looser["start_values"]["rtol"],
                           "measures": {t.measure: again.get(t.measure) for t in targets},
                           "misses": missed}
    return entry


def _out_of_reach(searches: list[Search], targets) -> dict:
    """Which targets no run met, and the best each reached (with where)."""
    rows = [r for f in searches for r in f.tried.values() if r.get("status") == "ok"]
    entry = {"targets": [], "best": {}}
    for t in targets:
        values = [(measures(r).get(t.measure, math.nan), r) for r in rows]
        values = [(v, r) for v, r in values if not math.isnan(v)]
        if not values:
            entry["best"][t.measure] = None
            entry["targets"].append(t.describe())
            continue
        v, r = (max if t.op == ">=" else min)(values, key=lambda p: p[0])
        entry["best"][t.measure] = {"value": v, "method": r["start_values"]["method"],
                                    "integrator": r["start_values"]["integrator"],
                                    "rtol": r["start_values"]["rtol"]}
        if not t.met(v):
            entry["targets"].append(t.describe())
    if not entry["targets"]:  # each met by some run, never all by one
        entry["together"] = "every target is met by some run, but no run meets them all"
    return entry


def _start_values(row: dict) -> dict:
    return {k: v for k, v in row["start_values"].items() if k != "outputs"}


def _toml_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return json.dumps(x)
    return repr(x)


def write_pick(row: dict, out: Path, name: str, summary: dict) -> None:
    """The pick as a TOML variant a scene can include and as fmpy start values (JSON)."""
    out.mkdir(parents=True, exist_ok=True)
    values = _start_values(row)
    lines = [f"# cvfmu tune {name}: the cheapest setting found that meets "
             f"{', '.join(summary['targets'])} (cost: {summary['cost_label']})",
             "[[variants]]", 'name = "tuned"', "[variants.parameters]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    (out / "pick.toml").write_text("\n".join(lines) + "\n")
    (out / "start_values.json").write_text(json.dumps(values, indent=2) + "\n")


def candidate_rows(searches: list[Search], summary: dict, targets) -> list[dict]:
    """One row per run tried: method, integrator, rtol, each target's measure, the cost,
    whether it meets every target and its role (pick, looser, the overall pick)."""
    pick = summary.get("pick")
    names = list(dict.fromkeys(t.measure for t in targets))
    flat = []
    for f in searches:
        for x in sorted(f.tried):
            r = f.tried[x]
            values = measures(r)
            role = ""
            if r is f.pick:
                role = "pick" if pick and (pick["method"], pick["integrator"]) == (
                    f.method, f.integrator) else "best of its search"
            elif r is f.looser:
                role = "next looser"
            entry = {"method": f.method, "integrator": f.integrator,
                     "rtol": r["start_values"]["rtol"], "status": r.get("status", "")}
            entry.update({n: values.get(n, math.nan) for n in names})
            entry.update(n_rhs=values["n_rhs"], cpu_time=values["cpu_time"],
                         meets=meets(r, targets), role=role, key=r["key"])
            flat.append(entry)
    return flat


def write_outputs(searches: list[Search], summary: dict, targets, out: Path) -> None:
    from . import tune_figure

    out.mkdir(parents=True, exist_ok=True)
    flat = candidate_rows(searches, summary, targets)
    columns = list(flat[0]) if flat else []
    with open(out / "candidates.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(flat)
    lines = [f"# Tuning: {summary['scene']}", "",
             f"Targets: {', '.join(summary['targets'])}. Cost: {summary['cost_label']}"
             + (f" (median of {summary['repeats']} runs of each pick)"
                if summary["cost"] == "cpu" else "") + f". Runs: {summary['runs']}.", "",
             "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(study._cell(e[c]) for c in columns) + " |" for e in flat]
    (out / "tune.md").write_text("\n".join(lines) + "\n")
    (out / "tune.json").write_text(json.dumps(summary, indent=2))
    if flat:
        tune_figure.tune_plot(flat, summary, targets, out / "tune.png",
                              labels=_labels(searches))


def _labels(searches) -> dict | None:
    from . import study_figure

    rows = [r for f in searches for r in f.tried.values()]
    return study_figure.study_axis_labels(rows[0]) if rows else None


def describe(summary: dict) -> list[str]:
    """What was found, in a few lines for the terminal."""
    lines = [f"{summary['scene']}: targets {', '.join(summary['targets'])}; cost "
             f"{summary['cost_label']}; {summary['runs']} runs"]
    for e in summary["searches"]:
        lines.append(f"  {e['method']}/{e['integrator']}: " + (
            f"rtol {e['rtol']:g}, cost {e['cost']:.6g}" if e["rtol"] else "out of reach")
            + f" ({e['runs']} runs)")
    pick = summary.get("pick")
    if pick:
        proof = "meets every target" if pick["proof"]["meets"] else "MISSES a target"
        lines.append(f"pick: {pick['method']}/{pick['integrator']} rtol {pick['rtol']:g} "
                     f"atol {pick['atol']:g}, cost {pick['cost']:.6g}; in a fresh process it "
                     f"{proof}: " + ", ".join(f"{k} = {v:.3g}" for k, v in
                                              pick["proof"]["measures"].items()))
        looser = pick["looser"]
        lines.append(looser if isinstance(looser, str) else
                     f"next looser rtol {looser['rtol']:g} misses "
                     f"{', '.join(looser['misses']) or 'nothing (!)'}")
    else:
        u = summary["unreachable"]
        lines.append("no setting meets every target: out of reach: "
                     + (", ".join(u["targets"]) or u.get("together", "")))
        for name, best in u["best"].items():
            lines.append(f"  best {name}: " + ("no run finished" if best is None else
                         f"{best['value']:.3g} ({best['method']}/{best['integrator']} "
                         f"rtol {best['rtol']:g})"))
    return lines
