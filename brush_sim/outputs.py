"""Output paths of the commands: folders made on demand, unusable places reported as `UserError`.

A command that writes files calls these before (or instead of) ``mkdir``, so a path that cannot
be written (a file where a folder should be, no permission, a read-only place) is one clear line,
not a traceback, and is found before a long run rather than after it.
"""

from __future__ import annotations

import os
from pathlib import Path

from brush_sim.errors import UserError

__all__ = ["output_dir", "output_file"]


def output_dir(path: str | os.PathLike, *, what: str = "output directory") -> Path:
    """Make folder ``path`` (and its parents) if missing; `UserError` if it cannot be made or written."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{what} {path}: cannot create the folder ({exc.strerror or exc})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise UserError(f"{what} {path}: the folder is not writable")
    return path


def output_file(path: str | os.PathLike, *, what: str = "output file") -> Path:
    """Make the folder of file ``path`` if missing; `UserError` if the file cannot be written there."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{what} {path}: is a folder; expected a file name")
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{what} {path}: cannot create its folder {folder} "
                        f"({exc.strerror or exc})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UserError(f"{what} {path}: its folder {folder} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise UserError(f"{what} {path}: the file exists and is not writable")
    return path
