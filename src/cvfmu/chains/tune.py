"""Tuning one FMU of a chain: the cheapest method, integrator and rtol of one component that
meet targets on the chain's signals (``cvfmu tune CHAIN.ssp --component NAME --target ...``).

A run is the chain in engine fmpy with the component's settings bound on top of the SSD's
bindings. Its measures carry a study's names, so :mod:`cvfmu.scenes.tune` searches, picks and
proves as for a scene: ``reference_error`` is the largest |x - x_ref| over the compared
signals (``element.variable``) at every communication point, against the same chain with the
component at the reference setting; ``max_abs_V`` and ``max_residual`` are the component's
own (largest after any accepted step). The cost is the component's right-hand-side
evaluations (``rhs``) or the CPU time of the whole chain's run (``cpu``).
"""
from __future__ import annotations

import difflib
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np

from . import engines
from . import ssp as chains
from ..errors import ChainError, EngineError
from ..scenes import targets as targeting
from ..scenes.schema import TUNE
from ..scenes import study, tune

MEASURES = ["reference_error", "max_abs_V", "max_residual"]
#: the component's setting of the reference run (the study's, atol tied as in a study)
REFERENCE = {"method": "reimpose", "integrator": "DOP853", "rtol": 1e-12, "atol": 1e-14}
ATOL_PER_RTOL = study.DEFAULTS["atol_per_rtol"]


def load(path: Path | str, component: str | None, targets: list[str] | None,
         compare: list[str] | None = None, space: dict | None = None,
         stop: float | None = None, step: float | None = None):
    """(chain, tune spec, compared signals, step, stop) of a chain's tuning; raises
    :class:`ChainError` with every problem, one line each, naming the .ssp."""
    chain = chains.load(path)
    try:
        return _checked(chain, path, component, targets, compare, space, stop, step)
    except ChainError:
        chain.workdir.cleanup()
        raise


def _checked(chain, path, component, targets, compare, space, stop, step):
    where = f"{path}: tune"
    names = list(chain.components)
    if component not in chain.components:
        close = difflib.get_close_matches(str(component), names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ChainError([f"{where}: --component {component!r} is not a component of the "
                          f"chain; its components are {', '.join(names)}{hint}"])
    from ..fmi import annotation

    comp = chain.components[component]
    choices = annotation.read(comp.fmu)["choices"]
    problems = []
    if not choices.get("method") or not choices.get("integrator"):
        raise ChainError([f"{where}: component {component!r} ({Path(comp.source).name}) "
                          f"declares no method and integrator choices: only a cvfmu "
                          f"mechanism FMU can be tuned"])
    given = {k: v for k, v in (space or {}).items() if v is not None}
    table = {**TUNE.defaults, **given, "targets": list(targets or [])}
    checked = {**given, **({"targets": table["targets"]} if table["targets"] else {})}
    problems += targeting.space_problems(where, checked,
                                         MEASURES, choices, Path(comp.source).name,
                                         of="a chain's run")
    if not table["targets"]:
        problems.append(f"{where}: no targets: give them with --target "
                        f"(reference_error<=1e-8, max_abs_V<=1e-10)")
    signals = [f"{e}.{v}" for e, v in chain.recorded()]
    compare = list(compare or dict.fromkeys(".".join(c.start) for c in chain.connections))
    for name in compare:
        if name not in signals:
            close = difflib.get_close_matches(name, signals, n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"the signals are {', '.join(signals)}"
            problems.append(f"{where}: --compare {name!r} is not a Real output of the "
                            f"chain's components; {hint}")
    try:
        h, n = engines.steps_of(chain, step, stop)
    except EngineError as exc:
        problems.append(str(exc))
        h, n = None, 0
    if problems:
        raise ChainError(problems)
    table["methods"] = table["methods"] or choices["method"]
    table["integrators"] = table["integrators"] or choices["integrator"]
    table["targets"] = [targeting.parse_target(t) for t in table["targets"]]
    return chain, table, compare, h, chain.start_time + n * h


def maker(path: Path, component: str, compare: list[str], step: float, stop: float):
    """``make_row(method, integrator, rtol)``: the row of one run of the chain."""
    sha = hashlib.sha256(Path(path).read_bytes()).hexdigest()

    def make_row(method: str, integrator: str, rtol: float) -> dict:
        row = {"chain": str(Path(path).resolve()), "scene": Path(path).stem,
               "component": component, "compare": compare, "stop_time": stop, "step": step,
               "start_values": {"method": method, "integrator": integrator,
                                "rtol": float(rtol), "atol": float(rtol) * ATOL_PER_RTOL},
               "reference": REFERENCE, "identity": {"ssp_sha256": sha}}
        row["key"] = study._key({k: v for k, v in row.items() if k != "chain"})
        return row
    return make_row


def _run(row: dict, start_values: dict) -> engines.ChainResult:
    """The row's chain in engine fmpy, its component's bindings overridden."""
    chain = chains.load(row["chain"])
    try:
        chain.components[row["component"]].bindings.update(start_values)
        c = row["component"]
        return engines.run(chain, "fmpy", step=row["step"], stop=row["stop_time"],
                           also=[(c, "n_rhs"), (c, "n_steps")])
    finally:
        chain.workdir.cleanup()


def reference(row: dict, spec_reference: dict, cache: Path | str) -> dict:
    """The compared signals of the reference run (time included), from the cache when its
    identity matches."""
    identity = {k: row[k] for k in ("scene", "component", "compare", "stop_time", "step",
                                    "identity")}
    identity["start_values"] = spec_reference
    path = Path(cache) / f"chain-{row['scene']}-{study._key(identity)}.json"
    if path.exists():
        stored = json.loads(path.read_text())
        if stored["identity"] == identity:
            return {k: np.array(v) for k, v in stored["result"].items()}
    result = _run(row, spec_reference)
    if result.status != "ok":
        raise RuntimeError(f"{row['chain']}: the reference run ({spec_reference}) failed: "
                           f"{result.status}")
    signals = {"time": result.time.tolist(),
               **{n: result[n].tolist() for n in row["compare"]}}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"identity": identity, "result": signals}))
    return {k: np.array(v) for k, v in signals.items()}


