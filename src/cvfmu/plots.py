"""matplotlib figures written as PNG (no display needed)."""
from __future__ import annotations

from pathlib import Path

from .extras import require

matplotlib = require("matplotlib", "plots", "cvfmu's figures")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

FLOOR = 1e-20  # |V| of exactly 0 drawn at this level on the log axis


def _finish_panels(fig, axes, title: str, path: Path) -> None:
    """Title and legend on the top panel, time on the bottom one; write the PNG."""
    axes[0, 0].set_title(title)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def violation_plot(runs: dict, violations: list[str], path: Path, title: str = "") -> None:
    """max_k |V_k| against time, one line per variant, log scale (``violations``: the FMU's
    violation measures, as it declares them)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, r in runs.items():
        cols = [c for c in violations if c in r.dtype.names]
        if not cols:
            continue
        v = np.max(np.abs(np.column_stack([r[c] for c in cols])), axis=1)
        ax.semilogy(r["time"], np.maximum(v, FLOOR), label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("max |V_k|")
    ax.set_title(f"{title}: constraint violation measure numbers")
    ax.grid(True, which="both", alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def invariant_error(result, name: str, target) -> tuple[np.ndarray, str]:
    x = result[name]
    if target == "initial":
        with np.errstate(divide="ignore", invalid="ignore"):
            return x / x[0] - 1.0, f"{name}/{name}(0) - 1"
    return x - float(target), f"{name} - {target:g}"


def invariant_plot(runs: dict, invariants: dict, path: Path, title: str = "") -> None:
    """|invariant error| against time, one panel per invariant, log scale."""
    fig, axes = plt.subplots(len(invariants), 1, figsize=(7, 2.8 * len(invariants)),
                             squeeze=False, sharex=True)
    for ax, (name, target) in zip(axes[:, 0], invariants.items()):
        label = name
        for variant, r in runs.items():
            err, label = invariant_error(r, name, target)
            ax.semilogy(r["time"], np.maximum(np.abs(err), FLOOR), label=variant)
        ax.set_ylabel(f"|{label}|")
        ax.grid(True, which="both", alpha=0.3)
    _finish_panels(fig, axes, f"{title}: invariant errors", path)


def output_plot(runs: dict, outputs: list, path: Path, title: str = "", log: bool = False):
    """Chosen outputs against time, one panel per output, one line per variant."""
    fig, axes = plt.subplots(len(outputs), 1, figsize=(7, 2.6 * len(outputs)), squeeze=False,
                             sharex=True)
    for ax, name in zip(axes[:, 0], outputs):
        for variant, r in runs.items():
            y = np.maximum(np.abs(r[name]), FLOOR) if log else r[name]
            (ax.semilogy if log else ax.plot)(r["time"], y, label=variant)
        ax.set_ylabel(f"|{name}|" if log else name)
        ax.grid(True, which="both", alpha=0.3)
    _finish_panels(fig, axes, title, path)


def work_precision_plot(rows: list[dict], path: Path, title: str = "") -> None:
    """CPU time against each error measure, one line per method and integrator, log-log."""
    measures = [m for m in ["max_abs_V", "reference_error"] + sorted(
        {k for r in rows for k in r if k.startswith("err_")}) + ["mescd"] if any(
        np.isfinite(r.get(m, np.nan)) for r in rows)]
    fig, axes = plt.subplots(1, len(measures), figsize=(4.2 * len(measures), 3.8),
                             squeeze=False)
    series = {}
    for r in rows:
        if r.get("status") == "ok":
            series.setdefault((r["method"], r["integrator"]), []).append(r)
    for ax, measure in zip(axes[0], measures):
        for (method, integrator), points in sorted(series.items()):
            points = sorted(points, key=lambda r: -r["rtol"])
            cpu = [p["cpu_time"] for p in points]
            if measure == "mescd":  # digits: a linear axis, as the test set draws it
                ax.semilogy([p.get(measure, np.nan) for p in points], cpu, marker="o", ms=3,
                            label=f"{method} / {integrator}")
                continue
            x = np.maximum([p.get(measure, np.nan) for p in points], FLOOR)
            ax.loglog(x, cpu, marker="o", ms=3, label=f"{method} / {integrator}")
        ax.set_xlabel("mixed significant correct digits (mescd)" if measure == "mescd"
                      else measure.replace("err_", "error of "))
        ax.set_ylabel("CPU time [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=6)
    fig.suptitle(f"{title}: what accuracy costs in time (points: rtol)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def chain_plot(results: dict, signals: list[str], path: Path, title: str = "") -> None:
    """The signals a chain passes between its FMUs against time: one panel per signal,
    one line per engine (they should lie on top of each other)."""
    fig, axes = plt.subplots(len(signals), 1, figsize=(7, 1.9 * len(signals) + 0.6),
                             sharex=True, squeeze=False)
    styles = ["-", "--", ":"]
    for ax, signal in zip(axes[:, 0], signals):
        for (engine, r), style in zip(results.items(), styles * len(results)):
            if len(r.time):
                ax.plot(r.time, r[signal], style, label=engine)
        ax.set_ylabel(signal, fontsize=8)
        ax.grid(True, alpha=0.3)
    _finish_panels(fig, axes, f"{title}: the signals between the FMUs, per engine", path)
