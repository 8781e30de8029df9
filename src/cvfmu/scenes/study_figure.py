"""The work-precision figure of a study (:mod:`.study`): one panel per measure, cost against
accuracy, a line per method x integrator, each point labelled with its rtol. Built on the
figures' common parts in :mod:`.plots` (units, the rounding floor, one legend)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .plots import (UNKNOWN_UNIT, _figure_legend, _mark_floor, _rtol_text, at_floor, common_unit,
                    plt, rounding_floor, save, unit_of, variable_units)


def study_axis_labels(row: dict) -> dict[str, str]:
    """The x axis label of each measure of a study, in words with its unit, from one of its
    rows (its FMU, compared outputs, invariants, energy balance)."""
    fmu = Path(row.get("fmu", ""))
    units = variable_units(fmu) if fmu.is_file() else {}
    compare = row.get("compare") or []
    labels = {
        "max_abs_V": "largest constraint violation\n"
                     f"max |V_k| [{unit_of(units, 'max_abs_V')}]",
        "reference_error": f"largest error against the reference\nmax |x - x_ref|, x in "
                           f"{', '.join(compare)} "
                           f"[{common_unit(unit_of(units, n) for n in compare)}]",
        "mescd": "mixed significant correct digits\nmescd [-]",
    }
    for name, target in (row.get("invariants") or {}).items():
        if target == "initial":
            labels[f"err_{name}"] = f"error of {name}\nmax |{name}/{name}(0) - 1| [-]"
        else:
            labels[f"err_{name}"] = (f"error of {name}\nmax |{name} - {float(target):g}| "
                                     f"[{unit_of(units, name)}]")
    balance = row.get("energy_balance")
    if balance:
        energy, work = balance["energy"], " - ".join(balance["work"])
        labels["err_energy_balance"] = (
            f"error of the energy balance\nmax |{energy} - {energy}(0) - {work} "
            f"+ projection_energy| [{unit_of(units, energy)}]")
    return labels


def _default_label(measure: str) -> str:
    if measure == "mescd":
        return "mixed significant correct digits\nmescd [-]"
    return f"{measure.replace('err_', 'error of ')} [{UNKNOWN_UNIT}]"


# the same colour for a method in every study; methods not named here take the next ones
METHOD_COLOURS = {"none": "C0", "baumgarte": "C1", "reimpose": "C2", "eliminate": "C3"}
INTEGRATOR_MARKERS = "osD^vP*X"
INTEGRATOR_LINES = ["-", "--", ":", "-."]
RTOL_FONTSIZE = 7


def work_precision_figure(rows: list[dict], title: str = "", labels: dict | None = None):
    """CPU time against each error measure, log-log (mescd on a linear axis, as the test set
    draws it): a colour per method, a marker per integrator, each point labelled with its
    rtol. ``labels``: each measure's axis label (:func:`study_axis_labels`)."""
    labels = labels or {}
    measures = [m for m in ["max_abs_V", "reference_error"] + sorted(
        {k for r in rows for k in r if k.startswith("err_")}) + ["mescd"] if any(
        np.isfinite(r.get(m, np.nan)) for r in rows)]
    series: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        if r.get("status") == "ok":
            series.setdefault((r["method"], r["integrator"]), []).append(r)
    for points in series.values():
        points.sort(key=lambda p: -p["rtol"])  # loosest first
    methods = list(dict.fromkeys([m for m in METHOD_COLOURS if any(m == k for k, _ in series)]
                                 + [m for m, _ in series]))
    integrators = list(dict.fromkeys(i for _, i in series))
    # a method whose parameters make it another (baumgarte with zero gains) says so
    noted = {r["method"]: r["note"] for r in rows if r.get("note")}

    def name(method, integrator):
        return f"{method} / {integrator}" + (f" ({noted[method]})" if method in noted else "")
    spare = (f"C{i}" for i in range(len(METHOD_COLOURS), 10))
    colours = {m: METHOD_COLOURS.get(m) or next(spare, "0.3") for m in methods}
    markers = {i: INTEGRATOR_MARKERS[n % len(INTEGRATOR_MARKERS)]
               for n, i in enumerate(integrators)}
    lines = {i: INTEGRATOR_LINES[n % len(INTEGRATOR_LINES)] for n, i in enumerate(integrators)}

    ncols = min(len(measures), 3) or 1
    nrows = max(math.ceil(len(measures) / ncols), 1)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.6 * nrows + 1.2),
                             squeeze=False, layout="constrained")
    panels = list(axes.flat)[:len(measures)]
    for ax in list(axes.flat)[len(measures):]:
        ax.set_visible(False)
    drawn = {}  # panel -> [(colour, [(x, cpu, rtol)])] for the rtol labels
    for ax, measure in zip(panels, measures):
        linear = measure == "mescd"
        values = [[p.get(measure, np.nan) for p in points] for points in series.values()]
        floor = None if linear else rounding_floor()
        drawn[ax] = []
        for (method, integrator), points in series.items():
            x = np.array([p.get(measure, np.nan) for p in points], dtype=float)
            x = x if linear else at_floor(x, floor)
            cpu = [p["cpu_time"] for p in points]
            ax.plot(x, cpu, color=colours[method], marker=markers[integrator], ms=4,
                    ls=lines[integrator], lw=1.1, label=name(method, integrator))
            drawn[ax].append((colours[method], [(xi, yi, p["rtol"])
                                                for xi, yi, p in zip(x, cpu, points)]))
        ax.set_yscale("log")
        if not linear:
            ax.set_xscale("log")
            _mark_floor(ax, floor, "", values, axis="x")
        ax.set_xlabel(labels.get(measure, _default_label(measure)), fontsize=8)
        ax.set_ylabel("CPU time [s]")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{title}: what accuracy costs in time (each point labelled with its rtol)",
                 fontsize=11)
    # entries integrator-major in as many columns as integrators: a row per method
    _figure_legend(fig, panels, order=[name(m, i) for i in integrators for m in methods],
                   ncols=len(integrators))
    fig.draw_without_rendering()  # the panels' final size, for labels that do not overlap
    for ax, lines_drawn in drawn.items():
        _label_rtols(ax, lines_drawn)
    return fig


