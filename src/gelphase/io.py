"""Crash-safe run output: per-output-time records, checkpoints and the final netCDF file.

While a run is going, everything lives in a directory ``<output>.parts/`` next to the final
file:

``run.json``
    the run's configuration (parameters, grid, times, seed, solver options);
``row-000012.npz``
    one record per output time: its time, the fields (when stored at that time) and the
    values of the observers evaluated there (built-in diagnostics and user observers, see
    :mod:`gelphase.observers`), each under its own name; written atomically (temporary file +
    ``os.replace``), so a record is either complete or absent;
``checkpoint.npz``
    the index of the next output time and the integrator's checkpoint state (keys
    ``integrator_<key>``, opaque here) after the last checkpointed output time, written
    atomically.

:func:`assemble` turns the records into one netCDF file (h5netcdf engine, compressed,
written to a temporary name and renamed), row by row so memory stays bounded; the recorded
quantities are described by :class:`RecordedVariable` (name, long name, interval in output
steps). A run killed at any moment leaves a directory from which ``resume`` continues; a run
that fails with an error is assembled from the records it has, so its output stays valid and
readable.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5netcdf
import numpy as np
import xarray as xr
from numpy.typing import NDArray

from .observers import BUILTIN_NAMES, BUILTIN_OBSERVERS

__all__ = ["RunDirectory", "RecordedVariable", "assemble", "open_run", "FIELD_NAMES", "SCALAR_NAMES"]

FIELD_NAMES = ("phi", "sigma")
#: the built-in diagnostics recorded at every output time (:data:`gelphase.observers.BUILTIN_NAMES`)
SCALAR_NAMES = BUILTIN_NAMES


@dataclass(frozen=True)
class RecordedVariable:
    """A quantity stored under ``name`` in the records of every ``interval``-th output time.

    In the assembled file it is a variable on the ``time`` dimension (``interval = 1``) or on
    its own dimension and coordinate ``time_<name>`` (the times at which it was recorded);
    array values add dimensions ``<name>_dim_0``, ... ``attrs`` are further variable attributes.
    """

    name: str
    long_name: str
    interval: int = 1
    attrs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def time_dim(self) -> str:
        return "time" if self.interval == 1 else f"time_{self.name}"


def _builtin_variables() -> list[RecordedVariable]:
    return [RecordedVariable(o.name, o.long_name) for o in BUILTIN_OBSERVERS]


def _atomic_savez(path: Path, **arrays: Any) -> None:
    """Write an ``.npz`` file atomically: complete or absent after a kill at any moment.

    (The rename makes it atomic for a killed process; no fsync, so a power loss may still
    lose the newest records, which a resumed run recomputes from its checkpoint.)
    """
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


class RunDirectory:
    """The ``<output>.parts`` directory of one run."""

    def __init__(self, output: str | os.PathLike):
        self.output = Path(output)
        self.path = self.output.with_name(self.output.name + ".parts")

    # ------------------------------------------------------------------ config
    def create(self, config: dict[str, Any]) -> None:
        """Start a fresh run directory (removing any previous one)."""
        if self.path.exists():
            shutil.rmtree(self.path)
        self.path.mkdir(parents=True)
        tmp = self.path / "run.json.tmp"
        tmp.write_text(json.dumps(config, indent=2, sort_keys=True))
        os.replace(tmp, self.path / "run.json")

    def exists(self) -> bool:
        return (self.path / "run.json").exists()

    def config(self) -> dict[str, Any]:
        return json.loads((self.path / "run.json").read_text())

    # ------------------------------------------------------------------ rows
    def _row_path(self, index: int) -> Path:
        return self.path / f"row-{index:06d}.npz"

    def write_row(self, index: int, time: float, fields: Mapping[str, NDArray] | None,
                  values: Mapping[str, Any]) -> None:
        """Record output number ``index``: the fields (None: not stored at this time) and the
        observed values (name -> number or array)."""
        arrays: dict[str, Any] = {"time": np.float64(time)}
        for name in FIELD_NAMES:
            if fields is not None:
                arrays[name] = np.asarray(fields[name], dtype=float)
        for name, value in values.items():
            if name == "time" or name in FIELD_NAMES:
                raise ValueError(f"a recorded value cannot be named {name!r}")
            arrays[name] = np.asarray(value, dtype=float)
        _atomic_savez(self._row_path(index), **arrays)

    def rows(self) -> list[int]:
        """Indices of the complete records, sorted."""
        return sorted(int(p.stem.split("-")[1]) for p in self.path.glob("row-*.npz"))

    def read_row(self, index: int) -> dict[str, Any]:
        with np.load(self._row_path(index)) as data:
            return {k: data[k] for k in data.files}

    def drop_rows_from(self, index: int) -> None:
        """Delete records with index >= ``index`` (written after the last checkpoint)."""
        for i in self.rows():
            if i >= index:
                self._row_path(i).unlink()

    # ------------------------------------------------------------------ checkpoint
    def write_checkpoint(self, state: dict[str, Any]) -> None:
        _atomic_savez(self.path / "checkpoint.npz", **state)

    def read_checkpoint(self) -> dict[str, Any] | None:
        path = self.path / "checkpoint.npz"
        if not path.exists():
            return None
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}

    def remove(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)


def _value_shape(run: RunDirectory, rows: Sequence[int], var: RecordedVariable) -> tuple[int, ...]:
    """Shape of ``var``'s values (from the first record holding it; () if there is none)."""
    for index in rows:
        if index % var.interval == 0:
            rec = run.read_row(index)
            if var.name in rec:
                return tuple(rec[var.name].shape)
    return ()


