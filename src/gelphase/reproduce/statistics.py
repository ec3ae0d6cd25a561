"""Statistics of collated sweeps used by the claim checks: selection, final values over
realisations, strict arrest, onset of phase separation and power-law exponents.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

__all__ = ["final_values", "strict_arrest", "onset_time"]


def _sel(ds: xr.Dataset, **coords: Any) -> xr.Dataset:
    """Select coordinates present as dimensions (nearest for numbers); ignore the others."""
    for dim, value in coords.items():
        if dim in ds.dims:
            if isinstance(value, str):
                ds = ds.sel({dim: value})
            else:
                ds = ds.sel({dim: value}, method="nearest")
    return ds


def _complete(ds: xr.Dataset, name: str) -> xr.DataArray:
    """Per-run series ``name`` with incomplete runs masked (NaN)."""
    da = ds[name].astype(float)
    if "status" in ds:
        da = da.where(ds["status"] == 1)
    return da


def final_values(ds: xr.Dataset, name: str) -> tuple[xr.DataArray, xr.DataArray, xr.DataArray]:
    """Mean, standard error and number of realisations of ``name`` at the last output time."""
    da = _complete(ds, name).isel(time=-1)
    n = da.count("realisation")
    mean = da.mean("realisation", skipna=True)
    std = da.std("realisation", skipna=True, ddof=1) if da.sizes["realisation"] > 1 else xr.zeros_like(mean)
    se = (std / np.sqrt(n.where(n > 0))).fillna(0.0)
    return mean, se, n


def _time_index(times: NDArray, t: float) -> int:
    """Index of the last output time <= t (at least 0)."""
    return max(0, int(np.searchsorted(times, t * (1 + 1e-9), side="right")) - 1)


ArrayLikeF = Any


def strict_arrest(times: ArrayLikeF, counts: ArrayLikeF, decade_fraction: float = 1.0) -> NDArray:
    """Arrest time requiring the count to stay unchanged over the last ``decade_fraction`` decade.

    Like :func:`gelphase.analysis.arrest_time` with ``min_intervals`` = the number of output
    intervals in that last stretch (:func:`gelphase.analysis.final_intervals`), so a slowly
    coarsening run that happened not to lose a droplet over a single output interval is not
    counted as arrested.
    """
    from ..analysis import arrest_time, final_intervals

    times = np.asarray(times, float)
    k = final_intervals(times, decade_fraction) if times.size >= 2 else 1
    return np.asarray(arrest_time(times, counts, min_intervals=k))


def droplet_onset_time(times: ArrayLikeF, counts: ArrayLikeF) -> NDArray:
    """Onset of phase separation: the first output time with at least one droplet.

    A droplet is a phase-separated domain (:mod:`gelphase.analysis`: a run below the threshold
    with a minimum depth), so the uniform noisy state counts none and the first droplet marks
    the onset. ``inf`` for runs that never separate. Leading axes are independent series.
    """
    times = np.asarray(times, float)
    c = np.nan_to_num(np.asarray(counts, float), nan=0.0)
    separated = c > 0
    first = np.argmax(separated, axis=-1)
    return np.where(separated.any(axis=-1), times[first], np.inf)


def onset_time(times: ArrayLikeF, free_energy: ArrayLikeF, fraction: float = 0.5,
               min_change: float = 1e-3) -> NDArray:
    """Onset by the free energy: first time ``|F(t) - F(0)|`` reaches ``fraction`` of its maximum.

    A cross-check of :func:`droplet_onset_time`: the free energy changes by a large amount only
    when the profile separates. Runs whose free energy changes by less than ``min_change`` per unit
    length ... are taken as not separating (inf). Leading axes are independent series.
    """
    times = np.asarray(times, float)
    F = np.asarray(free_energy, float)
    dF = np.abs(F - F[..., :1])
    peak = np.nanmax(np.where(np.isfinite(dF), dF, -np.inf), axis=-1)
    reached = dF >= fraction * peak[..., None]
    first = np.argmax(reached, axis=-1)
    out = np.where(peak > min_change, times[first], np.inf)
    return out


def _fit_power(x: NDArray, y: NDArray) -> tuple[float, float]:
    """Exponent and its standard error of y ~ x**a by least squares in log-log."""
    use = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if use.sum() < 2:
        return math.nan, math.nan
    lx, ly = np.log(x[use]), np.log(y[use])
    if use.sum() == 2:
        return float(np.polyfit(lx, ly, 1)[0]), math.nan
    coef, cov = np.polyfit(lx, ly, 1, cov=True)
    return float(coef[0]), float(np.sqrt(cov[0, 0]))
