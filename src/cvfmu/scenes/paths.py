"""A path a scene names (its FMU, an input's CSV file, the scene file itself) against the file
system that would hold it: where the system refuses the name as too long (ENAMETOOLONG), the
refusal says which limit, as the file system itself reports it (``os.pathconf``), instead of
an ``OSError`` escaping as a traceback.
"""
from __future__ import annotations

import errno
import os
from pathlib import Path

SHOWN = 40  # characters of a long name shown in a message


def too_long(path: Path | str) -> str | None:
    """Why the file system cannot look ``path`` up because it is too long (a name past the
    file system's NAME_MAX, or the whole past its PATH_MAX), in words; or None (the path
    exists, or is missing for another reason)."""
    try:
        os.stat(path)
    except OSError as exc:
        if exc.errno != errno.ENAMETOOLONG:
            return None
    else:
        return None
    path = Path(path)
    folder = _nearest_folder(path)
    name_max = os.pathconf(folder, "PC_NAME_MAX")
    longest = max(path.parts, key=lambda part: len(os.fsencode(part)))
    size = len(os.fsencode(longest))
    if size > name_max:
        return (f"a name in it has {size} bytes, past this file system's limit of "
                f"{name_max} (NAME_MAX: {os.strerror(errno.ENAMETOOLONG)})")
    path_max = os.pathconf(folder, "PC_PATH_MAX")
    return (f"it has {len(os.fsencode(str(path)))} bytes, past this file system's limit "
            f"of {path_max} (PATH_MAX: {os.strerror(errno.ENAMETOOLONG)})")


def shorten(text: str) -> str:
    """A name as a message quotes it: whole, or (a long one) its first characters and its
    length."""
    return repr(text) if len(text) <= SHOWN else \
        f"{text[:SHOWN]!r}... ({len(text)} characters)"


def _nearest_folder(path: Path) -> Path:
    """The nearest folder above ``path`` that exists: whose file system would hold it."""
    for parent in (path.absolute() if not path.is_absolute() else path).parents:
        if os.path.isdir(parent):  # False (no error) for a parent that is itself too long
            return parent
    return Path.cwd()
