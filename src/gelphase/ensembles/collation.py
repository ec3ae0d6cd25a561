"""Collation: the analysis time series of every run of a sweep in one dataset, with ensemble
statistics (:func:`collate`).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from .. import __version__
from ..parameters import ParameterError
from .manifest import load_sweep_directory
from .run import ANALYSIS_NAMES, _decode, inspect_run
from .spec import run_seed

__all__ = ["collate"]

_STATUS_CODES = {"missing": 0, "complete": 1, "failed": 2}


def _read_run(path: Path, n_times: int, fields: bool):
    """Analysis series (padded to ``n_times``), per-run scalars and final fields of one file."""
    import h5netcdf

    with h5netcdf.File(path, "r") as f:
        nt = f.dimensions["time"].size
        series = {}
        for name in ANALYSIS_NAMES:
            values = np.full(n_times, np.nan)
            values[:nt] = np.asarray(f.variables[name][:], dtype=float)[:n_times]
            series[name] = values
        time = np.asarray(f.variables["time"][:], dtype=float)
        steps = np.asarray(f.variables["steps"][:], dtype=float)
        scalars = {
            "status": str(_decode(f.attrs["status"])),
            "seed": int(_decode(f.attrs["seed"])),
            "t_reached": float(time[-1]) if nt else np.nan,
            "steps": float(steps[-1]) if nt else np.nan,
            "wall_time": float(_decode(f.attrs.get("stats_wall_time", np.nan))),
            "fast_forwarded_from": float(_decode(f.attrs.get("fast_forwarded_from", np.nan))),
        }
        final = None
        if fields and nt:
            final = {name: np.asarray(f.variables[name][nt - 1, :], dtype=float) for name in ("phi", "sigma")}
            final["x"] = np.asarray(f.variables["x"][:], dtype=float)
    return time, series, scalars, final


def _ensemble_statistics(values: NDArray, axis: int) -> tuple[NDArray, NDArray, NDArray]:
    """NaN-aware mean, sample standard deviation (ddof = 1) and count of finite values."""
    count = np.sum(np.isfinite(values), axis=axis)
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(values, axis=axis)
        std = np.nanstd(values, axis=axis, ddof=1)
    std = np.where(count >= 2, std, np.nan)
    return mean, std, count


def collate(
    directory: str | os.PathLike,
    output: str | os.PathLike | None = None,
    *,
    fields: bool = False,
    format: Literal["netcdf", "zarr"] = "netcdf",
    write: bool = True,
) -> xr.Dataset:
    """Gather the analysis results of every run of a sweep, with ensemble statistics.

    Parameters
    ----------
    directory : path
        The sweep directory.
    output : path, optional
        Where to save (default ``DIR/collated.nc``, or ``DIR/collated.zarr`` for zarr).
    fields : bool
        Also gather the final fields ``phi_final`` and ``sigma_final`` (dims ..., realisation, x).
        At paper scale (N = 4e4) that is 640 kB per run: 2.6 GB for 4,000 runs.
    format : {"netcdf", "zarr"}
        File format (zarr needs the ``zarr`` package).
    write : bool
        Save the dataset (False: only return it).

    Returns
    -------
    xarray.Dataset
        Dimensions (axis dims..., realisation, time). For each series ``v`` of
        :data:`ANALYSIS_NAMES` and for ``arrest_time``: ``v`` per run, ``v_mean``, ``v_std``
        (sample standard deviation, ddof = 1) and ``v_count`` (number of finite values) over
        the *complete* realisations, NaN-aware (``pattern_length`` is NaN without droplets,
        ``arrest_time`` NaN for a run still coarsening). Per run: ``status`` (0 missing,
        1 complete, 2 failed), ``seed``, ``t_reached``, ``steps``, ``wall_time`` and
        ``fast_forwarded_from`` (NaN unless the run was fast-forwarded). A tied axis
        ``"G=K"`` is the dimension ``G`` with ``K`` as a coordinate along it. The attribute
        ``sweep`` holds the sweep as JSON.
    """
    from ..analysis import arrest_time

    if format not in ("netcdf", "zarr"):
        raise ParameterError(f"format = {format!r}: choose 'netcdf' or 'zarr'")
    if write and format == "zarr":
        try:
            import zarr  # noqa: F401
        except ImportError:
            raise ParameterError(
                "zarr output needs the 'zarr' package, which is not installed: "
                "pip install gelphase[zarr], or use netCDF (the default)"
            ) from None
    directory = Path(directory).resolve()
    spec = load_sweep_directory(directory)
    if spec.dims == 2:
        raise ParameterError(
            f"{directory}: collate does not support sweeps over 2D runs yet ([grid] L = "
            f"{list(spec.grid.L)}); read the runs' files (runs/<point>/rNNN.nc) directly"
        )
    axes = spec.axis_list
    points = spec.points()
    times = spec.output_times()
    R, T = spec.realisations, times.size
    shape = (*spec.shape, R)
    series = {name: np.full((*shape, T), np.nan) for name in ANALYSIS_NAMES}
    per_run = {
        "status": np.zeros(shape, np.int8),
        "seed": np.full(shape, -1, np.int64),
        "t_reached": np.full(shape, np.nan),
        "steps": np.full(shape, np.nan),
        "wall_time": np.full(shape, np.nan),
        "fast_forwarded_from": np.full(shape, np.nan),
        "arrest_time": np.full(shape, np.nan),
    }
    finals: dict[str, NDArray] = {}
    x = None
    problems: list[str] = []
    for point in points:
        for r in range(R):
            path = directory / "runs" / point.id / f"r{r:03d}.nc"
            idx = (*point.index, r)
            expected_seed = run_seed(spec.sweep.seed, point.id, r)
            state = inspect_run(path, seed=expected_seed, n_times=T)
            if not state.done:
                if state.state == "corrupt":
                    problems.append(state.message)
                continue
            t_run, values, scalars, final = _read_run(path, T, fields)
            if not np.array_equal(t_run, times[: t_run.size]):
                problems.append(f"{point.id}/r{r:03d}: output times differ from the sweep's")
                continue
            for name in ANALYSIS_NAMES:
                series[name][idx] = values[name]
            per_run["status"][idx] = _STATUS_CODES[scalars["status"]]
            for name in ("seed", "t_reached", "steps", "wall_time", "fast_forwarded_from"):
                per_run[name][idx] = scalars[name]
            if scalars["status"] == "complete":
                per_run["arrest_time"][idx] = arrest_time(times, values["droplet_count"])
            if final is not None:
                if x is None:
                    x = final["x"]
                    for name in ("phi", "sigma"):
                        finals[name] = np.full((*shape, x.size), np.nan)
                for name in ("phi", "sigma"):
                    finals[name][idx] = final[name]
    if problems:
        warnings.warn("collate skipped runs: " + "; ".join(problems), RuntimeWarning, stacklevel=2)

    dims = [axis.dim for axis in axes]
    run_dims = (*dims, "realisation")
    coords: dict[str, Any] = {}
    for axis in axes:
        values = np.asarray(axis.values)
        for name in axis.fields:
            coords[name] = (axis.dim, values)
    coords["realisation"] = np.arange(R)
    coords["time"] = times
    coords["point_id"] = (tuple(dims), np.array([p.id for p in points], dtype=object).reshape(spec.shape)
                          if dims else np.array(points[0].id, dtype=object))
    data_vars: dict[str, Any] = {}
    complete = per_run["status"] == _STATUS_CODES["complete"]
    r_axis = len(dims)
    docs = {
        "droplet_count": "number of droplets",
        "mean_droplet_size": "mean droplet length R (lab frame)",
        "pattern_length": "L / droplet_count (NaN without droplets)",
        "peak_wavelength": "wavelength of the structure-factor peak",
        "free_energy": "total free energy F",
        "mass": "network volume sum(phi) dx",
        "arrest_time": "earliest output time from which the droplet count keeps its final value "
                       "(NaN: still coarsening at t_end)",
    }
    for name in (*ANALYSIS_NAMES, "arrest_time"):
        values = series[name] if name in series else per_run[name]
        var_dims = (*run_dims, "time") if name in series else run_dims
        mask = complete[..., None] if name in series else complete
        mean, std, count = _ensemble_statistics(np.where(mask, values, np.nan), r_axis)
        stat_dims = tuple(d for d in var_dims if d != "realisation")
        data_vars[name] = (var_dims, values, {"long_name": docs[name]})
        data_vars[f"{name}_mean"] = (stat_dims, mean, {"long_name": f"mean over complete realisations of {name}"})
        data_vars[f"{name}_std"] = (stat_dims, std, {
            "long_name": f"sample standard deviation (ddof = 1) over complete realisations of {name}"})
        data_vars[f"{name}_count"] = (stat_dims, count.astype(np.int32), {
            "long_name": f"number of complete realisations with a finite {name}"})
    data_vars["status"] = (run_dims, per_run["status"], {
        "long_name": "run status", "flag_values": np.array([0, 1, 2], np.int8),
        "flag_meanings": "missing complete failed"})
    data_vars["seed"] = (run_dims, per_run["seed"], {"long_name": "seed of the initial noise (-1: missing)"})
    data_vars["t_reached"] = (run_dims, per_run["t_reached"], {"long_name": "last output time reached"})
    data_vars["steps"] = (run_dims, per_run["steps"], {"long_name": "accepted integrator steps"})
    data_vars["wall_time"] = (run_dims, per_run["wall_time"], {"long_name": "integration wall time (s)"})
    data_vars["fast_forwarded_from"] = (run_dims, per_run["fast_forwarded_from"], {
        "long_name": "output time from which the run was fast-forwarded (NaN: integrated to the end)"})
    if finals:
        coords["x"] = x
        for name in ("phi", "sigma"):
            data_vars[f"{name}_final"] = ((*run_dims, "x"), finals[name], {
                "long_name": f"{name} at the last stored output time"})
    ds = xr.Dataset(data_vars, coords=coords, attrs={
        "title": "gelphase sweep",
        "sweep_name": spec.name,
        "sweep": json.dumps(spec.model_dump(mode="json"), sort_keys=True),
        "axes": json.dumps({axis.dim: list(axis.fields) for axis in axes}),
        "realisations": R,
        "root_seed": spec.sweep.seed,
        "runs_complete": int(complete.sum()),
        "runs_failed": int((per_run["status"] == _STATUS_CODES["failed"]).sum()),
        "runs_missing": int((per_run["status"] == _STATUS_CODES["missing"]).sum()),
        "statistics": "mean, std (ddof = 1) and count over complete realisations, ignoring NaN",
        "gelphase_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    })
    if write:
        _save_collated(ds, directory, output, format)
    return ds


def _save_collated(ds: xr.Dataset, directory: Path, output: str | os.PathLike | None,
                   format: str) -> Path:
    import shutil

    if output is None:
        output = directory / ("collated.zarr" if format == "zarr" else "collated.nc")
    output = Path(output)
    tmp = output.with_name(output.name + ".tmp")
    if format == "zarr":
        shutil.rmtree(tmp, ignore_errors=True)
        ds.to_zarr(tmp, mode="w")
        shutil.rmtree(output, ignore_errors=True)
        os.replace(tmp, output)
        return output
    encoding = {
        name: {"compression": "gzip", "compression_opts": 4, "shuffle": True}
        for name, var in ds.data_vars.items() if var.dtype.kind in "fiu" and var.ndim > 0
    }
    ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
    os.replace(tmp, output)
    return output
