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

from ..io import RecordedVariable, RunDirectory, _atomic_savez, _value_shape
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
        recorded = {}
        time_coords = {}
        for var in variables:
            shape = _value_shape(run, rows, var)
            if var.interval != 1:
                f.dimensions[var.time_dim] = sum(1 for index in rows if index % var.interval == 0)
                tc = f.create_variable(var.time_dim, (var.time_dim,), float)
                tc.attrs["long_name"] = f"output times at which {var.name} was recorded"
                time_coords[var.name] = tc
            dims = [f"{var.name}_dim_{i}" for i in range(len(shape))]
            for dim, size in zip(dims, shape):
                f.dimensions[dim] = size
            v = f.create_variable(var.name, (var.time_dim, *dims), float, fillvalue=np.nan)
            v.attrs["long_name"] = var.long_name
            for key, value in var.attrs.items():
                v.attrs[key] = value
            recorded[var.name] = (var, v, shape)
        position = dict.fromkeys(recorded, 0)
        for k, index in enumerate(rows):
            rec = run.read_row(index)
            vt[k] = rec["time"]
            if "phi" in rec:
                for name in FIELD_NAMES_2D:
                    fields[name][k, :, :] = rec[name]
            for name, (var, v, shape) in recorded.items():
                if index % var.interval:
                    continue
                pos = k if var.interval == 1 else position[name]
                position[name] += 1
                if var.interval != 1:
                    time_coords[name][pos] = rec["time"]
                if name not in rec:
                    continue
                if rec[name].shape != shape:
                    raise ValueError(
                        f"{name} has values of shape {rec[name].shape} at t = {float(rec['time']):g} "
                        f"but of shape {shape} before: its values must have a fixed shape"
                    )
                v[pos] = rec[name]
        for key, value in attrs.items():
            f.attrs[key] = value
    os.replace(tmp, out)
    return out