def run_point(row: dict, cache: Path | str) -> dict:
    """Run one row; it comes back with a study row's measures (NaN where not measured)."""
    out = dict(row, status="failed", message="", cpu_time=math.nan, mescd=math.nan,
               invariant_errors={}, **{m: math.nan for m in study.METRICS
                                       if m not in ("cpu_time", "mescd")})
    try:
        result = _run(row, row["start_values"])
    except Exception as exc:  # a point that fails is a finding, not a crash of the search
        out["message"] = str(exc)
        return out
    out["cpu_time"] = result.cpu_time
    if result.status != "ok":
        out["message"] = result.status
        return out
    ref = reference(row, row.get("reference") or REFERENCE, cache)
    c = row["component"]
    out.update(status="ok", n_rhs=int(result[f"{c}.n_rhs"][-1]),
               n_steps=int(result[f"{c}.n_steps"][-1]),
               max_abs_V=float(result[f"{c}.max_abs_V"][-1]),
               max_residual=float(result[f"{c}.max_residual"][-1]),
               reference_error=max(float(np.max(np.abs(result[n] - ref[n])))
                                   for n in row["compare"]))
    return out


def run_chain_tune(path: Path | str, component: str, targets: list[str] | None,
                   results: Path | str = "results", compare: list[str] | None = None,
                   cost_kind: str = "rhs", repeats: int = 3, workers: int | None = None,
                   scheduler: str | None = None, space: dict | None = None,
                   stop: float | None = None, step: float | None = None,
                   progress: bool = True) -> dict:
    """Search, pick and prove the component's setting; the outputs (as a scene's tuning's)
    in ``results/tune/<chain>-<component>/``, with the pick as SSV parameter values."""
    tune.check_cost(cost_kind, repeats)
    chain, table, compare, h, stop = load(path, component, targets, compare, space, stop,
                                          step)
    name = f"{chain.name}-{component}"
    chain.workdir.cleanup()
    summary = tune.tune_space(name, maker(Path(path), component, compare, h, stop), table,
                              Path(results), cost_kind, repeats, workers, scheduler,
                              runner=sys.modules[__name__], progress=progress)
    summary.update(chain=str(path), component=component, compare=compare, step=h,
                   stop_time=stop)
    out = Path(results) / "tune" / name
    (out / "tune.json").write_text(json.dumps(summary, indent=2))
    if summary.get("pick"):
        write_ssv(summary["pick"]["start_values"], out / "pick.ssv")
    return summary


SSV_TYPE = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}


def write_ssv(values: dict, path: Path) -> None:
    """The pick as an SSV parameter set, which an SSD's ParameterBinding can name."""
    from xml.sax.saxutils import quoteattr

    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
             'SystemStructureParameterValues" version="1.0" name="tuned">',
             "  <ssv:Parameters>"]
    for k, v in values.items():
        kind = SSV_TYPE[type(v)]
        text = str(v).lower() if kind == "Boolean" else repr(v) if kind == "Real" else str(v)
        lines.append(f"    <ssv:Parameter name={quoteattr(k)}><ssv:{kind} "
                     f"value={quoteattr(text)}/></ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>"]
    path.write_text("\n".join(lines) + "\n")
