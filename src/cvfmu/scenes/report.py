"""results/report.md: each scenario's table beside the paper's printed values, and its plots."""
from __future__ import annotations

import json
from pathlib import Path


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.10g}" if abs(x) >= 1e-2 or x == 0 else f"{x:.4e}"
    return str(x)


def _invariant_error(final: dict, initial_value, name: str, target):
    if name not in final:
        return ""
    if target == "initial":
        return f"{final[name] / initial_value - 1:.2e}" if initial_value else ""
    return f"{final[name] - float(target):.2e}"


def scenario_section(summary: dict, folder: Path) -> list[str]:
    paper = summary.get("paper", {})
    invariants = summary.get("invariants", {})
    quantities = list(dict.fromkeys([*invariants, *(k for v in paper.values() for k in v)]))
    errors = [f"{n}/{n}(0) - 1" if t == "initial" else f"{n} - {t:g}"
              for n, t in invariants.items()]
    lines = [f"## {folder.name}", "", summary.get("description", ""), "",
             f"FMU `{summary['fmu']}`, stop time {summary['stop_time']:g} s, communication "
             f"step {summary['step']:g} s.", ""]
    head = ["variant", "status", *quantities, *errors, "max abs V", "steps", "RHS", "CPU [s]",
            "checks"]
    if paper:
        head.insert(2 + len(quantities) + len(errors), "paper")
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v in summary["variants"]:
        final = v.get("final", {})
        checks = v.get("checks", [])
        passed = sum(c["passed"] for c in checks)
        row = [v["variant"], (v["message"] or "ok") if v["status"] == "ok" else
               f"failed: {v['message'][:80]}"]
        row += [_fmt(final[q]) if q in final else "" for q in quantities]
        initial = v.get("initial", {})
        row += [_invariant_error(final, initial.get(n), n, t) for n, t in invariants.items()]
        if paper:
            row.append(", ".join(f"{k} = {_fmt(x)}" for k, x in paper.get(v["variant"], {}).items()))
        row += [_fmt(v.get("max_abs_V", "")), _fmt(v.get("n_steps", "")),
                _fmt(v.get("n_rhs", "")), f"{v['cpu_time']:.2f}",
                f"{passed}/{len(checks)}" + ("" if passed == len(checks) else " FAILED")]
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    failed = [(v["variant"], c) for v in summary["variants"] for c in v.get("checks", [])
              if not c["passed"]]
    for variant, c in failed:
        lines.append(f"- check failed in `{variant}`: {c['check']} (worst {c['worst']:.3g})")
    for v in summary["variants"]:
        for message in dict.fromkeys(v.get("log", [])):
            if "Baumgarte gains" in message or "refused" in message:
                lines.append(f"- `{v['variant']}` FMU log: {message}")
    for png in sorted(p.name for p in folder.glob("*.png")):
        lines += ["", f"![{folder.name} {png[:-4]}]({folder.name}/{png})"]
    return lines + [""]


def study_section(study_csv: Path) -> list[str]:
    """The work-precision diagram of a study and, per method and integrator, its points."""
    import csv

    rows = list(csv.DictReader(open(study_csv)))
    folder = study_csv.parent
    errors = [c for c in rows[0] if c.startswith("err_")] if rows else []
    head = ["method", "integrator", "rtol", "CPU [s]", "steps", "max abs V", "reference error",
            *[e[4:] + " error" for e in errors]]
    lines = [f"## Work-precision: {folder.name}", "",
             f"![{folder.name} work-precision](study/{folder.name}/work_precision.png)", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["method"], r["integrator"], r["rtol"], _num(r["cpu_time"], 3),
                 r["n_steps"], _num(r["max_abs_V"]), _num(r["reference_error"]),
                 *[_num(r[e]) for e in errors]]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + ["", f"All points: `results/study/{folder.name}/study.md`.", ""]


def chain_section(summary: dict) -> list[str]:
    """A chain run in its engines: status, steps, CPU and how far the engines differ."""
    name = summary["chain"]
    lines = [f"## Chain: {name}", "", f"`{summary['ssp']}`, run by `cvfmu run` in each engine.",
             "", "| engine | status | steps | CPU [s] |", "|---|---|---|---|"]
    for engine, s in summary["engines"].items():
        lines.append(f"| {engine} | {s['status'][:100]} | {s.get('steps', '')} | "
                     f"{s['cpu_time']:.2f} |" if "cpu_time" in s else
                     f"| {engine} | {s['status'][:100]} | | |")
    lines.append("")
    for pair, gap in summary["differences"].items():
        lines.append(f"- {pair.replace('/', ' and ')} differ by at most {gap:.3g}")
    return lines + ["", f"![{name} signals](chains/{name}/signals.png)", ""]


def _num(text, digits=2) -> str:
    try:
        return f"{float(text):.{digits}g}" if digits == 3 else f"{float(text):.{digits}e}"
    except ValueError:
        return text


def write_report(results: Path | str = "results") -> Path:
    results = Path(results)
    lines = ["# cvfmu: the paper's scenarios", "",
             "Written by `cvfmu report` from `results/*/summary.json` (made by `cvfmu run`). "
             "Every run is an FMU driven by fmpy.", ""]
    for summary_file in sorted(results.glob("*/summary.json")):
        lines += scenario_section(json.loads(summary_file.read_text()), summary_file.parent)
    for study_csv in sorted(results.glob("study/*/study.csv")):
        lines += study_section(study_csv)
    for summary_file in sorted(results.glob("chains/*/summary.json")):
        lines += chain_section(json.loads(summary_file.read_text()))
    path = results / "report.md"
    path.write_text("\n".join(lines))
    return path