def _label_rtols(ax, lines_drawn) -> None:
    """Each point's rtol beside it where it fits: the loosest and tightest point of each line
    first, then those between; a label that would cover a point or a label already placed
    tries the other sides of its point, and is left out if none is free."""
    to_pixels = ax.figure.dpi / 72
    height = RTOL_FONTSIZE * 1.2 * to_pixels
    frame = ax.get_window_extent()
    finite = [(colour, x, y, rtol) for colour, points in lines_drawn
              for x, y, rtol in points if np.isfinite(x) and np.isfinite(y)]
    centres = [ax.transData.transform((x, y)) for _, x, y, _ in finite]
    marker = 2.5 * to_pixels
    taken = [(cx - marker, cy - marker, cx + marker, cy + marker) for cx, cy in centres]

    def free(box):
        x0, y0, x1, y1 = box
        inside = frame.x0 <= x0 and x1 <= frame.x1 and frame.y0 <= y0 and y1 <= frame.y1
        return inside and not any(x0 < b[2] and b[0] < x1 and y0 < b[3] and b[1] < y1
                                  for b in taken)

    candidates = []
    for colour, points in lines_drawn:
        for n, (x, y, rtol) in enumerate(points):
            if np.isfinite(x) and np.isfinite(y):
                candidates.append((0 if n in (0, len(points) - 1) else 1, colour, x, y, rtol))
    for _, colour, x, y, rtol in sorted(candidates, key=lambda c: c[0]):
        text = _rtol_text(rtol)
        width = 0.6 * RTOL_FONTSIZE * len(text) * to_pixels
        cx, cy = ax.transData.transform((x, y))
        for ha, va, dx, dy in (("left", "bottom", 3, 1), ("left", "top", 3, -1),
                               ("right", "bottom", -3, 1), ("right", "top", -3, -1)):
            x0 = cx + dx * to_pixels - (width if ha == "right" else 0)
            y0 = cy + dy * to_pixels - (height if va == "top" else 0)
            box = (x0, y0, x0 + width, y0 + height)
            if free(box):
                taken.append(box)
                ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points",
                            ha=ha, va=va, fontsize=RTOL_FONTSIZE, color=colour)
                break


def work_precision_plot(rows: list[dict], path: Path, title: str = "",
                        labels: dict | None = None) -> None:
    save(work_precision_figure(rows, title, labels), path)
