"""Derive a model once: its derivation is cached under its content key, and both printers
read it from there.

:func:`derivation` is the one way to a model's :class:`~.model.Equations`: it returns them
from this process's memo, else from the cache folder (a pickle of the sympy expressions), and
derives only when neither has them. The key (:func:`derivation_key`) hashes everything the
derivation reads (:meth:`Model.content_key`), sympy's version and the code of
``symbolic/`` that derives (every file of it but the printer's), so an unchanged model is
never derived again and a changed one always is.

What the printers make is cached as files too, for an FMU ships them: the Python module
(:func:`generated_path`, printed by :mod:`.codegen`) and the C file
(:func:`cvfmu.native.ccode.generated_c_path`), each under :func:`printed_key`, the derivation
key with its printer's own version and code. A printer's change reprints from the cached
derivation; it never derives again.

The cache lives in ``$CVFMU_CACHE`` or ``~/.cache/cvfmu/models``; every file is written
beside its place and renamed there (:func:`write_atomically`), so builds may run at once.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path

from .codegen import GENERATOR_VERSION, generate
from .model import Equations, Model

#: bump when the cached derivation changes shape (what :func:`derivation` stores)
DERIVATION_VERSION = 1
#: the files of symbolic/ that print or read a generated module, not the derivation: a change
#: to them reprints the module from the cached derivation
PRINTER_FILES = ("codegen.py", "printing_plan.py", "generated.py")
DERIVATION_SUFFIX = ".derivation.pickle"

HERE = Path(__file__).resolve().parent

#: this process's derivations: (cache folder, derivation key) -> Equations, so a build that
#: prints a model twice (Python and C) derives and reads it once; the Equations are shared,
#: never changed by a printer
_DERIVED: dict[tuple[str, str], Equations] = {}


def cache_dir() -> Path:
    folder = os.environ.get("CVFMU_CACHE") or Path.home() / ".cache" / "cvfmu" / "models"
    return Path(folder)


def _digest(*parts, files=()) -> str:
    digest = hashlib.sha256(":".join(map(str, parts)).encode())
    for path in files:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def _derivation_code_key() -> str:
    """The derivation's own version: its version number, sympy's and Python's (the pickle
    holds sympy objects), and the text of every file of symbolic/ but the printer's."""
    import sympy

    files = [p for p in sorted(HERE.glob("*.py")) if p.name not in PRINTER_FILES]
    return _digest(DERIVATION_VERSION, sympy.__version__, sys.version_info[:2], files=files)


def derivation_key(model: Model) -> str:
    """The key of ``model``'s derivation: its content and the code that derives it."""
    return _digest(_derivation_code_key(), model.content_key())


def printed_key(key: str, version, files) -> str:
    """The key of what a printer makes of a derivation of key ``key``: that key, the
    printer's version and the text of its ``files``, so a change to the model, to the
    derivation or to the printer never reuses an old print."""
    return _digest(key, version, files=files)


def module_printer_files() -> list[Path]:
    return [HERE / name for name in PRINTER_FILES]


def derivation_path(model: Model, key: str | None = None) -> Path:
    """Where ``model``'s derivation is cached."""
    key = derivation_key(model) if key is None else key
    return cache_dir() / f"{model.name}_{key[:20]}{DERIVATION_SUFFIX}"


def derivation(model: Model, key: str | None = None) -> Equations:
    """``model``'s Equations, derived only if neither this process nor the cache has them
    (``key``: its :func:`derivation_key`, if known already)."""
    key = derivation_key(model) if key is None else key
    path = derivation_path(model, key)
    memo = (str(path.parent.resolve()), key)
    eq = _DERIVED.get(memo)
    if eq is None:
        eq = _load(path)
        if eq is None:
            eq = model.derive()
            write_atomically(path, pickle.dumps(eq, protocol=pickle.HIGHEST_PROTOCOL))
        _DERIVED[memo] = eq
    return eq


def _load(path: Path) -> Equations | None:
    """The cached derivation at ``path``, or None if there is none (or none readable: it is
    then derived and written again)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return None
    try:
        eq = pickle.loads(data)
    except Exception:  # noqa: BLE001 - an unreadable file is as good as none
        return None
    return eq if isinstance(eq, Equations) else None


def generated_path(model: Model) -> tuple[Path, bool]:
    """(the generated module of ``model``, whether it was made now: printed from the
    derivation, itself derived or read from the cache)."""
    key = derivation_key(model)
    module_key = printed_key(key, GENERATOR_VERSION, module_printer_files())
    path = cache_dir() / f"{model.name}_{module_key[:20]}.py"
    if path.exists():
        return path, False
    write_atomically(path, generate(model, module_key, derivation(model, key)))
    return path, True


def write_atomically(path: Path, data: str | bytes) -> None:
    """Write ``data`` (text or bytes) beside ``path`` and rename it there: two builds at once
    never read half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with tempfile.NamedTemporaryFile(mode, dir=path.parent, suffix=".tmp", delete=False) as tmp:
        tmp.write(data)
    os.replace(tmp.name, path)
