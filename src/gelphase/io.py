"""Crash-safe run output: per-output-time records, checkpoints and the final netCDF file.

While a run is going, everything lives in a directory ``<output>.parts/`` next to the final
file:

``run.json``
    the run's configuration (parameters, grid, times, seed, solver options);
``row-000012.npz``
    one record per output time (fields and scalar diagnostics), written atomically
    (temporary file + ``os.replace``), so a record is either complete or absent;
``checkpoint.npz``
    the integrator state after the last checkpointed output time, written atomically.

:func:`assemble` turns the records into one netCDF file (h5netcdf engine, compressed,
written to a temporary name and renamed), row by row so memory stays bounded. A run killed
at any moment leaves a directory from which ``resume`` continues; a run that fails with an
error is assembled from the records it has, so its output stays valid and readable.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any

import h5netcdf
import numpy as np
import xarray as xr
from numpy.typing import NDArray

__all__ = ["RunDirectory", "assemble", "open_run", "FIELD_NAMES", "SCALAR_NAMES"]

FIELD_NAMES = ("phi", "sigma")
SCALAR_NAMES = (
    "free_energy",
    "mass",
    "droplet_count",
    "mean_droplet_size",
    "pattern_length",
    "peak_wavelength",
    "step_size",
    "steps",
)

_SCALAR_DOCS = {
    "free_energy": "total free energy F of the discrete state (paper eq. PsiTot)",
    "mass": "network volume sum(phi) dx (conserved)",
    "droplet_count": "number of droplets (periodic runs with phi below the threshold)",
    "mean_droplet_size": "mean droplet length R in the lab frame",
    "pattern_length": "L / droplet_count",
    "peak_wavelength": "wavelength of the structure-factor peak",
    "step_size": "integrator step size when the output time was reached",
    "steps": "accepted integrator steps up to this output time",
}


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

    def write_row(self, index: int, time: float, fields: dict[str, NDArray] | None,
                  scalars: dict[str, float]) -> None:
        """Record output number ``index`` (fields may be None: not stored at this time)."""
        arrays: dict[str, Any] = {"time": np.float64(time)}
        for name in FIELD_NAMES:
            if fields is not None:
                arrays[name] = np.asarray(fields[name], dtype=float)
        for name in SCALAR_NAMES:
            arrays[name] = np.float64(scalars.get(name, np.nan))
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


def assemble(run: RunDirectory, x: NDArray, attrs: dict[str, Any], n_times: int | None = None) -> Path:
    """Write the records of ``run`` into its netCDF output file; returns the path.

    Records are copied one at a time. Fields not stored at an output time are NaN rows
    (they cost almost nothing after compression).
    """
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
        scalars = {}
        for name in SCALAR_NAMES:
            scalars[name] = f.create_variable(name, ("time",), float)
            scalars[name].attrs["long_name"] = _SCALAR_DOCS[name]
        stored = []
        for k, index in enumerate(rows):
            rec = run.read_row(index)
            vt[k] = rec["time"]
            if "phi" in rec:
                stored.append(float(rec["time"]))
                for name in FIELD_NAMES:
                    fields[name][k, :] = rec[name]
            for name in SCALAR_NAMES:
                scalars[name][k] = rec[name]
        for key, value in attrs.items():
            f.attrs[key] = value
        f.attrs["field_times"] = np.asarray(stored, dtype=float)
    os.replace(tmp, out)
    return out


def open_run(path: str | os.PathLike) -> xr.Dataset:
    """Open a run's netCDF output as an :class:`xarray.Dataset` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()
