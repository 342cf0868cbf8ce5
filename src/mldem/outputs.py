"""Output folders: checked before any work and created with one clear error (a leaf module)."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import InputError


def output_folder(path: str | Path, label: str = "--out", create: bool = True) -> Path:
    """``path`` as a folder: created (``create``) or checked to be creatable, else an
    InputError "<label> '<path>' cannot be created as a folder: <why>"."""
    path = Path(path)
    where = f"{label} {str(path)!r} cannot be created as a folder"
    if create:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise InputError(f"{where}: it is a file") from None
        except OSError as exc:  # "Permission denied", "Not a directory", ...
            raise InputError(f"{where}: {exc.strerror or type(exc).__name__}") from None
        return path
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{where}: {str(existing)!r} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{where}: {str(existing)!r} is not writable")
    return path
