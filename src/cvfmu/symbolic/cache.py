"""Derive and generate a model once: the generated module is cached under its content key.

The key hashes everything the derivation reads (:meth:`Model.content_key`) and the
generator's version and code, so an unchanged model is never derived again and a changed one always
is. The cache lives in ``$CVFMU_CACHE`` or ``~/.cache/cvfmu/models``.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from .codegen import GENERATOR_VERSION, generate
from .model import Model


def cache_dir() -> Path:
    folder = os.environ.get("CVFMU_CACHE") or Path.home() / ".cache" / "cvfmu" / "models"
    return Path(folder)


def _generator_key() -> str:
    """The generator's own version: its version number, sympy's, and the text of the code
    that derives, prints and reads a generated module, so a change to any of them never
    reuses an old module."""
    import sympy

    here = Path(__file__).parent
    files = sorted(here.glob("*.py"))  # generated.py, which reads a module, among them
    digest = hashlib.sha256(f"{GENERATOR_VERSION}:{sympy.__version__}".encode())
    for path in files:
        digest.update(path.read_bytes())
    return digest.hexdigest()


def generated_path(model: Model) -> tuple[Path, bool]:
    """(the generated module of ``model``, whether it was derived now)."""
    key = hashlib.sha256(f"{_generator_key()}:{model.content_key()}".encode()).hexdigest()
    path = cache_dir() / f"{model.name}_{key[:20]}.py"
    if path.exists():
        return path, False
    write_atomically(path, generate(model, key))
    return path, True


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` beside ``path`` and rename it there: two builds at once never read
    half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, suffix=".tmp", delete=False) as tmp:
        tmp.write(text)
    os.replace(tmp.name, path)
