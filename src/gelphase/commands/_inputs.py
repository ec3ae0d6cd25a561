"""Checked access to the files and directories named on the command line."""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import CommandError

__all__ = ["open_run_file", "require_variables", "sweep_directory"]


def _regular_file(path: str | os.PathLike, what: str) -> Path:
    p = Path(path)
    if not p.exists():
        raise CommandError(f"{p}: no such file")
    if p.is_dir():
        raise CommandError(f"{p}: is a directory, not {what}")
    if not os.access(p, os.R_OK):
        raise CommandError(f"{p}: permission denied")
    return p


def open_run_file(path: str | os.PathLike, require: Iterable[str] = ("time",)) -> Any:
    """The run dataset in ``path`` (see :func:`gelphase.io.open_run`), or a :class:`CommandError`.

    ``require`` lists the variables the command needs; a readable netCDF file without them is
    not a run written by ``gelphase simulate``.
    """
    from ..io import open_run

    p = _regular_file(path, "a netCDF run file")
    try:
        ds = open_run(p)
    except (OSError, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        wrapper = "Unable to synchronously open file ("  # h5py's prefix around the HDF5 reason
        if reason.startswith(wrapper) and reason.endswith(")"):
            reason = reason[len(wrapper):-1]
        raise CommandError(f"{p}: not a netCDF file written by gelphase simulate ({reason})") from None
    return require_variables(ds, p, require)


def require_variables(ds: Any, path: str | os.PathLike, require: Iterable[str]) -> Any:
    """``ds`` if it has every variable in ``require``, else a :class:`CommandError` naming ``path``."""
    missing = [name for name in require if name not in ds.variables]
    if missing:
        raise CommandError(
            f"{path}: not a run file written by gelphase simulate (no variable "
            + ", ".join(repr(m) for m in missing) + ")"
        )
    return ds


def sweep_directory(path: str | os.PathLike) -> Path:
    """``path`` if it is a readable sweep directory (holding ``sweep.json``), else a CommandError."""
    p = Path(path)
    if not p.exists():
        raise CommandError(f"{p} is not a sweep directory (no such directory)")
    if not p.is_dir():
        raise CommandError(f"{p} is not a sweep directory (it is a file, not a directory)")
    spec = p / "sweep.json"
    if not spec.is_file():
        raise CommandError(f"{p} is not a sweep directory (no sweep.json)")
    try:
        json.loads(spec.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CommandError(f"{spec}: unreadable sweep description ({exc})") from None
    return p