class RecordedWriter:
    """The recorded (observer) variables of a netCDF run file: created from the records of
    ``rows``, then written record by record (:meth:`write`). Shared by 1D and 2D files."""

    def __init__(self, f: Any, run: Any, rows: Sequence[int], variables: Sequence[RecordedVariable]):
        self.recorded: dict[str, tuple[RecordedVariable, Any, tuple]] = {}
        self.time_coords: dict[str, Any] = {}
        for var in variables:
            shape = _value_shape(run, rows, var)
            if var.interval != 1:
                f.dimensions[var.time_dim] = sum(1 for index in rows if index % var.interval == 0)
                tc = f.create_variable(var.time_dim, (var.time_dim,), float)
                tc.attrs["long_name"] = f"output times at which {var.name} was recorded"
                self.time_coords[var.name] = tc
            dims = [f"{var.name}_dim_{i}" for i in range(len(shape))]
            for dim, size in zip(dims, shape):
                f.dimensions[dim] = size
            v = f.create_variable(var.name, (var.time_dim, *dims), float, fillvalue=np.nan)
            v.attrs["long_name"] = var.long_name
            for key, value in var.attrs.items():
                v.attrs[key] = value
            self.recorded[var.name] = (var, v, shape)
        self.position = dict.fromkeys(self.recorded, 0)

    def write(self, k: int, index: int, rec: Mapping[str, Any]) -> None:
        """Write the values of record ``index`` (the ``k``-th output row)."""
        for name, (var, v, shape) in self.recorded.items():
            if index % var.interval:
                continue
            pos = k if var.interval == 1 else self.position[name]
            self.position[name] += 1
            if var.interval != 1:
                self.time_coords[name][pos] = rec["time"]
            if name not in rec:
                continue  # (not recorded: stays NaN)
            if rec[name].shape != shape:
                raise ValueError(
                    f"{name} has values of shape {rec[name].shape} at t = {float(rec['time']):g} "
                    f"but of shape {shape} before: its values must have a fixed shape"
                )
            v[pos] = rec[name]


def assemble(run: RunDirectory, x: NDArray, attrs: dict[str, Any], n_times: int | None = None,
             variables: Sequence[RecordedVariable] | None = None) -> Path:
    """Write the records of ``run`` into its netCDF output file; returns the path.

    Records are copied one at a time. Fields not stored at an output time are NaN rows
    (they cost almost nothing after compression). ``variables`` describes the recorded
    quantities (default: the built-in diagnostics).
    """
    variables = _builtin_variables() if variables is None else list(variables)
    rows = run.rows()
    n = len(rows) if n_times is None else min(n_times, len(rows))
    rows = rows[:n]
    N = len(x)
    out = run.output
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    with h5netcdf.File(tmp, "w") as f:
        f.dimensions = {"time": n, "x": N}
        vx = f.create_variable("x", ("x",), float, compression="gzip", compression_opts=4,
                               shuffle=True)
        vx[:] = x
        vx.attrs["long_name"] = "lab-frame position"
        vt = f.create_variable("time", ("time",), float)
        vt.attrs["long_name"] = "time"
        fields = {}
        for name in FIELD_NAMES:
            fields[name] = f.create_variable(
                name, ("time", "x"), float, chunks=(1, N), compression="gzip",
                compression_opts=4, shuffle=True, fillvalue=np.nan,
            )
        fields["phi"].attrs["long_name"] = "network volume fraction phi"
        fields["sigma"].attrs["long_name"] = "elastic Cauchy stress sigma"
        recorded = RecordedWriter(f, run, rows, variables)
        stored = []
        for k, index in enumerate(rows):
            rec = run.read_row(index)
            vt[k] = rec["time"]
            if "phi" in rec:
                stored.append(float(rec["time"]))
                for name in FIELD_NAMES:
                    fields[name][k, :] = rec[name]
            recorded.write(k, index, rec)
        for key, value in attrs.items():
            f.attrs[key] = value
        f.attrs["field_times"] = np.asarray(stored, dtype=float)
    os.replace(tmp, out)
    return out


def open_run(path: str | os.PathLike) -> xr.Dataset:
    """Open a run's netCDF output as an :class:`xarray.Dataset` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
