"""The figure of a tuning (:mod:`.tune`): the work-precision curve of each method x integrator
searched, one panel per target, the target's bound drawn as a line and the pick marked."""
from __future__ import annotations

import math
from pathlib import Path

from . import plots, study_figure

plt = plots.plt
COST_LABELS = {"rhs": "cost: right-hand-side evaluations [-]", "cpu": "cost: CPU time [s]"}


def tune_figure(flat: list[dict], summary: dict, targets, labels: dict | None = None):
    """``flat``: the candidates' rows (:func:`.tune.candidate_rows`)."""
    measures = list(dict.fromkeys(t.measure for t in targets))
    fig, axes = plt.subplots(1, len(measures), figsize=(5.2 * len(measures), 4.6),
                             squeeze=False)
    cost = "n_rhs" if summary["cost"] == "rhs" else "cpu_time"
    searches = list(dict.fromkeys((e["method"], e["integrator"]) for e in flat))
    integrators = list(dict.fromkeys(i for _, i in searches))
    methods = list(dict.fromkeys(m for m, _ in searches))
    for ax, measure in zip(axes[0], measures):
        log_x = measure != "mescd"
        for method, integrator in searches:
            rows = sorted((e for e in flat if (e["method"], e["integrator"])
                           == (method, integrator) and e["status"] == "ok"),
                          key=lambda e: -e["rtol"])
            x = [_drawable(e[measure], log_x) for e in rows]
            colour = study_figure.METHOD_COLOURS.get(method, f"C{4 + methods.index(method)}")
            marker = study_figure.INTEGRATOR_MARKERS[integrators.index(integrator)
                                              % len(study_figure.INTEGRATOR_MARKERS)]
            ax.plot(x, [e[cost] for e in rows], marker=marker, color=colour, ms=4, lw=1,
                    label=f"{method} / {integrator}")
            for e, xi in zip(rows, x):
                ax.annotate(f"{e['rtol']:.2g}", (xi, e[cost]), fontsize=study_figure.RTOL_FONTSIZE,
                            xytext=(2, 2), textcoords="offset points")
        for t in targets:
            if t.measure == measure:
                ax.axvline(t.bound, color="k", ls="--", lw=1,
                           label=f"target {t.describe()}")
        for e in flat:
            if e["role"] == "pick":
                ax.plot([_drawable(e[measure], log_x)], [e[cost]], marker="*", ms=16,
                        color="gold", mec="k", ls="none", zorder=5,
                        label=f"pick: {e['method']} / {e['integrator']}, rtol {e['rtol']:.3g}")
        if log_x:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel((labels or {}).get(measure, measure))
        ax.set_ylabel(COST_LABELS[summary["cost"]])
    handles, names = {}, []
    for ax in axes[0]:
        for h, n in zip(*ax.get_legend_handles_labels()):
            if n not in handles:
                handles[n] = h
                names.append(n)
    fig.legend([handles[n] for n in names], names, loc="lower center",
               ncol=min(3, len(names)), fontsize=8, frameon=False)
    fig.suptitle(f"tuning {summary['scene']}: {', '.join(summary['targets'])}")
    rows_of_legend = math.ceil(len(names) / 3)
    fig.tight_layout(rect=(0, 0.05 + 0.045 * rows_of_legend, 1, 1))
    return fig


def _drawable(value: float, log: bool) -> float:
    """A measure on a log axis: an exact zero drawn at the rounding level, not dropped."""
    if log and value is not None and not math.isnan(value) and value <= 0:
        return float(plots.EPS)
    return value


def tune_plot(flat: list[dict], summary: dict, targets, path: Path,
              labels: dict | None = None) -> None:
    fig = tune_figure(flat, summary, targets, labels)
    fig.savefig(path, dpi=plots.DPI)
    plt.close(fig)
