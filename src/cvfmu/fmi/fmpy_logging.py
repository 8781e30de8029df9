"""Keep fmpy's default FMU logger alive after a run with a logger of our own.

fmpy formats an FMU's log messages through one native proxy with a single global target: the
logger of the FMU instantiated last with a custom logger. When that logger (a ctypes callback
made for one run) is freed, every later FMU that logs through fmpy's default callbacks calls
freed memory and crashes the host process. A native cvfmu FMU logs its errors whatever the
debug-logging flag says, so it meets this whenever cvfmu ran a scene first.
:func:`default_logger_restored` points the proxy back at a printer that lives as long as the
process, once the run with our logger is over.
"""
from __future__ import annotations

import contextlib
from ctypes import byref

_PRINTER = None  # fmpy's printer as a ctypes callback, made once: it must outlive the proxy


def _restore() -> None:
    global _PRINTER
    try:
        from fmpy.fmi2 import (fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               printLogMessage)
        from fmpy.logging import addLoggerProxy
    except Exception:  # noqa: BLE001 - an fmpy without the proxy has nothing to restore
        return
    if _PRINTER is None:
        _PRINTER = fmi2CallbackLoggerTYPE(printLogMessage)
    # the proxy takes its target from a table whose logger is not yet the proxy: a fresh one
    holder = fmi2CallbackFunctions()
    holder.logger = _PRINTER
    addLoggerProxy(byref(holder))


@contextlib.contextmanager
def default_logger_restored():
    """Run a block that instantiates FMUs with a logger of its own."""
    try:
        yield
    finally:
        _restore()
