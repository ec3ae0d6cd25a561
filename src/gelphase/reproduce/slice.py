"""The report section of a paper-size slice of figure 8 (scale ``paper-slice``,
:func:`~gelphase.reproduce.slice.slice_section`): L_patt(G) at the paper's domain size against
the smaller scales, the runs arrested and fast-forwarded, and the measured cost against the
estimate.

The runs of the slice keep their whole time series, so L_patt at the paper's L = 2e4 is known at
every output time. Comparing it at t = 1e6 with the demo scale (L = 500, t_end = 1e6) and at
t = 1e7 with the medium scale (L = 2000, t_end = 1e7) isolates the domain size; comparing the
slice at t = 1e6, 1e7 and 1e8 isolates the run time. The smaller scales enter if their figure 8
sweep is in the same output directory (``DIR/data/<scale>/fig8_coarsening/collated.nc``).
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import xarray as xr

from .claim import _g
from .cost import _human_time, run_cost
from .points import linearly_unstable
from .report import ReportSection
from .statistics import _complete, _fit_power, _sel, _time_index, final_values, strict_arrest

__all__ = ["LpattColumn", "lpatt_column", "other_scales", "slice_section"]


class LpattColumn:
    """L_patt against G = K at one output time of one collated figure 8 sweep.

    Attributes
    ----------
    label : str
        What the column is, e.g. ``"paper size, t = 1e8"``.
    L, t : float
        Domain length and output time.
    G, mean, se, n : ndarray
        Moduli, mean L_patt, its standard error and the number of runs with droplets (NaN where
        the homogeneous state is linearly stable).
    """

    def __init__(self, label: str, L: float, t: float, G: np.ndarray, mean: np.ndarray,
                 se: np.ndarray, n: np.ndarray) -> None:
        self.label, self.L, self.t = label, float(L), float(t)
        self.G, self.mean, self.se, self.n = G, mean, se, n

    def at(self, G: float) -> tuple[float, float]:
        """Mean and standard error at modulus ``G`` (NaN if not simulated)."""
        i = np.flatnonzero(np.isclose(self.G, G, rtol=1e-9, atol=0.0))
        return (float(self.mean[i[0]]), float(self.se[i[0]])) if i.size else (math.nan, math.nan)

    def exponent(self, moduli: np.ndarray | None = None) -> tuple[float, float]:
        """Exponent a (and its standard error) of the fit mean L_patt ~ G^a, over ``moduli``
        (default: all of this column's)."""
        G = self.G if moduli is None else np.asarray(moduli, float)
        mean = np.array([self.at(g)[0] for g in G])
        return _fit_power(G, mean)


def lpatt_column(coarsening: xr.Dataset, label: str, *, t: float | None = None, flux: str = "A",
                 chi: float = 3.0) -> LpattColumn:
    """:class:`LpattColumn` of a collated figure 8 sweep at the last output time <= ``t``
    (default: the last one)."""
    ds = _sel(coarsening, flux=flux, chi=chi)
    times = np.asarray(ds["time"], float)
    i = times.size - 1 if t is None else _time_index(times, t)
    mean, se, n = final_values(ds.isel(time=slice(0, i + 1)), "pattern_length")
    keep = linearly_unstable(ds, flux, chi)
    L = float(json.loads(ds.attrs["sweep"])["grid"]["L"]) if "sweep" in ds.attrs else math.nan
    return LpattColumn(label, L, float(times[i]), np.asarray(ds["G"], float),
                       np.where(keep, np.asarray(mean, float), np.nan),
                       np.where(keep, np.asarray(se, float), np.nan), np.asarray(n, float))


def other_scales(directory: str | os.PathLike, names: tuple[str, ...] = ("demo", "medium")
                 ) -> dict[str, xr.Dataset]:
    """The collated figure 8 sweeps of other scales found in a reproduction's output directory
    ``directory`` (``directory/data/<name>/fig8_coarsening/collated.nc``), by scale name."""
    out = {}
    for name in names:
        path = Path(directory) / "data" / name / "fig8_coarsening" / "collated.nc"
        if path.exists():
            with xr.open_dataset(path, engine="h5netcdf") as ds:
                out[name] = ds.load()
    return out


def _fmt(mean: float, se: float) -> str:
    return "-" if not math.isfinite(mean) else f"{mean:.1f} ± {se:.1f}"


def _fmt_a(a: tuple[float, float]) -> str:
    if not math.isfinite(a[0]):
        return "-"
    return f"{a[0]:.3f}" + (f" ± {a[1]:.3f}" if math.isfinite(a[1]) else "")


def _common(a: LpattColumn, b: LpattColumn) -> np.ndarray:
    """The moduli at which both columns have a finite L_patt."""
    return np.array([g for g in a.G if math.isfinite(a.at(g)[0]) and math.isfinite(b.at(g)[0])])


def _differs(a: LpattColumn, b: LpattColumn) -> str:
    """Whether the exponents of two columns, fitted over their common moduli, differ by more
    than twice their combined standard error."""
    G = _common(a, b)
    if G.size < 3:
        return f"cannot be compared ({G.size} common moduli; a standard error needs 3)"
    ea, eb = a.exponent(G), b.exponent(G)
    err = math.hypot(ea[1], eb[1])
    diff = ea[0] - eb[0]
    verdict = "differs" if abs(diff) > 2 * err else "agrees within 2 standard errors"
    return (f"{verdict}: a = {_fmt_a(ea)} against {_fmt_a(eb)} over {G.size} common moduli "
            f"(difference {diff:+.3f} ± {err:.3f})")


def slice_section(coarsening: xr.Dataset, others: Mapping[str, xr.Dataset] | None = None, *,
                  flux: str = "A", chi: float = 3.0, workers: int | None = None) -> ReportSection:
    """The report section of a paper-size slice of figure 8.

    Parameters
    ----------
    coarsening : xarray.Dataset
        Collated ``fig8_coarsening`` sweep of the slice.
    others : mapping, optional
        Collated figure 8 sweeps of smaller scales by name (:func:`other_scales`).
    flux : {"A", "B"}
    chi : float
    workers : int, optional
        Workers the runs were shared between (for the wall time of the estimate).

    Returns
    -------
    ReportSection
        Paragraphs on what was run, the exponents and the cost; a table per modulus.
    """
    others = dict(others or {})
    ds = _sel(coarsening, flux=flux, chi=chi)
    times = np.asarray(ds["time"], float)
    t_end = float(times[-1])
    G = np.asarray(ds["G"], float)
    cols = [lpatt_column(coarsening, "", flux=flux, chi=chi)]
    for t in (1e7, 1e6):
        if times[0] < t < t_end:
            cols.append(lpatt_column(coarsening, "", t=t, flux=flux, chi=chi))
    for c in cols:
        c.label = f"this slice (L = {c.L:g}, t = {c.t:g})"
    ref: dict[str, LpattColumn] = {}
    for name, other in others.items():
        col = lpatt_column(other, "", flux=flux, chi=chi)
        col.label = f"{name} (L = {col.L:g}, t = {col.t:g})"
        ref[name] = col
    L = cols[0].L
    # arrest (count unchanged over the last decade) and fast-forward, per modulus
    n = np.asarray(_complete(ds, "droplet_count").transpose("G", "realisation", "time"), float)
    arrested = np.isfinite(strict_arrest(times, n))
    complete = np.asarray(ds["status"].transpose("G", "realisation"), int) == 1
    ff = (np.asarray(ds["fast_forwarded_from"].transpose("G", "realisation"), float)
          if "fast_forwarded_from" in ds else np.full(complete.shape, np.nan))
    wall = np.asarray(ds["wall_time"].transpose("G", "realisation"), float)
    dx = float(json.loads(ds.attrs["sweep"])["grid"]["dx"]) if "sweep" in ds.attrs else 0.5
    est = np.array([run_cost({"G": g, "ell": 2.0}, L, dx, t_end) for g in G])

    header = ["G = K", *(c.label for c in cols), *(c.label for c in ref.values()),
              "arrested", "fast-forwarded", "time per run (s)", "estimate per run (s)"]
    rows = []
    for i, g in enumerate(G):
        done = complete[i]
        rows.append([
            _g(g), *(_fmt(*c.at(g)) for c in cols), *(_fmt(*c.at(g)) for c in ref.values()),
            f"{int(arrested[i][done].sum())}/{int(done.sum())}",
            f"{int(np.isfinite(ff[i][done]).sum())}/{int(done.sum())}",
            f"{np.nanmean(wall[i][done]):.0f}" if done.any() else "-", f"{est[i]:.0f}"])

    n_done = int(complete.sum())
    paragraphs = [
        f"Figure 8B at chi = {chi:g}, ell = 2, flux {flux}, on the domain L = {L:g} "
        f"(the paper's: 2e4) to t_end = {t_end:g} (the paper's: 1e8): {n_done} complete runs of {complete.size} "
        f"({ds.sizes.get('realisation', 1)} realisations of each of {G.size} moduli). L_patt is "
        "the mean over the realisations ± its standard error (L / droplet count at the time "
        "given); moduli at which the homogeneous state is linearly stable are left out. The "
        "columns of the smaller scales are their own figure 8 runs at chi = "
        f"{chi:g}, from the same output directory.",
        f"Arrested (droplet count unchanged over the last decade before t_end): "
        f"{int(arrested[complete].sum())} of {n_done} runs "
        f"({100 * arrested[complete].mean():.0f}%)" if n_done else "No run is complete.",
    ]
    if n_done:
        paragraphs[-1] += (f"; fast-forwarded (a certified stable steady state filled the "
                           f"remaining output times): {int(np.isfinite(ff[complete]).sum())}.")
    # exponents: every column over all its moduli, and over the moduli common to all columns
    every = [*cols, *ref.values()]
    common = np.array([g for g in G if all(math.isfinite(c.at(g)[0]) for c in every)])
    parts = []
    for c in every:
        text = f"{c.label}: a = {_fmt_a(c.exponent())}"
        if common.size >= 2 and common.size < np.isfinite(c.mean).sum():
            text += f" (over the {common.size} common moduli: {_fmt_a(c.exponent(common))})"
        parts.append(text)
    paragraphs.append("Fitted L_patt ~ G^a (least squares in log-log; equilibrium theory: "
                      "-1/2): " + "; ".join(parts) + ".")
    by_t = {round(math.log10(c.t)): c for c in cols}
    verdicts = []
    for name, col in ref.items():
        same_t = by_t.get(round(math.log10(col.t)))
        if same_t is not None:
            verdicts.append(f"domain size at t = {col.t:g} (L = {col.L:g} -> {L:g}): the exponent "
                            + _differs(same_t, col))
    if len(cols) > 1:
        first = min(cols, key=lambda c: c.t)
        verdicts.append(f"run time at L = {L:g} (t = {first.t:g} -> {t_end:g}): the exponent "
                        + _differs(cols[0], first))
    if verdicts:
        paragraphs.append("Does the domain size or the run time change the exponent? "
                          + "; ".join(verdicts) + ".")
    if not ref:
        paragraphs.append("No smaller scale's figure 8 sweep was found in this output directory "
                          "(run e.g. `gelphase reproduce --scale medium --figures 8 -o DIR`).")
    measured = float(np.nansum(wall[complete]))
    predicted = float(np.sum(est * complete.sum(axis=1)))  # of the complete runs
    text = (f"Cost of the {n_done} complete runs: {_human_time(measured)} of integration "
            f"measured (sum of the runs' wall times), against {_human_time(predicted)} "
            f"estimated by the cost model of `reproduce --estimate`"
            + (f" (measured / estimated = {measured / predicted:.2f})" if predicted > 0 else ""))
    if workers:
        text += (f"; on {workers} worker{'s' if workers > 1 else ''} at least "
                 f"{_human_time(measured / workers)} of wall time (estimate: "
                 f"{_human_time(predicted / workers)})")
    paragraphs.append(text + ".")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return ReportSection(title=f"Slice of figure 8 at L = {L:g} (chi = {chi:g}, flux {flux})",
                             paragraphs=paragraphs, header=header, rows=rows,
                             figure=f"fig8_nonlocal_coarsening_{flux}")
