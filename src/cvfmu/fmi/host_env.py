"""The environment a host that is not Python needs to run cvfmu's FMUs.

pythonfmu's FMU binary does not link libpython: it calls into whichever interpreter the
host process holds. A C or C++ host holds none, so it must preload the shared libpython
the FMUs were built for, and point that interpreter at an environment with numpy and scipy
(cvfmu itself travels inside each FMU's resources/). ``cvfmu host-env`` prints it as shell
lines: ``eval "$(cvfmu host-env)"`` before starting the host.
"""
from __future__ import annotations

import os
import sysconfig
from pathlib import Path


def libpython() -> Path:
    """The shared libpython of this interpreter (raises if it was built without one)."""
    name = sysconfig.get_config_var("LDLIBRARY") or ""
    path = Path(sysconfig.get_config_var("LIBDIR") or "") / name
    if not name.endswith(".so") and ".so." not in name or not path.is_file():
        raise FileNotFoundError(f"this Python has no shared libpython ({path}); a C host "
                                f"needs a Python built with --enable-shared")
    return path


def c_host_environment(base: dict | None = None) -> dict[str, str]:
    """``base`` (default: os.environ) plus LD_PRELOAD and PYTHONPATH for a C host."""
    env = dict(os.environ if base is None else base)
    env["LD_PRELOAD"] = " ".join(filter(None, [str(libpython()), env.get("LD_PRELOAD")]))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [sysconfig.get_paths()["purelib"],
                                                      env.get("PYTHONPATH")]))
    return env


def shell_lines() -> str:
    env = c_host_environment({})
    return "\n".join(f"export {k}='{env[k]}'" for k in ("LD_PRELOAD", "PYTHONPATH"))
