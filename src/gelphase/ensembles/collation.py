"""Collation: the analysis time series of every run of a sweep in one dataset, with ensemble
statistics (:func:`collate`).

A sweep over 1D runs gathers the series the runs record (:data:`ANALYSIS_NAMES`). A sweep over
2D runs (``[grid] L = [L1, L2]``) has no such series in its files: each run's fields are
analysed with :func:`gelphase.twod.analysis.analyse` at every output time, and the series of
:data:`COLLATED_NAMES_2D` are gathered, with the arrest of the domain count and the morphology
of the realisations of each point (its most frequent kind and how often it occurs).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from .. import __version__
from ..parameters import ParameterError
from ..twod.schemes import scheme_settings
from .manifest import load_sweep_directory
from .run import ANALYSIS_NAMES, _decode, inspect_run
from .spec import run_seed

__all__ = ["collate", "COLLATED_NAMES_2D", "MISSING_MORPHOLOGY"]

_STATUS_CODES = {"missing": 0, "complete": 1, "failed": 2}

#: time series of each 2D run that :func:`collate` gathers (from
#: :func:`gelphase.twod.analysis.analyse` of the run's fields)
COLLATED_NAMES_2D: tuple[str, ...] = (
    "domain_count",
    "network_domain_count",
    "mean_radius",
    "peak_wavelength",
    "morphology",
    "free_energy",
    "grid_scale_fraction",
)

#: the morphology code of a run (or an output time) without data, and of a point without a
#: complete realisation
MISSING_MORPHOLOGY = -1

_DOCS_1D = {
    "droplet_count": "number of droplets",
    "mean_droplet_size": "mean droplet length R (lab frame)",
    "pattern_length": "L / droplet_count (NaN without droplets)",
    "peak_wavelength": "wavelength of the structure-factor peak",
    "free_energy": "total free energy F",
    "mass": "network volume sum(phi) dx",
    "arrest_time": "earliest output time from which the droplet count keeps its final value "
                   "(NaN: still coarsening at t_end)",
}

_DOCS_2D = {
    "domain_count": "number of domains of the solvent-rich phase (droplets)",
    "network_domain_count": "number of domains of the network-rich phase (inverse droplets)",
    "mean_radius": "mean lab-frame equivalent radius sqrt(A / pi) of the domains (NaN without domains)",
    "peak_wavelength": "characteristic lab length 2 pi / k_peak of the radially averaged structure "
                       "factor (NaN for a uniform field)",
    "morphology": "morphology code, see flag_meanings (-1: no data)",
    "free_energy": "discrete free energy (per unit depth)",
    "grid_scale_fraction": "share of the swelling's variation in the outer third of the grid's "
                           "wavenumbers (small when the reference grid resolves the pattern)",
    "arrest_time": "earliest output time from which the domain counts of both phases keep their "
                   "final values, if they kept them over at least the last decade (NaN: a count "
                   "changed within the last decade before t_end)",
    "arrested": "1 if the domain counts of both phases did not change over the last decade before "
                "t_end, else 0 (also 0 without domains)",
    "arrested_length": "peak_wavelength at the last output time of an arrested run (NaN: not arrested)",
}


@dataclasses.dataclass(frozen=True)
class _Layout:
    """What collation gathers from the runs of one kind (1D or 2D)."""

    series: tuple[str, ...]  # per run and output time, with statistics
    derived: tuple[str, ...]  # per complete run, with statistics
    scalars: tuple[str, ...]  # per run, no statistics (besides status and seed)
    docs: dict[str, str]
    fields: tuple[str, ...]  # final fields with --fields
    read: Callable[[Path, int, bool], "_RunData"]


@dataclasses.dataclass
class _RunData:
    """What one run file contributes."""

    time: NDArray  # its output times
    series: dict[str, NDArray]  # padded to the sweep's output times
    scalars: dict[str, Any]  # status, seed and the per-run scalars of its layout
    derived: dict[str, float]  # of a complete run
    final: dict[str, NDArray] | None  # final fields (with fields=True)
    grid: dict[str, NDArray] | None = None  # their coordinates
    attrs: dict[str, Any] = dataclasses.field(default_factory=dict)  # attributes of the sweep
    problem: str = ""  # why its series are missing


def _padded(values: NDArray, n_times: int) -> NDArray:
    out = np.full(n_times, np.nan)
    values = np.asarray(values, dtype=float)[:n_times]
    out[: values.size] = values
    return out


def _read_run(path: Path, n_times: int, fields: bool) -> _RunData:
    """Analysis series (padded to ``n_times``), per-run scalars and final fields of a 1D file."""
    import h5netcdf

    from ..analysis import arrest_time

    with h5netcdf.File(path, "r") as f:
        nt = f.dimensions["time"].size
        series = {name: _padded(f.variables[name][:], n_times) for name in ANALYSIS_NAMES}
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
        final = grid = None
        if fields and nt:
            final = {name: np.asarray(f.variables[name][nt - 1, :], dtype=float) for name in ("phi", "sigma")}
            grid = {"x": np.asarray(f.variables["x"][:], dtype=float)}
    derived = {}
    if scalars["status"] == "complete":
        derived["arrest_time"] = float(arrest_time(time, series["droplet_count"][:nt]))
    return _RunData(time, series, scalars, derived, final, grid)


#: attributes of the first 2D run that describe every run of the sweep (the cell and its grid)
_CELL_ATTRS = ("base", "couple_modulus", "scheme", *scheme_settings(), "L1", "L2", "N1", "N2", "dx1", "dx2")
#: attributes of :func:`gelphase.twod.analysis.analyse` that record how the fields were analysed
_ANALYSIS_ATTRS = ("threshold", "phase", "connectivity", "domain_depth", "stripe_anisotropy",
                   "droplet_fill")


def _read_run_2d(path: Path, n_times: int, fields: bool) -> _RunData:
    """The 2D analysis of one run file (:func:`gelphase.twod.analysis.analyse`), padded."""
    from ..analysis import arrest_time, final_intervals, is_arrested
    from ..twod.analysis import analyse

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        keep = [name for name in ("phi", "free_energy", "steps") if name in ds]
        ds = ds[keep].load()
    time = np.asarray(ds["time"].values, dtype=float)
    nt = time.size
    attrs = ds.attrs
    scalars = {
        "status": str(_decode(attrs["status"])),
        "seed": int(_decode(attrs["seed"])),
        "t_reached": float(time[-1]) if nt else np.nan,
        "steps": float(ds["steps"].values[-1]) if nt else np.nan,
        "wall_time": float(_decode(attrs.get("stats_wall_time", np.nan))),
    }
    series = {name: np.full(n_times, np.nan) for name in COLLATED_NAMES_2D}
    derived: dict[str, float] = {}
    info = {name: _decode(attrs[name]) for name in _CELL_ATTRS if name in attrs}
    problem = ""
    # arrest as in the figure 8 report: no count change over the last decade before t_end
    last_decade = final_intervals(time) if nt >= 2 else 1
    try:
        result = analyse(ds, min_intervals=last_decade) if nt else None
    except ParameterError as exc:  # fields the analysis cannot take: the run without its series
        result, problem = None, f"series left out, its fields cannot be analysed ({exc})"
    if result is not None:
        for name in COLLATED_NAMES_2D:
            series[name] = _padded(result[name].values, n_times)
        info.update({name: result.attrs[name] for name in _ANALYSIS_ATTRS})
        if scalars["status"] == "complete":
            # arrested: the domain counts of both phases have not changed over the last decade
            # (one phase may be a single percolating matrix, whose count says nothing), and
            # there are domains
            times = result["time"].values
            network = result["network_domain_count"].values
            both = (int(result.attrs["arrested"])
                    and is_arrested(times, network, min_intervals=last_decade))
            domains = result["domain_count"].values[-1] + network[-1] > 0
            arrested = int(both and domains)
            # NaN unless both counts are arrested (np.maximum propagates NaN, max() would not)
            derived["arrest_time"] = float(np.maximum(result.attrs["arrest_time"],
                                                      arrest_time(times, network, min_intervals=last_decade)))
            derived["arrested"] = float(arrested)
            derived["arrested_length"] = float(result["peak_wavelength"].values[-1]) if arrested else np.nan
    final = grid = None
    if fields and nt:
        phi = ds["phi"].transpose("time", "X", "Y")
        final = {"phi": np.asarray(phi.values[-1], dtype=float)}
        grid = {"X": np.asarray(ds["X"].values, dtype=float), "Y": np.asarray(ds["Y"].values, dtype=float)}
    return _RunData(time, series, scalars, derived, final, grid, info, problem)


_LAYOUT_1D = _Layout(
    series=ANALYSIS_NAMES,
    derived=("arrest_time",),
    scalars=("t_reached", "steps", "wall_time", "fast_forwarded_from"),
    docs=_DOCS_1D,
    fields=("phi", "sigma"),
    read=_read_run,
)

_LAYOUT_2D = _Layout(
    series=tuple(name for name in COLLATED_NAMES_2D if name != "morphology"),
    derived=("arrest_time", "arrested", "arrested_length"),
    scalars=("t_reached", "steps", "wall_time"),
    docs=_DOCS_2D,
    fields=("phi",),
    read=_read_run_2d,
)

_SCALAR_DOCS = {
    "t_reached": "last output time reached",
    "steps": "accepted integrator steps",
    "wall_time": "integration wall time (s)",
    "fast_forwarded_from": "output time from which the run was fast-forwarded (NaN: integrated to the end)",
}


def _ensemble_statistics(values: NDArray, axis: int) -> tuple[NDArray, NDArray, NDArray]:
    """NaN-aware mean, sample standard deviation (ddof = 1) and count of finite values."""
    count = np.sum(np.isfinite(values), axis=axis)
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(values, axis=axis)
        std = np.nanstd(values, axis=axis, ddof=1)
    std = np.where(count >= 2, std, np.nan)
    return mean, std, count


def _most_frequent(codes: NDArray, axis: int, n_kinds: int) -> tuple[NDArray, NDArray, NDArray]:
    """Most frequent code along ``axis`` (ties: the smallest), its fraction and the count of codes.

    ``codes`` holds float codes ``0 .. n_kinds - 1`` or NaN (no data); where every value is NaN
    the mode is :data:`MISSING_MORPHOLOGY` and the fraction NaN.
    """
    counts = np.stack([np.sum(codes == k, axis=axis) for k in range(n_kinds)])
    total = np.sum(np.isfinite(codes), axis=axis)
    mode = np.where(total > 0, np.argmax(counts, axis=0), MISSING_MORPHOLOGY)
    with np.errstate(invalid="ignore", divide="ignore"):
        fraction = np.where(total > 0, np.max(counts, axis=0) / np.maximum(total, 1), np.nan)
    return mode.astype(np.int8), fraction, total


def _morphology_attrs() -> dict[str, Any]:
    from ..twod.analysis import MORPHOLOGIES

    return {
        "flag_values": np.arange(len(MORPHOLOGIES), dtype=np.int8),
        "flag_meanings": " ".join(m.replace(" ", "_") for m in MORPHOLOGIES),
        "legend": ", ".join(f"{i}: {m}" for i, m in enumerate(MORPHOLOGIES)),
    }


def _as_codes(values: NDArray) -> NDArray:
    """Float codes with NaN as int8 codes with :data:`MISSING_MORPHOLOGY`."""
    return np.where(np.isfinite(values), values, MISSING_MORPHOLOGY).astype(np.int8)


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
        Also gather the final fields: ``phi_final`` and ``sigma_final`` (dims ..., realisation,
        x) of 1D runs, ``phi_final`` (dims ..., realisation, X, Y) of 2D runs. At paper scale
        (N = 4e4) that is 640 kB per 1D run: 2.6 GB for 4,000 runs.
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
        ``sweep`` holds the sweep as JSON, ``dims`` is 1.

        A sweep over 2D runs (attribute ``dims = 2``) has instead the series of
        :data:`COLLATED_NAMES_2D` from :func:`gelphase.twod.analysis.analyse` of each run
        (``domain_count``, ``mean_radius``, ``peak_wavelength``, ``free_energy``,
        ``grid_scale_fraction`` with their
        statistics as above; ``morphology``, an int8 code per run and output time, position
        in :data:`~gelphase.twod.analysis.MORPHOLOGIES`, -1 without data, with the attributes
        ``flag_values``, ``flag_meanings`` and ``legend``), the per-run ``arrest_time``,
        ``arrested`` (0/1: the domain counts of both phases unchanged over the last decade
        before t_end, :func:`gelphase.analysis.final_intervals`, as the figure 8 report decides
        arrest) and ``arrested_length`` (``peak_wavelength`` at the last time of an
        arrested run) with their statistics (``arrested_mean`` is the fraction of arrested
        realisations), and over the complete realisations of each point at each output time
        ``morphology_mode`` (the most frequent code, the smallest of a tie; -1 without a
        complete realisation), ``morphology_fraction`` (the fraction of the realisations with
        it) and ``morphology_count`` (the number of realisations). No ``fast_forwarded_from``
        (2D runs are not fast-forwarded). The attributes also hold the cell of the runs
        (``base``, ``couple_modulus``, ``L1``, ``L2``, ``N1``, ``N2``, ``dx1``, ``dx2``) and the
        settings of the analysis (``threshold``, ``phase``, ``connectivity``,
        ``domain_depth``, ``stripe_anisotropy``, ``droplet_fill``).
    """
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
    two_d = spec.dims == 2
    layout = _LAYOUT_2D if two_d else _LAYOUT_1D
    axes = spec.axis_list
    points = spec.points()
    times = spec.output_times()
    R, T = spec.realisations, times.size
    shape = (*spec.shape, R)
    series = {name: np.full((*shape, T), np.nan) for name in layout.series}
    codes = np.full((*shape, T), np.nan)
    per_run: dict[str, NDArray] = {
        "status": np.zeros(shape, np.int8),
        "seed": np.full(shape, -1, np.int64),
        **{name: np.full(shape, np.nan) for name in (*layout.scalars, *layout.derived)},
    }
    finals: dict[str, NDArray] = {}
    grid: dict[str, NDArray] | None = None
    info: dict[str, Any] = {}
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
            run = layout.read(path, T, fields)
            if not np.array_equal(run.time, times[: run.time.size]):
                problems.append(f"{point.id}/r{r:03d}: output times differ from the sweep's")
                continue
            if run.problem:
                problems.append(f"{point.id}/r{r:03d}: {run.problem}")
            for name in layout.series:
                series[name][idx] = run.series[name]
            if two_d:
                codes[idx] = run.series["morphology"]
                for name, value in run.attrs.items():
                    info.setdefault(name, value)
            per_run["status"][idx] = _STATUS_CODES[run.scalars["status"]]
            for name in ("seed", *layout.scalars):
                per_run[name][idx] = run.scalars[name]
            for name, value in run.derived.items():
                per_run[name][idx] = value
            if run.final is not None:
                if grid is None:
                    grid = run.grid
                    for name in layout.fields:
                        finals[name] = np.full((*shape, *run.final[name].shape), np.nan)
                for name in layout.fields:
                    finals[name][idx] = run.final[name]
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
    docs = layout.docs
    for name in (*layout.series, *layout.derived):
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
    if two_d:
        legend = _morphology_attrs()
        mode, fraction, total = _most_frequent(np.where(complete[..., None], codes, np.nan), r_axis,
                                               len(legend["flag_values"]))
        data_vars["morphology"] = ((*run_dims, "time"), _as_codes(codes),
                                   {"long_name": docs["morphology"], **legend})
        data_vars["morphology_mode"] = ((*dims, "time"), mode, {
            "long_name": "most frequent morphology code over complete realisations (ties: the "
                         "smallest code; -1: no complete realisation)", **legend})
        data_vars["morphology_fraction"] = ((*dims, "time"), fraction, {
            "long_name": "fraction of the complete realisations with morphology_mode"})
        data_vars["morphology_count"] = ((*dims, "time"), total.astype(np.int32), {
            "long_name": "number of complete realisations with a morphology"})
    data_vars["status"] = (run_dims, per_run["status"], {
        "long_name": "run status", "flag_values": np.array([0, 1, 2], np.int8),
        "flag_meanings": "missing complete failed"})
    data_vars["seed"] = (run_dims, per_run["seed"], {"long_name": "seed of the initial noise (-1: missing)"})
    for name in layout.scalars:
        data_vars[name] = (run_dims, per_run[name], {"long_name": _SCALAR_DOCS[name]})
    if finals:
        coords.update(grid)
        grid_dims = tuple(grid)
        for name in layout.fields:
            data_vars[f"{name}_final"] = ((*run_dims, *grid_dims), finals[name], {
                "long_name": f"{name} at the last stored output time"})
    attrs: dict[str, Any] = {
        "title": "gelphase sweep",
        "sweep_name": spec.name,
        "sweep": json.dumps(spec.model_dump(mode="json"), sort_keys=True),
        "axes": json.dumps({axis.dim: list(axis.fields) for axis in axes}),
        "dims": spec.dims,
        "realisations": R,
        "root_seed": spec.sweep.seed,
        "runs_complete": int(complete.sum()),
        "runs_failed": int((per_run["status"] == _STATUS_CODES["failed"]).sum()),
        "runs_missing": int((per_run["status"] == _STATUS_CODES["missing"]).sum()),
        "statistics": "mean, std (ddof = 1) and count over complete realisations, ignoring NaN",
    }
    if two_d:
        attrs["base"] = spec.grid.base or "isotropic"
        attrs.update(info)
        attrs["analysis"] = "gelphase.twod.analysis.analyse of each run's phi at every output time"
    attrs["gelphase_version"] = __version__
    attrs["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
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
