"""The one way the benchmarks time things: CPU and wall time of a stretch of code, the best
and the median over repeats, and two callables side by side.

    from benchmarks.timing import Stopwatch, repeat, side_by_side

* CPU is the process time of this process (``time.process_time``); with ``children=True``
  also that of the child processes it waited for (a compiler, a worker run with
  ``subprocess.run``), from ``resource.getrusage``. Wall is ``time.perf_counter``.
* :func:`repeat` runs a callable a few times and keeps every run's CPU and wall time (per
  call when each run makes ``number`` calls): ``best`` (the least, the usual figure on a
  shared machine, where noise only adds) and ``median``.
* :func:`side_by_side` measures two callables interleaved in one run (A B, B A, A B, ...), so
  that a machine that slows down during the run slows both: the ratio is the median of the
  pairs' ratios.

Machines here are shared and noisy: read the ratios of one run, not absolute times across runs.
"""
from __future__ import annotations

import resource
import statistics
import time
from dataclasses import dataclass, field
from typing import Any, Callable


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


class Stopwatch:
    """CPU and wall time since it started; frozen when used as a context manager and left.

        with Stopwatch() as watch:
            work()
        print(watch.cpu, watch.wall)

    Read while running (``watch.cpu``), it gives the time so far.
    """

    def __init__(self, children: bool = False):
        self.children = children
        self._stopped: tuple[float, float] | None = None
        self._start = self._now()

    def _now(self) -> tuple[float, float]:
        cpu = time.process_time() + (_children_cpu() if self.children else 0.0)
        return cpu, time.perf_counter()

    def stop(self) -> "Stopwatch":
        self._stopped = self._now()
        return self

    def _elapsed(self) -> tuple[float, float]:
        end = self._stopped or self._now()
        return end[0] - self._start[0], end[1] - self._start[1]

    @property
    def cpu(self) -> float:
        return self._elapsed()[0]

    @property
    def wall(self) -> float:
        return self._elapsed()[1]

    def __enter__(self) -> "Stopwatch":
        self._stopped, self._start = None, self._now()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def timed(fn: Callable[[], Any], children: bool = False) -> tuple[Any, Stopwatch]:
    """(what ``fn()`` returns, the stopwatch of the call)."""
    with Stopwatch(children) as watch:
        out = fn()
    return out, watch


@dataclass
class Runs:
    """The times of repeated runs, per call, and what the last run returned."""

    cpu: list[float] = field(default_factory=list)
    wall: list[float] = field(default_factory=list)
    result: Any = None

    @property
    def best(self) -> float:
        """The least CPU time."""
        return min(self.cpu)

    @property
    def median(self) -> float:
        return statistics.median(self.cpu)

    @property
    def best_wall(self) -> float:
        return min(self.wall)

    @property
    def median_wall(self) -> float:
        return statistics.median(self.wall)

    def add(self, cpu: float, wall: float, result: Any = None) -> None:
        self.cpu.append(cpu)
        self.wall.append(wall)
        self.result = result


def repeat(fn: Callable[[], Any], times: int = 3, number: int = 1, children: bool = False,
           until: Callable[[Runs], bool] | None = None) -> Runs:
    """``times`` runs of ``number`` calls of ``fn`` each, timed per call. ``until(runs)``,
    if given, is asked after each run whether enough were made (at most ``times``)."""
    runs = Runs()
    for _ in range(times):
        with Stopwatch(children) as watch:
            for _ in range(number):
                out = fn()
        runs.add(watch.cpu / number, watch.wall / number, out)
        if until is not None and until(runs):
            break
    return runs


def best_run(fn: Callable[[], dict], times: int = 3, key: str = "cpu") -> dict:
    """For a run that measures itself (a worker process, an FMU run that reports its own
    CPU): the result of ``times`` runs with the least ``key``, with every run's value under
    ``key + "_all"``."""
    results = [fn() for _ in range(times)]
    best = min(results, key=lambda r: r.get(key, float("inf")))
    best[f"{key}_all"] = [r.get(key) for r in results]
    return best


@dataclass
class Comparison:
    """Two callables measured in turn: each one's times, and the ratio a / b."""

    a: Runs
    b: Runs

    @property
    def ratio(self) -> float:
        """The median of the pairs' ratios (CPU)."""
        return statistics.median(x / y for x, y in zip(self.a.cpu, self.b.cpu))

    @property
    def wall_ratio(self) -> float:
        return statistics.median(x / y for x, y in zip(self.a.wall, self.b.wall))


def side_by_side(a: Callable[[], Any], b: Callable[[], Any], pairs: int = 5,
                 children: bool = False, reported: bool = False) -> Comparison:
    """``pairs`` runs of each, interleaved (A B, then B A, ...: neither always goes first).

    ``reported=True``: each callable measures itself and returns its CPU seconds (a run in a
    fresh process that times only its own work); its wall time is then this side's."""
    comparison = Comparison(Runs(), Runs())
    sides = [(a, comparison.a), (b, comparison.b)]
    for k in range(pairs):
        for fn, runs in (sides if k % 2 == 0 else sides[::-1]):
            out, watch = timed(fn, children)
            runs.add(float(out) if reported else watch.cpu, watch.wall, out)
    return comparison
