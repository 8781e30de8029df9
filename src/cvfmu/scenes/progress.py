"""Progress of long work made of points (a study's runs, a tuning's, a scene's variants), on
standard error: a tqdm bar on a terminal (points done, the ETA, the point running), one plain
line per finished point where standard error is no terminal (a CI log, a pipe: no bar
redraws), nothing where progress is off (``--quiet``, the tests' ``progress=False``).

A plain line reads ``study fourbar: 3/27 none/DOP853/rtol 1e-07 ok (CPU 0.41 s); ETA 0:42``;
where the number of points is not known ahead (a tuning's search stops where it has bracketed
the boundary) it reads ``tune fourbar: run 3 ...; 0:12 so far``. The helper is safe to call
from several threads (a tuning's searches run side by side).
"""
from __future__ import annotations

import sys
import threading
import time


class Progress:
    """The progress of ``total`` points (None: not known ahead), ``done`` of them finished
    before (a resumed study's: counted, left out of the ETA). A context manager."""

    def __init__(self, title: str, total: int | None = None, *, done: int = 0,
                 enabled: bool = True, unit: str = "point", stream=None):
        self.title, self.total, self.unit = title, total, unit
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.done, self._before = done, done
        self._started = time.monotonic()
        self._lock = threading.Lock()
        self._bar = None
        if enabled and _is_terminal(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=done, desc=title, unit=unit,
                             file=self.stream, dynamic_ncols=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def say(self, text: str) -> None:
        """A line of its own: what the work is about to do (a bar stays below it)."""
        if not self.enabled:
            return
        with self._lock:
            if self._bar is not None:
                self._bar.write(f"{self.title}: {text}", file=self.stream)
            else:
                print(f"{self.title}: {text}", file=self.stream, flush=True)

    def running(self, name: str) -> None:
        """The point now running: shown beside the bar (a plain log says it when done)."""
        if self._bar is not None:
            with self._lock:
                self._bar.set_postfix_str(f"running {name}")

    def finished(self, name: str, outcome: str = "") -> None:
        """One point finished: the bar moves on, or a plain line names it and its outcome."""
        if not self.enabled:
            return
        with self._lock:
            self.done += 1
            if self._bar is not None:
                self._bar.set_postfix_str(f"{name} {outcome}".strip(), refresh=False)
                self._bar.update(1)
                return
            count = f"{self.done}/{self.total}" if self.total is not None else \
                f"{self.unit} {self.done}"
            print(f"{self.title}: {count} {name} {outcome}".rstrip() + f"; {self._eta()}",
                  file=self.stream, flush=True)

    def _eta(self) -> str:
        """The time left at the rate of the points finished here, or the time so far."""
        from tqdm import tqdm

        elapsed = time.monotonic() - self._started
        ran = self.done - self._before
        if self.total is None or ran == 0:
            return f"{tqdm.format_interval(elapsed)} so far"
        left = elapsed / ran * max(self.total - self.done, 0)
        return f"ETA {tqdm.format_interval(left)}"


def _is_terminal(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # a closed or bare stream
        return False
