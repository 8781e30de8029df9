"""matplotlib figures of runs and studies, written as PNG (no display needed).

Each figure is built by a ``*_figure`` function that returns it, so a test can look at its
axes, and written by the ``*_plot`` function of the same name, which saves and closes it.

Every axis names its quantity with a unit in brackets, taken from the FMU's model
description (:func:`variable_units`; ``[-]`` for a dimensionless quantity). A figure of
several panels has one legend, below them. On a log axis an exact zero has no place: values
at or below a floor at the rounding level (:func:`rounding_floor`) are drawn on it; a dotted
line marks it, its value is written under it and the legend's title says what lies there.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..extras import require

matplotlib = require("matplotlib", "plots", "cvfmu's figures")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..fmi import annotation  # noqa: E402
from . import scenario as scenarios  # noqa: E402
from .schema import COUNTERS, EVENT_OUTPUTS  # noqa: E402

EPS = np.finfo(float).eps
DIMENSIONLESS = "-"
UNKNOWN_UNIT = "unit unknown"
DPI = 110

# what the motion figure shows: the mechanism's coordinates (lengths, angles) where a run
# records any, else its speeds; never the bookkeeping outputs or the energies
COORDINATE_UNITS = {"m", "rad", "deg"}
SPEED_UNITS = {"m/s", "rad/s", "deg/s"}
ENERGY_UNITS = {"J"}  # kinetic and potential energy, work: every energy is declared in J
BOOKKEEPING = set(COUNTERS) | set(EVENT_OUTPUTS) | {"n_refused"}
MAX_MOTION_PANELS = 4
STILL = 1e-9  # an output whose range is below this, relative to its size, does not move


# -- units ----------------------------------------------------------------------------------

def variable_units(fmu: Path | str) -> dict[str, str]:
    """{variable name: unit} of an FMU, from its model description ("" where a variable
    declares none: counters, flags). ``max_abs_V``, the largest |V_k| over the violation
    measures, gets their unit ("m/s or rad/s" where they differ)."""
    import fmpy

    md = fmpy.read_model_description(str(fmu))
    units = {}
    for v in md.modelVariables:
        declared = v.declaredType.unit if v.declaredType is not None else None
        units[v.name] = v.unit or declared or ""
    violations = annotation.read(fmu)["violations"]
    if violations:
        units["max_abs_V"] = common_unit(units.get(n, UNKNOWN_UNIT) for n in violations)
    return units


def common_unit(units) -> str:
    """One unit for a quantity made of several: theirs if they agree, else each named."""
    distinct = list(dict.fromkeys(shown_unit(u) for u in units))
    return " or ".join(distinct) if distinct else UNKNOWN_UNIT


def shown_unit(unit: str | None) -> str:
    """A unit as an axis shows it: "-" for a dimensionless quantity."""
    if unit is None:
        return UNKNOWN_UNIT
    return DIMENSIONLESS if unit in ("", "1") else unit


def unit_of(units: dict, name: str) -> str:
    return shown_unit(units[name]) if name in units else UNKNOWN_UNIT


# -- floors on log axes ---------------------------------------------------------------------

def rounding_floor(scale: float = 1.0) -> float:
    """Where a log axis stops: machine epsilon times the scale of the plotted quantity, one
    unit in the last place of a number of that size. An error below it is an exact zero or
    a rounding of the last digit; drawn lower (at 1e-20, say) it would only make spikes.

    ``scale`` is what the error is measured against: the target of ``x - target``, 1 for a
    relative error, and 1 in SI units otherwise. That last is the size of the speeds a
    violation measure is a difference of for a mechanism of everyday size (the four-bar's
    0.1 rad/s, the tricycle's 60 m/s): the largest plotted value would be no measure of it,
    since an uncorrected run's drift sets that, not the rounding of the others."""
    return EPS * (abs(scale) if math.isfinite(scale) and scale != 0 else 1.0)


def at_floor(values, floor: float) -> np.ndarray:
    """|values| with everything at or below ``floor`` lifted onto it."""
    return np.maximum(np.abs(np.asarray(values, dtype=float)), floor)


FLOOR_LABEL = "floor (exact zero or rounding)"  # the floor's line, explained by FLOOR_NOTE
FLOOR_NOTE = (f"dotted line: the floor, {EPS:.1e} x the quantity's scale (its target, or 1 "
              f"in SI units); values at or below it are exact zeros or rounding, drawn on it")
FLOOR_BAND = 0.07  # of a log axis: the empty band below the floor where its value is written


def _mark_floor(ax, floor: float, unit: str, values, axis: str = "y") -> None:
    """If anything lies on the floor: a dotted line there, which the figure's legend
    explains (:data:`FLOOR_NOTE`), and its value written in a band below it, where no value
    is ever drawn."""
    if not any(np.any(np.abs(np.asarray(v)) <= floor) for v in values):
        return
    value = f"floor {floor:.2g}" + (f" {unit}" if unit not in ("", DIMENSIONLESS) else "")
    text = dict(fontsize=6.5, color="0.3")
    style = dict(color="0.4", lw=0.9, ls=":", zorder=1, label=FLOOR_LABEL)
    top = (ax.get_ylim() if axis == "y" else ax.get_xlim())[1]
    decades = math.log10(top / floor) if top > floor else 1.0
    low = floor / 10 ** (decades * FLOOR_BAND / (1 - FLOOR_BAND))
    if axis == "y":
        ax.axhline(floor, **style)
        ax.set_ylim(low, top)
        ax.text(0.01, math.sqrt(floor * low), value, transform=ax.get_yaxis_transform(),
                ha="left", va="center", **text)
    else:
        ax.axvline(floor, **style)
        ax.set_xlim(low, top)
        ax.text(math.sqrt(floor * low), 0.02, value, transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", rotation=90, **text)


def _log_series(ax, series: list[tuple[str, np.ndarray, np.ndarray]], unit: str,
                styles: dict, scale: float = 1.0) -> None:
    """(variant, time, value) lines as |value| on a log axis, lifted onto the panel's
    floor."""
    values = [y for _, _, y in series]
    floor = rounding_floor(scale)
    for variant, t, y in series:
        ax.semilogy(t, at_floor(y, floor), label=variant, **styles[variant])
    _mark_floor(ax, floor, unit, values)


def _variant_styles(runs) -> dict[str, dict]:
    """A colour per variant, the same in every panel, and widths from wide to thin, so
    that variants lying on top of each other still show (the first drawn is widest); a
    variant whose run coincides with an earlier one's (:func:`coinciding`) is drawn dashed,
    with markers, over it."""
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    variants = list(runs)
    widths = np.linspace(2.6, 1.0, len(variants)) if len(variants) > 1 else [1.4]
    styles = {v: dict(color=colours[i % len(colours)], lw=float(w))
              for i, (v, w) in enumerate(zip(variants, widths))}
    if isinstance(runs, dict):
        for variant in coinciding(runs):
            styles[variant].update(ls=(0, (4, 3)), marker="o", markersize=3.5,
                                   markevery=0.1, markerfacecolor="none")
    return styles


#: two runs whose every recorded value agrees to this, relative to the value's size, are
#: drawn as one line: they are told apart in the legend
COINCIDE_RTOL = 1e-12


def coinciding(runs: dict) -> dict[str, str]:
    """variant -> the earlier variant whose run it repeats (same times, every column shared
    equal to :data:`COINCIDE_RTOL`), for the runs that would draw on top of another."""
    same = {}
    names = list(runs)
    for i, variant in enumerate(names):
        r = runs[variant]
        for earlier in names[:i]:
            e = runs[earlier]
            if earlier in same or len(e) != len(r):
                continue
            shared = [n for n in r.dtype.names if n in e.dtype.names]
            if all(np.allclose(r[n], e[n], rtol=COINCIDE_RTOL, atol=0, equal_nan=True)
                   for n in shared):
                same[variant] = earlier
                break
    return same


def variant_labels(runs: dict, settings: dict[str, dict]) -> dict[str, str]:
    """The legend's name of each variant: its name, the method, integrator and rtol it ran
    with (``settings``: variant -> those values), and, for a run that repeats an earlier
    one, which (``= none``)."""
    same = coinciding(runs)
    labels = {}
    for variant in runs:
        s = settings.get(variant, {})
        ran = ", ".join(str(x) for x in (s.get("method"), s.get("integrator")) if x)
        if s.get("rtol") is not None:
            ran += f"{', ' if ran else ''}rtol {_rtol_text(float(s['rtol']))}"
        label = f"{variant} ({ran})" if ran else variant
        if variant in same:
            label += f" = {same[variant]}"
        labels[variant] = label
    return labels


def labelled(runs: dict, settings: dict[str, dict]) -> dict:
    """``runs`` keyed by their legend names (:func:`variant_labels`), in the same order."""
    labels = variant_labels(runs, settings)
    return {labels[v]: r for v, r in runs.items()}


# -- layout ---------------------------------------------------------------------------------

def _rtol_text(rtol: float) -> str:
    """1e-08 -> "1e-8"; 2.5e-07 -> "2.5e-7"."""
    mantissa, exponent = f"{rtol:.6e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


def _panels(n: int, height: float = 2.3, width: float = 7.5):
    """A column of ``n`` panels over a shared time axis, laid out with room for one
    legend below them."""
    fig, axes = plt.subplots(n, 1, figsize=(width, height * n + 1.1), squeeze=False,
                             sharex=True, layout="constrained")
    return fig, list(axes[:, 0])


def _figure_legend(fig, axes, order=None, ncols: int | None = None) -> None:
    """One legend for the whole figure, below the panels: each label once (``order``: the
    labels in the order wanted), titled with what the floor means where a panel has one."""
    handles = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    floor = handles.pop(FLOOR_LABEL, None)
    labels = [k for k in order if k in handles] if order else list(handles)
    if not labels:
        return
    ncols = ncols or (len(labels) if len(labels) <= 5 else math.ceil(len(labels) / 2))
    # as many columns as fit the figure's width (labels that carry settings are long)
    width_chars = fig.get_figwidth() * 72 / (0.55 * 8) - 6
    longest = max(len(k) for k in labels) + 6  # a label and its line sample
    ncols = max(1, min(ncols, int(width_chars // longest)))
    fig.legend([handles[k] for k in labels], labels, loc="outside lower center",
               ncols=ncols, fontsize=8, frameon=False,
               title=FLOOR_NOTE if floor is not None else None, title_fontsize=7.5)


def _finish_time_panels(fig, axes, title: str) -> None:
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=11)
    _figure_legend(fig, axes)


def save(fig, path: Path | str) -> None:
    """Write a figure as PNG and free it."""
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


# -- the figures of a run -------------------------------------------------------------------

def _largest_of(names: list[str]) -> str:
    bars = ", ".join(f"|{n}|" for n in names)
    return bars if len(names) == 1 else f"max({bars})"


def violation_figure(runs: dict, violations: list[str], units: dict, title: str = ""):
    """|V_k| against time, one line per variant, log scale (``violations``: the FMU's
    violation measures, as it declares them). Measures of the same unit share a panel
    (their largest is drawn); measures of different units (m/s, rad/s) get one each."""
    recorded = [n for n in violations if any(n in r.dtype.names for r in runs.values())]
    groups: dict[str, list[str]] = {}
    for name in recorded:
        groups.setdefault(unit_of(units, name), []).append(name)
    fig, axes = _panels(max(len(groups), 1))
    for ax, (unit, names) in zip(axes, groups.items()):
        series = []
        for variant, r in runs.items():
            cols = [n for n in names if n in r.dtype.names]
            if cols:
                largest = np.max(np.abs(np.column_stack([r[n] for n in cols])), axis=1)
                series.append((variant, r["time"], largest))
        _log_series(ax, series, unit, _variant_styles(runs))
        ax.set_ylabel(f"{_largest_of(names)} [{unit}]")
    _finish_time_panels(fig, axes, f"{title}: constraint violation measures V_k")
    return fig


def violation_plot(runs: dict, violations: list[str], path: Path, title: str = "",
                   units: dict | None = None) -> None:
    save(violation_figure(runs, violations, units or {}, title), path)


def invariant_error(result, name: str, target) -> tuple[np.ndarray, str]:
    """(error, its formula): ``name/name(0) - 1`` for target "initial", else name - target."""
    formula = f"{name}/{name}(0) - 1" if target == "initial" else f"{name} - {float(target):g}"
    return scenarios.invariant_error(result[name], target), formula


def invariant_figure(runs: dict, invariants: dict, units: dict, title: str = ""):
    """|invariant error| against time, one panel per invariant, log scale. A relative error
    (target "initial") is dimensionless; ``x - target`` has the unit of x."""
    fig, axes = _panels(len(invariants))
    for ax, (name, target) in zip(axes, invariants.items()):
        relative = target == "initial"
        unit = DIMENSIONLESS if relative else unit_of(units, name)
        series, formula = [], name
        for variant, r in runs.items():
            err, formula = invariant_error(r, name, target)
            series.append((variant, r["time"], err))
        # a relative error is measured against 1, x - target against the target
        _log_series(ax, series, unit, _variant_styles(runs),
                    scale=1.0 if relative else abs(float(target)))
        ax.set_ylabel(f"|{formula}| [{unit}]")
    _finish_time_panels(fig, axes, f"{title}: invariant errors")
    return fig


def invariant_plot(runs: dict, invariants: dict, path: Path, title: str = "",
                   units: dict | None = None) -> None:
    save(invariant_figure(runs, invariants, units or {}, title), path)


def output_figure(runs: dict, outputs: list, units: dict, title: str = "", log: bool = False):
    """Chosen outputs against time, one panel per output, one line per variant."""
    fig, axes = _panels(len(outputs))
    styles = _variant_styles(runs)
    for ax, name in zip(axes, outputs):
        unit = unit_of(units, name)
        if log:
            _log_series(ax, [(v, r["time"], r[name]) for v, r in runs.items()], unit, styles)
        else:
            for variant, r in runs.items():
                ax.plot(r["time"], r[name], label=variant, **styles[variant])
        ax.set_ylabel(f"|{name}| [{unit}]" if log else f"{name} [{unit}]")
    _finish_time_panels(fig, axes, title)
    return fig


def output_plot(runs: dict, outputs: list, path: Path, title: str = "", log: bool = False,
                units: dict | None = None) -> None:
    save(output_figure(runs, outputs, units or {}, title, log), path)


def energy_outputs(runs: dict, units: dict) -> list[str]:
    """The recorded energies (outputs in J: kinetic, potential, total), which every scene's
    figures show unless a ``[[plots]]`` entry already draws them."""
    recorded = dict.fromkeys(n for r in runs.values() for n in r.dtype.names)
    return [n for n in recorded if units.get(n) in ENERGY_UNITS and n not in BOOKKEEPING]


def path_figure(runs: dict, pairs: list[tuple[str, str]], units: dict, title: str = ""):
    """Where points went: y against x for each (x, y) pair of outputs, a line per variant,
    equal scales on both axes (a linkage's coupler curve, a vehicle's track); a circle marks
    each start, a cross each end."""
    fig, ax = plt.subplots(figsize=(6.5, 6.0), layout="constrained")
    styles = _variant_styles(runs)
    for x, y in pairs:
        for variant, r in runs.items():
            if x in r.dtype.names and y in r.dtype.names:
                label = variant if len(pairs) == 1 else f"{variant}: {y} against {x}"
                ax.plot(r[x], r[y], label=label, **styles[variant])
                ax.plot(r[x][:1], r[y][:1], "o", color=styles[variant]["color"], ms=5)
                ax.plot(r[x][-1:], r[y][-1:], "x", color=styles[variant]["color"], ms=6)
    xs, ys = (", ".join(dict.fromkeys(p[k] for p in pairs)) for k in (0, 1))
    ax.set_xlabel(f"{xs} [{unit_of(units, pairs[0][0])}]")
    ax.set_ylabel(f"{ys} [{unit_of(units, pairs[0][1])}]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"{title} (o start, x end)", fontsize=11)
    _figure_legend(fig, [ax], ncols=1)
    return fig


def path_plot(runs: dict, pairs: list[tuple[str, str]], path: Path, title: str = "",
              units: dict | None = None) -> None:
    save(path_figure(runs, pairs, units or {}, title), path)


def motion_variables(runs: dict, units: dict, violations, exclude=()) -> list[str]:
    """The recorded outputs that show the motion: coordinates (lengths, angles) where there
    are any, else speeds, else what is left once the violation measures, the counters and
    diagnostics, the energies, ``exclude`` (inputs, constraints) and whatever keeps still
    in every run (a loop closure held by the FMU) are taken out; at most MAX_MOTION_PANELS
    of them, in the order recorded."""
    recorded = list(dict.fromkeys(n for r in runs.values() for n in r.dtype.names))

    def moves(name):
        x = np.concatenate([r[name] for r in runs.values() if name in r.dtype.names])
        x = x[np.isfinite(x)]
        return x.size > 0 and np.ptp(x) > STILL * max(1.0, float(np.max(np.abs(x))))

    left = [n for n in recorded if n != "time" and n not in BOOKKEEPING
            and n not in violations and n not in exclude
            and units.get(n) not in ENERGY_UNITS and moves(n)]
    coordinates = [n for n in left if units.get(n) in COORDINATE_UNITS]
    speeds = [n for n in left if units.get(n) in SPEED_UNITS]
    return (coordinates or speeds or left)[:MAX_MOTION_PANELS]


def motion_figure(runs: dict, coordinates: list[str], inputs: dict, units: dict,
                  title: str = ""):
    """The motion against time: a panel per coordinate (a line per variant) and a panel per
    input the scene applies, ``inputs`` = {name: (step edges, value held over each step)},
    drawn as the FMU held it, constant over each communication step."""
    fig, axes = _panels(max(len(coordinates) + len(inputs), 1), height=1.8)
    styles = _variant_styles(runs)
    for ax, name in zip(axes, coordinates):
        for variant, r in runs.items():
            if name in r.dtype.names:
                ax.plot(r["time"], r[name], label=variant, **styles[variant])
        ax.set_ylabel(f"{name} [{unit_of(units, name)}]")
    for ax, (name, (edges, held)) in zip(axes[len(coordinates):], inputs.items()):
        ax.stairs(held, edges, color="black", lw=1.2, baseline=None)
        ax.set_ylabel(f"{name} [{unit_of(units, name)}]")
        ax.set_title(f"input {name}, as applied (held over each communication step)",
                     fontsize=8, loc="left")
    _finish_time_panels(fig, axes, f"{title}: motion")
    return fig


def motion_plot(runs: dict, coordinates: list[str], inputs: dict, path: Path,
                title: str = "", units: dict | None = None) -> None:
    save(motion_figure(runs, coordinates, inputs, units or {}, title), path)


# -- chains ---------------------------------------------------------------------------------

def chain_figure(results: dict, signals: list[str], title: str = "",
                 units: dict | None = None):
    """The signals a chain passes between its FMUs against time: one panel per signal,
    one line per engine (they should lie on top of each other); ``units``: by
    ``component.variable``, from the FMUs' model descriptions."""
    units = units or {}
    fig, axes = _panels(len(signals), height=1.9)
    styles = ["-", "--", ":"]
    for ax, signal in zip(axes, signals):
        for (engine, r), style in zip(results.items(), styles * len(results)):
            if len(r.time):
                ax.plot(r.time, r[signal], style, label=engine)
        ax.set_ylabel(f"{signal} [{unit_of(units, signal)}]", fontsize=8)
    _finish_time_panels(fig, axes, f"{title}: the signals between the FMUs, per engine")
    return fig


def chain_plot(results: dict, signals: list[str], path: Path, title: str = "",
               units: dict | None = None) -> None:
    save(chain_figure(results, signals, title, units), path)
