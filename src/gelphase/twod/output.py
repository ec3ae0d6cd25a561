"""Crash-safe output of 2D runs: per-output-time records and the assembled netCDF file.

The layout is that of :mod:`gelphase.io` (a ``<output>.parts/`` directory with ``run.json``,
one atomically written ``row-NNNNNN.npz`` per output time and ``checkpoint.npz``); a 2D record
holds the fields :data:`~gelphase.twod.observers.FIELD_NAMES_2D` (``phi``, ``x``, ``y``, ``p``,
each ``(N1, N2)``) and the observed values. :func:`assemble_2d` copies the records one time
slice at a time into a netCDF file with dimensions ``(time, X, Y)``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import h5netcdf
import numpy as np
from numpy.typing import NDArray

from ..io import RecordedVariable, RecordedWriter, RunDirectory, _atomic_savez
from .observers import FIELD_NAMES_2D

__all__ = ["RunDirectory2D", "assemble_2d"]

_FIELD_LONG_NAMES = {
    "phi": "network volume fraction phi on the reference grid",
    "x": "current position x = Fbar_11 X + u1",
    "y": "current position y = Fbar_22 Y + u2",
    "p": "pore pressure p",
}


class RunDirectory2D(RunDirectory):
    """The ``<output>.parts`` directory of one 2D run (records hold the 2D fields)."""

    def write_row(self, index: int, time: float, fields: Mapping[str, NDArray] | None,
                  values: Mapping[str, Any]) -> None:
        arrays: dict[str, Any] = {"time": np.float64(time)}
        if fields is not None:
            for name in FIELD_NAMES_2D:
                arrays[name] = np.asarray(fields[name], dtype=float)
        for name, value in values.items():
            if name == "time" or name in FIELD_NAMES_2D:
                raise ValueError(f"a recorded value cannot be named {name!r}")
            arrays[name] = np.asarray(value, dtype=float)
        _atomic_savez(self._row_path(index), **arrays)


def assemble_2d(run: RunDirectory2D, X: NDArray, Y: NDArray, attrs: Mapping[str, Any],
                variables: Sequence[RecordedVariable]) -> Path:
    """Write the records of a 2D run into its netCDF output file (one slice at a time)."""
    rows = run.rows()
    n = len(rows)
    N1, N2 = len(X), len(Y)
    out = run.output
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    with h5netcdf.File(tmp, "w") as f:
        f.dimensions = {"time": n, "X": N1, "Y": N2}
        for name, values, text in (("X", X, "first reference coordinate"),
                                   ("Y", Y, "second reference coordinate")):
            v = f.create_variable(name, (name,), float)
            v[:] = values
            v.attrs["long_name"] = text
        vt = f.create_variable("time", ("time",), float)
        vt.attrs["long_name"] = "time"
        fields = {}
        for name in FIELD_NAMES_2D:
            fields[name] = f.create_variable(
                name, ("time", "X", "Y"), float, chunks=(1, N1, N2), compression="gzip",
                compression_opts=4, shuffle=True, fillvalue=np.nan,
            )
            fields[name].attrs["long_name"] = _FIELD_LONG_NAMES[name]
        recorded = RecordedWriter(f, run, rows, variables)
        for k, index in enumerate(rows):
            rec = run.read_row(index)
            vt[k] = rec["time"]
            if "phi" in rec:
                for name in FIELD_NAMES_2D:
                    fields[name][k, :, :] = rec[name]
            recorded.write(k, index, rec)
        for key, value in attrs.items():
            f.attrs[key] = value
    os.replace(tmp, out)
    return out
