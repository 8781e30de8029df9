"""Optional parts of cvfmu and the extras that install them (``pip install 'cvfmu[chains]'``).

The core (building FMUs, running them through fmpy, symbolic models) needs none of them;
each optional import goes through :func:`require`, whose error names the extra.
"""
from __future__ import annotations

import importlib

from .errors import CvfmuError

EXTRAS = {  # extra -> what it brings
    "chains": "the libcosim and ecos engines for SSP chains (libcosimpy, ecospy, tbb)",
    "fmi3": "FMI 3.0 builds (pythonfmu3)",
    "dask": "studies on a Dask cluster (dask[distributed])",
    "plots": "the PNG figures of runs, studies and chains (matplotlib)",
}


class MissingExtra(CvfmuError, ImportError):
    """An optional part of cvfmu is not installed."""


def require(module: str, extra: str, purpose: str):
    """``module`` imported, or MissingExtra saying which extra brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtra(f"{purpose} needs {module.split('.')[0]}, which is not installed "
                           f"({exc}); install it with: pip install 'cvfmu[{extra}]'") from None
