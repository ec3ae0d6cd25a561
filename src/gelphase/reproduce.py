r"""Reproduce the paper's figures 2-8, a pattern-selection figure (9) and a report of its claims.

Paulin, Qiang & Zwicker (2025), "Dynamics of phase separation in non-local elastic networks".

What is computed
----------------
Each simulated figure is backed by one or more *sweeps* (:mod:`gelphase.ensembles`), stored
under ``DIR/data/<scale>/<sweep>``; finished runs are never recomputed, so a second call only
re-draws the figures and re-writes the report.

========================  =======================================================================
sweep                     content
========================  =======================================================================
``fig4_kymographs``       ell = 0, chi = 2.5: G = K = 0.01 and 0.035, flux forms A *and* B, one
                          run each, phi and sigma kept at every output time (figure 4A)
``fig4_counts``           ell = 0, chi = 2.5: G = K = 0, 0.01, 0.02, many realisations (4B)
``fig6_profiles``         G = K = 0.01, chi = 3: ell = 0, 1, 5, one run each (figure 6)
``fig7_kymographs``       ell = 2, chi = 3: several G = K, one run each, fields kept (figure 7)
``fig8_coarsening``       ell = 2: chi x G = K, many realisations (figure 8 A and B, figure 9)
``check_domain_size``     as fig8 at chi = 3 for two G = K, on the doubled domain 2L
``check_resolution``      as fig8 at chi = 3 for two G = K, at half the grid spacing
========================  =======================================================================

Figures 2, 3 and 5 (linear stability) are computed directly
(:mod:`gelphase.figures.stability`); figure 9 from :func:`gelphase.figures.patterns.pattern_selection_data`
(cached as ``DIR/fig9_pattern_selection_<flux>.nc``) together with the simulated L_patt.

The claim checks (``check_*``) take collated datasets (dims ``flux``, axis dims,
``realisation``, ``time``) and return :class:`Claim` objects; :func:`write_report` turns them
into ``report.md`` and ``report.html``.
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
import os
import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from . import ensembles
from .parameters import ParameterError, Parameters

__all__ = [
    "Scale",
    "SCALES",
    "ALL_FIGURES",
    "Claim",
    "sweep_specs",
    "sweeps_for",
    "estimate_cost",
    "format_estimate",
    "run_sweeps",
    "load_collated",
    "load_runs",
    "final_values",
    "check_local_coarsening",
    "check_local_stiffness",
    "check_nonlocal_arrest",
    "check_lpatt_stiffness",
    "check_lpatt_chi",
    "check_kstar_patterned",
    "check_domain_size",
    "check_resolution",
    "check_flux_forms",
    "check_pattern_selection",
    "evaluate_claims",
    "write_report",
    "reproduce",
]

#: figure numbers that :func:`reproduce` can write
ALL_FIGURES: tuple[int, ...] = (2, 3, 4, 5, 6, 7, 8, 9)

#: root seed of every sweep's initial noise
ROOT_SEED = 2025

#: verdict words used in the report
SUPPORTED, PARTLY, NOT_SUPPORTED, INCONCLUSIVE, NOT_COMPUTED = (
    "supported", "partly supported", "not supported", "inconclusive", "not computed")


# =========================================================================== scales
@dataclasses.dataclass(frozen=True)
class Scale:
    """Sizes and parameter lists of one reproduction scale.

    Attributes
    ----------
    name : str
        ``"demo"``, ``"medium"`` or ``"paper"``.
    L_local, L_nonlocal : float
        Domain lengths of figure 4 (ell = 0) and of figures 6-8 (ell > 0).
    dx : float
        Grid spacing (the paper's 0.5).
    t_end : float
        Final time of every run.
    per_decade : int
        Output times per decade (log-spaced from t = 1).
    realisations : int
        Realisations per parameter point of the ensemble sweeps (figures 4B and 8).
    G_counts : tuple of float
        G = K of figure 4B.
    G_kymograph_local : tuple of float
        G = K of figure 4A (soft and stiff network).
    ell_profiles : tuple of float
        ell of figure 6.
    G_kymograph_nonlocal : tuple of float
        G = K of figure 7.
    G_coarsening : tuple of float
        G = K of figure 8 (dark to light).
    chi_coarsening : tuple of float
        chi of figure 8B (chi = 3 is figure 8A).
    window_local, window_nonlocal : float
        Width of the part of the domain shown in kymographs and profiles.
    G_checks : tuple of float
        G = K (a subset of ``G_coarsening``) of the domain-size and resolution checks.
    check_realisations : int
        Realisations per point of the checks.
    pattern_G : tuple of float
        G = K of the pattern-selection computation (a subset of ``G_coarsening``).
    pattern_dx, pattern_n : float, int
        Grid spacing and number of sampled periods of the pattern-selection computation.
    limits : str
        What this scale cannot show, for the report.
    """

    name: str
    L_local: float
    L_nonlocal: float
    dx: float
    t_end: float
    per_decade: int
    realisations: int
    G_counts: tuple[float, ...]
    G_kymograph_local: tuple[float, ...]
    ell_profiles: tuple[float, ...]
    G_kymograph_nonlocal: tuple[float, ...]
    G_coarsening: tuple[float, ...]
    chi_coarsening: tuple[float, ...]
    window_local: float
    window_nonlocal: float
    G_checks: tuple[float, ...]
    check_realisations: int
    pattern_G: tuple[float, ...]
    pattern_dx: float
    pattern_n: int
    limits: str = ""

    def describe(self) -> str:
        """One paragraph listing the sizes."""
        return (f"scale {self.name!r}: L = {self.L_local:g} (figure 4), {self.L_nonlocal:g} "
                f"(figures 6-8), dx = {self.dx:g}, t_end = {self.t_end:g}, "
                f"{self.realisations} realisations per point (checks: {self.check_realisations}), "
                f"G = K of figure 8: {', '.join(f'{g:g}' for g in self.G_coarsening)}; "
                f"chi: {', '.join(f'{c:g}' for c in self.chi_coarsening)}")


_PAPER_G = (1e-4, 3e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3)

SCALES: dict[str, Scale] = {
    "demo": Scale(
        name="demo", L_local=1000.0, L_nonlocal=500.0, dx=0.5, t_end=1e6, per_decade=5,
        realisations=3, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=(1e-4, 1e-3, 0.01, 0.03, 0.1, 0.3), chi_coarsening=(2.5, 3.0, 3.5),
        window_local=400.0, window_nonlocal=200.0, G_checks=(0.01, 0.1), check_realisations=3,
        pattern_G=(1e-3, 0.01, 0.03, 0.1, 0.3), pattern_dx=1.0, pattern_n=10,
        limits=("domains 10-40x shorter than the paper's, t_end = 1e6 instead of 1e8 and 3 "
                "realisations instead of 100: every verdict is indicative only; ensemble "
                "standard deviations rest on 3 runs, and the pattern-selection data use a "
                "coarse grid (dx = 1)"),
    ),
    "medium": Scale(
        name="medium", L_local=2000.0, L_nonlocal=2000.0, dx=0.5, t_end=1e7, per_decade=10,
        realisations=8, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=(1e-4, 1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3), chi_coarsening=(2.5, 3.0, 3.5),
        window_local=500.0, window_nonlocal=300.0, G_checks=(0.01, 0.1), check_realisations=8,
        pattern_G=(1e-3, 3e-3, 0.01, 0.03, 0.1, 0.3), pattern_dx=0.5, pattern_n=16,
        limits=("domains 5-10x shorter than the paper's, t_end = 1e7 instead of 1e8 and 8 "
                "realisations instead of 100: trends are resolved, error bars are wide"),
    ),
    "paper": Scale(
        name="paper", L_local=1e4, L_nonlocal=2e4, dx=0.5, t_end=1e8, per_decade=10,
        realisations=100, G_counts=(0.0, 0.01, 0.02), G_kymograph_local=(0.01, 0.035),
        ell_profiles=(0.0, 1.0, 5.0), G_kymograph_nonlocal=(0.001, 0.01, 0.1),
        G_coarsening=_PAPER_G, chi_coarsening=(2.5, 3.0, 3.5),
        window_local=1000.0, window_nonlocal=500.0, G_checks=(0.01, 0.1), check_realisations=20,
        pattern_G=tuple(float(g) for g in np.geomspace(1e-4, 0.3, 15)), pattern_dx=0.5,
        pattern_n=24,
        limits=("the paper's sizes; the G = K and chi lists of figures 7 and 8 are not stated "
                "in the paper and are gelphase's choice"),
    ),
}


# =========================================================================== sweeps
def _spec(name: str, scale: Scale, parameters: dict[str, Any], axes: dict[str, list[Any]], *,
          realisations: int, L: float, dx: float | None = None,
          field_times: str | list[float] = ()) -> ensembles.SweepSpec:
    return ensembles.parse_sweep({
        "sweep": {"name": name, "realisations": realisations, "seed": ROOT_SEED},
        "parameters": {"phi_mean": 0.4, **parameters},
        "axes": axes,
        "grid": {"L": float(L), "dx": float(dx if dx is not None else scale.dx)},
        "time": {"t_end": float(scale.t_end), "per_decade": scale.per_decade,
                 "field_times": field_times if field_times == "all" else list(field_times)},
        "initial": {"noise": 1e-3},
        "solver": {"name": "bdf", "checkpoint_interval": 600.0},
    }, source=name)


def sweep_specs(scale: Scale, flux: Sequence[str] = ("A",)) -> dict[str, ensembles.SweepSpec]:
    """Every sweep of a reproduction at ``scale``, by name (see the module docstring).

    Parameters
    ----------
    scale : Scale
    flux : sequence of {"A", "B"}
        Flux forms simulated (an axis ``flux`` of every sweep). ``fig4_kymographs`` always holds
        both forms, since they disagree on the stiff network of figure 4A.
    """
    flux = [str(f) for f in flux]
    local = {"chi": 2.5, "ell": 0.0}
    nonlocal_ = {"chi": 3.0, "ell": 2.0}
    return {
        "fig4_kymographs": _spec(
            "fig4_kymographs", scale, local,
            {"flux": ["A", "B"], "G=K": list(scale.G_kymograph_local)},
            realisations=1, L=scale.L_local, field_times="all"),
        "fig4_counts": _spec(
            "fig4_counts", scale, local, {"flux": flux, "G=K": list(scale.G_counts)},
            realisations=scale.realisations, L=scale.L_local),
        "fig6_profiles": _spec(
            "fig6_profiles", scale, {"chi": 3.0, "G": 0.01, "K": 0.01},
            {"flux": flux, "ell": list(scale.ell_profiles)}, realisations=1, L=scale.L_nonlocal),
        "fig7_kymographs": _spec(
            "fig7_kymographs", scale, nonlocal_,
            {"flux": flux, "G=K": list(scale.G_kymograph_nonlocal)},
            realisations=1, L=scale.L_nonlocal, field_times="all"),
        "fig8_coarsening": _spec(
            "fig8_coarsening", scale, {"ell": 2.0},
            {"flux": flux, "chi": list(scale.chi_coarsening), "G=K": list(scale.G_coarsening)},
            realisations=scale.realisations, L=scale.L_nonlocal),
        "check_domain_size": _spec(
            "check_domain_size", scale, nonlocal_, {"flux": flux, "G=K": list(scale.G_checks)},
            realisations=scale.check_realisations, L=2 * scale.L_nonlocal),
        "check_resolution": _spec(
            "check_resolution", scale, nonlocal_, {"flux": flux, "G=K": list(scale.G_checks)},
            realisations=scale.check_realisations, L=scale.L_nonlocal, dx=scale.dx / 2),
    }


#: sweeps each figure needs (figure 8 also feeds the checks of the report)
FIGURE_SWEEPS: dict[int, tuple[str, ...]] = {
    2: (), 3: (), 5: (),
    4: ("fig4_kymographs", "fig4_counts"),
    6: ("fig6_profiles",),
    7: ("fig7_kymographs",),
    8: ("fig8_coarsening", "check_domain_size", "check_resolution"),
    9: ("fig8_coarsening",),
}


def sweeps_for(figures: Sequence[int]) -> list[str]:
    """Names of the sweeps needed for ``figures``, in a fixed order."""
    wanted = {name for f in figures for name in FIGURE_SWEEPS[int(f)]}
    order = ("fig4_kymographs", "fig4_counts", "fig6_profiles", "fig7_kymographs",
             "fig8_coarsening", "check_domain_size", "check_resolution")
    return [name for name in order if name in wanted]


# =========================================================================== cost
#: measured cost of reference problem B1 (L = 1000, dx = 0.5, ell = 2, t = 1e5), seconds
B1_SECONDS = 2.0
#: exponent of the growth of the cost with t_end (fits B1 and P1 of benchmarks/RESULTS.md:
#: P1, L = 2e4 to t = 1e8, takes ~5-10 minutes)
T_EXPONENT = 0.3


def run_cost(params: Mapping[str, Any], L: float, dx: float, t_end: float) -> float:
    """Estimated wall time (s, one core) of one run, scaled from the benchmark problems.

    ``B1_SECONDS * (L / 1000) * (0.5 / dx)**1.5 * (t_end / 1e5)**0.3``, times 0.6 for local
    elasticity (fewer fields) and 2 for very soft networks (G < 1e-3, long coarsening). For
    P1 (L = 2e4, t = 1e8) this gives ~5 minutes, the lower end of the measured 5-10 minutes.
    """
    cost = B1_SECONDS * (L / 1000.0) * (0.5 / dx) ** 1.5 * (max(t_end, 1e3) / 1e5) ** T_EXPONENT
    if float(params.get("ell", 0.0)) == 0.0:
        cost *= 0.6
    if float(params.get("G", 0.0)) < 1e-3:
        cost *= 2.0
    return cost


@dataclasses.dataclass
class CostEstimate:
    """Estimated cost of a set of sweeps (runs not yet done only)."""

    runs: dict[str, int]
    pending: dict[str, int]
    core_seconds: dict[str, float]
    disk_bytes: dict[str, float]

    @property
    def total_core_seconds(self) -> float:
        return float(sum(self.core_seconds.values()))

    def wall_seconds(self, workers: int) -> float:
        return self.total_core_seconds / max(1, workers)


def estimate_cost(specs: Mapping[str, ensembles.SweepSpec], directory: str | os.PathLike | None = None
                  ) -> CostEstimate:
    """Core-seconds and disk space of the runs of ``specs`` that are not done yet in ``directory``."""
    runs, pending, seconds, disk = {}, {}, {}, {}
    for name, spec in specs.items():
        n_t = spec.output_times().size
        N = spec.grid.L / spec.grid.dx
        ft = spec.time.field_times
        rows = n_t if ft == "all" else len(ft) + 1
        runs[name] = spec.n_runs
        pending[name] = 0
        seconds[name] = 0.0
        disk[name] = 0.0
        for task in (spec.tasks(Path(directory) / name) if directory is not None else spec.tasks(".")):
            if directory is not None and ensembles.inspect_run(task.output, seed=task.seed,
                                                               n_times=task.n_times).done:
                continue
            pending[name] += 1
            seconds[name] += run_cost(task.parameters, spec.grid.L, spec.grid.dx, spec.time.t_end or 1e5)
            disk[name] += 2 * 8 * N * rows + 64 * n_t
    return CostEstimate(runs, pending, seconds, disk)


def _human_time(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def format_estimate(est: CostEstimate, workers: int) -> str:
    """A table of runs, pending runs, core time and disk space per sweep."""
    lines = [f"{'sweep':<20} {'runs':>6} {'to do':>6} {'core time':>10} {'disk':>9}"]
    for name in est.runs:
        lines.append(f"{name:<20} {est.runs[name]:>6} {est.pending[name]:>6} "
                     f"{_human_time(est.core_seconds[name]):>10} {est.disk_bytes[name] / 1e6:>7.0f} MB")
    lines.append(f"total: {sum(est.pending.values())} runs to do, "
                 f"{_human_time(est.total_core_seconds)} of core time, "
                 f"~{_human_time(est.wall_seconds(workers))} on {workers} worker(s) "
                 f"(estimated from benchmarks/RESULTS.md: B1 ~{B1_SECONDS:g} s, P1 ~5-10 min)")
    return "\n".join(lines)


# =========================================================================== running
def run_sweeps(specs: Mapping[str, ensembles.SweepSpec], directory: str | os.PathLike, *,
               workers: int | None = None, scheduler: str | None = None, serial: bool = False,
               progress: bool | None = None, log: Callable[[str], None] = print) -> dict[str, xr.Dataset]:
    """Run the runs of ``specs`` that are not done, on one Dask client, and collate each sweep.

    Returns the collated dataset of every sweep (also written to ``DIR/<sweep>/collated.nc``).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    est = estimate_cost(specs, directory)
    todo = sum(est.pending.values())
    with _client(todo, workers, scheduler, serial) as client:
        for name, spec in specs.items():
            if est.pending[name]:
                log(f"{name}: {est.pending[name]} of {est.runs[name]} runs to compute")
            status = ensembles.run_sweep(spec, directory / name, client=client,
                                         serial=serial or client is None, progress=progress)
            if status.failed:
                log(f"{name}: {status.failed} run(s) failed: "
                    + "; ".join(f"{k}: {v}" for k, v in list(status.failed_runs.items())[:3]))
    out = {}
    for name in specs:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out[name] = ensembles.collate(directory / name, fields=name == "fig6_profiles")
    return out


class _client:
    """Context manager: a Dask client when runs are pending and not ``serial``, else None."""

    def __init__(self, todo: int, workers: int | None, scheduler: str | None, serial: bool):
        self.todo, self.workers, self.scheduler, self.serial = todo, workers, scheduler, serial
        self._stack: list[Any] = []

    def __enter__(self):
        if self.todo == 0 or self.serial:
            return None
        from distributed import Client

        if self.scheduler is not None:
            try:
                client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(f"scheduler = {self.scheduler!r}: cannot connect ({exc})") from None
            self._stack.append(client)
            return client
        n = self.workers if self.workers is not None else ensembles._available_cores()
        cluster = ensembles.local_cluster(min(n, max(1, self.todo)))
        client = Client(cluster)
        self._stack += [cluster, client]
        return client

    def __exit__(self, *exc: Any) -> None:
        for obj in reversed(self._stack):
            obj.close()


def load_collated(directory: str | os.PathLike) -> xr.Dataset:
    """The collated dataset of a sweep directory (``collated.nc``), loaded into memory."""
    with xr.open_dataset(Path(directory) / "collated.nc", engine="h5netcdf") as ds:
        return ds.load()


def load_runs(directory: str | os.PathLike, realisation: int = 0) -> list[tuple[dict[str, Any], xr.Dataset]]:
    """``(coordinates, run)`` of realisation ``realisation`` at every point of a sweep directory.

    The coordinates are the axis values of the point (e.g. ``{"flux": "A", "G": 0.01}``); the
    run is the run file opened with :func:`gelphase.io.open_run`. Missing runs are skipped.
    """
    from .io import open_run

    directory = Path(directory)
    spec = ensembles.load_sweep_directory(directory)
    out = []
    for point in spec.points():
        path = directory / "runs" / point.id / f"r{realisation:03d}.nc"
        if path.exists():
            out.append((dict(point.coords), open_run(path)))
    return out


# =========================================================================== statistics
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


def strict_arrest(times: ArrayLikeF, counts: ArrayLikeF, decade_fraction: float = 1.0) -> NDArray:
    """Arrest time requiring the count to stay unchanged over the last ``decade_fraction`` decade.

    Like :func:`gelphase.analysis.arrest_time` with ``min_intervals`` = the number of output
    intervals in that last stretch, so a slowly coarsening run that happened not to lose a
    droplet over a single output interval is not counted as arrested.
    """
    from .analysis import arrest_time

    times = np.asarray(times, float)
    i0 = _time_index(times, times[-1] / 10 ** decade_fraction)
    return np.asarray(arrest_time(times, counts, min_intervals=max(1, times.size - 1 - i0)))


ArrayLikeF = Any


def onset_time(times: ArrayLikeF, free_energy: ArrayLikeF, fraction: float = 0.5,
               min_change: float = 1e-3) -> NDArray:
    """Onset of phase separation: first time |F(t) - F(0)| reaches ``fraction`` of its maximum.

    The droplet count cannot define the onset (the initial noise already crosses the
    threshold phi_mean many times); the free energy changes by a large amount only when
    the profile separates. Runs whose free energy changes by less than ``min_change`` per unit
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


# =========================================================================== claims
@dataclasses.dataclass
class Claim:
    """One claim of the paper and what gelphase finds.

    Attributes
    ----------
    key : str
        Short identifier.
    title : str
        The claim in a few words.
    paper : str
        What the paper says (and where).
    finding : str
        What gelphase finds, with the deciding numbers.
    verdict : str
        ``supported``, ``partly supported``, ``not supported``, ``inconclusive`` or
        ``not computed``.
    value : float
        The number that decides it (NaN if none).
    note : str
        Limits of the evidence at this scale.
    figure : str
        File stem of the figure that shows it (may be empty).
    """

    key: str
    title: str
    paper: str
    finding: str
    verdict: str
    value: float = math.nan
    note: str = ""
    figure: str = ""

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _missing(key: str, title: str, paper: str, why: str = "the data were not computed "
             "(select the figures that need them)") -> Claim:
    return Claim(key, title, paper, why, NOT_COMPUTED)


def _g(v: float) -> str:
    return f"{v:.3g}"


def check_local_coarsening(counts: xr.Dataset | None, flux: str = "A") -> Claim:
    """Local elasticity cannot stop coarsening: the droplet count still falls at t_end.

    Decides on the ensemble-mean droplet count over the last decade before t_end (relative
    drop), and on the fraction of runs arrested (unchanged count over that decade).
    """
    key, title = "local_coarsening", "Local elasticity cannot stop coarsening"
    paper = ("Section 4, figure 4B: with ell = 0 the droplets keep coarsening (towards a single "
             "domain); the count is still falling at the end of the simulations.")
    if counts is None:
        return _missing(key, title, paper)
    ds = _sel(counts, flux=flux)
    times = np.asarray(ds["time"], float)
    i1 = _time_index(times, times[-1] / 10)
    n = _complete(ds, "droplet_count")
    rows, drops, arrested_frac = [], [], []
    for G in np.asarray(ds["G"], float):
        d = n.sel(G=G)
        c0 = float(d.isel(time=i1).mean(skipna=True))
        c1 = float(d.isel(time=-1).mean(skipna=True))
        arr = strict_arrest(times, np.asarray(d.transpose("realisation", "time"), float))
        valid = np.isfinite(np.asarray(d.isel(time=-1), float))
        frac = float(np.isfinite(arr[valid]).mean()) if valid.any() else math.nan
        if not (np.isfinite(c0) and c0 > 0):
            continue
        drop = (c0 - c1) / c0
        drops.append(drop)
        arrested_frac.append(frac)
        rows.append(f"G = K = {_g(G)}: {c0:.1f} -> {c1:.1f} droplets from t = {times[i1]:.3g} "
                    f"to {times[-1]:.3g} ({100 * drop:.0f}% fewer), {100 * frac:.0f}% of runs "
                    "unchanged over that decade")
    if not drops:
        return Claim(key, title, paper, "no droplets formed", INCONCLUSIVE)
    falling = [d > 0.02 and f < 0.5 for d, f in zip(drops, arrested_frac)]
    verdict = SUPPORTED if all(falling) else (PARTLY if any(falling) else NOT_SUPPORTED)
    finding = ("The mean droplet count is " + ("still falling" if all(falling) else
               "not falling everywhere") + " over the last decade: " + "; ".join(rows) + ".")
    return Claim(key, title, paper, finding, verdict, value=float(min(drops)),
                 figure=f"fig4_local_coarsening_{flux}")


def check_local_stiffness(counts: xr.Dataset | None, flux: str = "A") -> Claim:
    """A stiffer local network gives fewer droplets and a later onset of phase separation.

    Decides on the mean droplet count at t_end (must fall with G = K) and on the mean onset time
    (:func:`onset_time`, must rise with G = K).
    """
    key, title = "local_stiffness", "A stiffer network gives fewer droplets and a later onset"
    paper = ("Section 4, figure 4B: fewer droplets for stiffer networks, the onset of phase "
             "separation slightly delayed, the coarsening rate insensitive to stiffness.")
    if counts is None:
        return _missing(key, title, paper)
    ds = _sel(counts, flux=flux)
    G = np.asarray(ds["G"], float)
    order = np.argsort(G)
    mean, se, _ = final_values(ds, "droplet_count")
    m = np.asarray(mean, float)[order]
    times = np.asarray(ds["time"], float)
    F = _complete(ds, "free_energy").transpose("G", "realisation", "time")
    onsets = onset_time(times, np.asarray(F, float))
    with np.errstate(invalid="ignore"):
        onset = np.array([np.nanmedian(np.where(np.isfinite(o), o, np.nan)) if np.isfinite(o).any()
                          else math.inf for o in onsets])[order]
    fewer = bool(np.all(np.diff(m) < 0))
    later = bool(np.all(np.diff(onset) >= 0) and onset[-1] > onset[0])
    verdict = SUPPORTED if fewer and later else (PARTLY if fewer or later else NOT_SUPPORTED)
    rows = [f"G = K = {_g(g)}: {mm:.1f} +- {float(s):.1f} droplets at t_end, onset t ~ {o:.3g}"
            for g, mm, s, o in zip(G[order], m, np.asarray(se, float)[order], onset)]
    finding = ("; ".join(rows) + ". Droplet count " + ("falls" if fewer else "does not fall")
               + " monotonically with stiffness; onset " + ("is later" if later else
               "is not later") + " for stiffer networks (onset: half of the total change of F).")
    ratio = m[-1] / m[0] if m[0] > 0 else math.nan
    return Claim(key, title, paper, finding, verdict, value=float(ratio),
                 figure=f"fig4_local_coarsening_{flux}")


def check_nonlocal_arrest(coarsening: xr.Dataset | None, flux: str = "A", chi: float = 3.0,
                          local: xr.Dataset | None = None) -> Claim:
    """Non-local elasticity (ell = 2) arrests coarsening.

    Decides on the fraction of runs whose droplet count did not change over the last decade, per
    G = K (the softest network excepted, which the paper itself finds still coarsening), and on
    the median arrest time.
    """
    key, title = "nonlocal_arrest", "Non-local elasticity arrests coarsening"
    paper = ("Section 5, figures 7, 8A: coarsening is arrested in a steady patterned state; a "
             "stiffer network arrests earlier; extremely soft networks do not reach a steady state "
             "within the simulated time.")
    if coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    times = np.asarray(ds["time"], float)
    n = _complete(ds, "droplet_count").transpose("G", "realisation", "time")
    G = np.asarray(ds["G"], float)
    arr = strict_arrest(times, np.asarray(n, float))
    valid = np.isfinite(np.asarray(n, float)[..., -1]) & (np.asarray(n, float)[..., -1] > 0)
    frac = np.array([np.isfinite(a[v]).mean() if v.any() else math.nan for a, v in zip(arr, valid)])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.array([np.nanmedian(a[v]) if np.isfinite(a[v]).any() else math.nan
                        for a, v in zip(arr, valid)])
    order = np.argsort(G)
    rows = [f"G = K = {_g(G[i])}: {100 * frac[i]:.0f}% arrested" + (
        f" (median arrest time {med[i]:.3g})" if np.isfinite(med[i]) else "") for i in order
        if np.isfinite(frac[i])]
    considered = [i for i in order[1:] if np.isfinite(frac[i])] or [i for i in order if np.isfinite(frac[i])]
    if not considered:
        return Claim(key, title, paper, "no droplets formed", INCONCLUSIVE)
    share = float(np.mean([frac[i] >= 0.8 for i in considered]))
    finite_med = [(G[i], med[i]) for i in order if np.isfinite(med[i])]
    earlier = (len(finite_med) >= 2 and finite_med[-1][1] <= finite_med[0][1])
    verdict = SUPPORTED if share >= 0.75 else (PARTLY if share > 0 else NOT_SUPPORTED)
    finding = (f"ell = 2, chi = {chi:g}: " + "; ".join(rows) + f". {100 * share:.0f}% of the "
               "moduli above the softest have >= 80% of runs arrested (count unchanged over the "
               "last decade). A stiffer network " + ("arrests earlier" if earlier else
               "does not arrest earlier") + ".")
    if local is not None:
        ld = _sel(local, flux=flux)
        lt = np.asarray(ld["time"], float)
        la = strict_arrest(lt, np.asarray(_complete(ld, "droplet_count").transpose(..., "time"), float))
        finding += (f" For comparison, ell = 0: {100 * np.isfinite(la).mean():.0f}% of runs "
                    "arrested by the same criterion.")
    # the deciding number: the median arrest time at the paper's G = K = 0.01 (nearest modulus)
    i_ref = int(np.argmin(np.abs(np.log(G / 0.01))))
    value = float(med[i_ref])
    return Claim(key, title, paper, finding, verdict, value=value,
                 figure=f"fig8_nonlocal_coarsening_{flux}")


def _lpatt_table(ds: xr.Dataset, flux: str = "A") -> tuple[NDArray, NDArray, NDArray]:
    """G, mean L_patt at t_end and its standard error (over realisations)."""
    mean, se, _ = final_values(ds, "pattern_length")
    mean, se = np.asarray(mean, float), np.asarray(se, float)
    keep = _unstable(ds, flux)
    return np.asarray(ds["G"], float), np.where(keep, mean, np.nan), np.where(keep, se, np.nan)


def _unstable(ds: xr.Dataset, flux: str, chi: float | None = None) -> NDArray:
    """Linearly unstable points along G (all True without the sweep's parameters)."""
    from .figures.paper import linearly_unstable

    if "parameters" not in json.loads(ds.attrs.get("sweep", "{}")):
        return np.ones(ds.sizes["G"], bool)
    return linearly_unstable(ds, flux, chi)


def check_lpatt_stiffness(coarsening: xr.Dataset | None, flux: str = "A", chi: float = 3.0) -> Claim:
    """L_patt falls with stiffness, more weakly than the equilibrium G**(-1/2).

    Decides on the exponent of a power-law fit of the mean L_patt at t_end against G = K.
    """
    key, title = "lpatt_stiffness", "L_patt falls with stiffness, more weakly than G^(-1/2)"
    paper = ("Section 5, figure 8B: L_patt decreases with G = K, more weakly than the square-root "
             "law of equilibrium theories (Qiang 2024, Mannattil 2024).")
    if coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    G, m, se = _lpatt_table(ds, flux)
    a, da = _fit_power(G, m)
    if not np.isfinite(a):
        return Claim(key, title, paper, "fewer than two moduli with droplets", INCONCLUSIVE)
    err = da if np.isfinite(da) else 0.0
    falls = a + 2 * err < 0
    weaker = a > -0.5
    verdict = SUPPORTED if falls and weaker else (PARTLY if falls else NOT_SUPPORTED)
    rows = ", ".join(f"{_g(g)}: {v:.1f}" for g, v in zip(G, m) if np.isfinite(v))
    finding = (f"chi = {chi:g}: mean L_patt at t_end (G = K: L_patt) {rows}. Fitted "
               f"L_patt ~ G^a with a = {a:.2f}" + (f" +- {da:.2f}" if np.isfinite(da) else "")
               + f": L_patt {'falls' if falls else 'does not fall significantly'} with stiffness, "
               + ("more weakly than" if weaker else "at least as steeply as")
               + " the equilibrium exponent -1/2.")
    return Claim(key, title, paper, finding, verdict, value=a,
                 figure=f"fig8_nonlocal_coarsening_{flux}")


def check_lpatt_chi(coarsening: xr.Dataset | None, flux: str = "A") -> Claim:
    """Smaller chi gives a larger L_patt (at fixed G = K).

    Decides on the share of moduli at which the mean L_patt at t_end falls with chi.
    """
    key, title = "lpatt_chi", "Smaller chi gives a larger L_patt"
    paper = "Section 5, figure 8B: the same behaviour for every chi, smaller chi giving larger L_patt."
    if coarsening is None or "chi" not in coarsening.dims:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux)
    mean, _, _ = final_values(ds, "pattern_length")
    mean = mean.transpose("G", "chi")
    chis = np.asarray(ds["chi"], float)
    order = np.argsort(chis)
    ok, tested, rows = 0, 0, []
    masks = {float(c): _unstable(ds.sel(chi=c), flux, float(c)) for c in chis}
    for i, G in enumerate(np.asarray(ds["G"], float)):
        v = np.array([float(mean.sel(G=G, chi=c)) if masks[float(c)][i] else np.nan
                      for c in chis[order]])
        fin = np.isfinite(v)
        if fin.sum() < 2:
            continue
        tested += 1
        good = bool(np.all(np.diff(v[fin]) < 0))
        ok += good
        rows.append(f"G = K = {_g(G)}: " + ", ".join(
            f"chi {c:g}: {x:.1f}" for c, x in zip(chis[order][fin], v[fin])))
    if not tested:
        return Claim(key, title, paper, "fewer than two chi with droplets at any G", INCONCLUSIVE)
    share = ok / tested
    verdict = SUPPORTED if share >= 0.75 else (PARTLY if share >= 0.5 else NOT_SUPPORTED)
    finding = (f"L_patt falls with chi at {ok} of {tested} moduli ({100 * share:.0f}%): "
               + "; ".join(rows) + ". Where no droplets form (chi below the patterned spinodal), "
               "the point is left out.")
    return Claim(key, title, paper, finding, verdict, value=share,
                 figure=f"fig8_nonlocal_coarsening_{flux}")


def check_kstar_patterned(flux: str = "A", ell: float = 2.0, phi_mean: float = 0.4,
                          G: Sequence[float] | None = None) -> Claim:
    """k* is finite on the patterned spinodal (and tends to 0 on the macroscopic one).

    Evaluates the most unstable wavenumber just inside the patterned spinodal of the model as
    simulated (linear stability of the given flux form).
    """
    from . import stability as st

    key, title = f"kstar_patterned_{flux}", f"k* is finite on the patterned spinodal (flux {flux})"
    paper = ("Section 5, figure 5B: k* remains finite at the boundary of the patterned region "
             "(and vanishes on the macroscopic spinodal).")
    G = np.geomspace(1e-3, 0.3, 12) if G is None else np.asarray(G, float)
    base = Parameters(phi_mean=phi_mean, chi=3.0, ell=ell, flux=flux)
    ks_patt, ks_macro, Gs = [], [], []
    for g in G:
        p = base.replace(G=float(g), K=float(g))
        if not bool(st.has_patterned_spinodal(p)):
            continue
        chi_p = float(st.chi_spinodal_patterned(p))
        chi_m = float(st.chi_spinodal_macroscopic(p.replace(ell=0.0)))
        ks_patt.append(float(st.most_unstable_wavenumber(p.replace(chi=chi_p + 1e-9))[0]))
        ks_macro.append(float(st.most_unstable_wavenumber(p.replace(ell=0.0, chi=chi_m + 1e-9))[0]))
        Gs.append(float(g))
    if not Gs:
        return Claim(key, title, paper, "no patterned spinodal in the range of G = K examined",
                     INCONCLUSIVE)
    kmin = min(ks_patt)
    verdict = SUPPORTED if kmin > 1e-2 and max(ks_macro) < 1e-2 else NOT_SUPPORTED
    finding = (f"ell = {ell:g}, phi_mean = {phi_mean:g}: on the patterned spinodal k* ranges from "
               f"{kmin:.3f} to {max(ks_patt):.3f} for G = K from {_g(Gs[0])} to {_g(Gs[-1])} "
               f"(finite; 2 pi/k* from {2 * math.pi / max(ks_patt):.1f} to {2 * math.pi / kmin:.1f}), "
               f"whereas on the macroscopic spinodal (ell = 0) k* < {max(ks_macro):.1e} "
               "(-> 0). Exact linear stability: no scale dependence.")
    return Claim(key, title, paper, finding, verdict, value=kmin, figure=f"fig5_nonlocal_lsa_{flux}")


def _compare(a: xr.Dataset, b: xr.Dataset, name: str, label_a: str, label_b: str,
             flux: str, chi: float = 3.0) -> tuple[list[str], list[bool], list[float]]:
    a, b = _sel(a, flux=flux, chi=chi), _sel(b, flux=flux, chi=chi)
    ma, sa, _ = final_values(a, name)
    mb, sb, _ = final_values(b, name)
    rows, ok, rel = [], [], []
    for G in np.asarray(b["G"], float):
        try:
            x, ex = float(ma.sel(G=G, method="nearest")), float(sa.sel(G=G, method="nearest"))
            if not np.isclose(float(ma.sel(G=G, method="nearest")["G"]), G):
                continue
        except KeyError:
            continue
        y, ey = float(mb.sel(G=G)), float(sb.sel(G=G))
        if not (np.isfinite(x) and np.isfinite(y)) or x == 0:
            continue
        r = (y - x) / x
        tol = max(2 * math.hypot(ex, ey), 0.05 * abs(x))
        rows.append(f"G = K = {_g(G)}: {x:.1f} +- {ex:.1f} ({label_a}) vs {y:.1f} +- {ey:.1f} "
                    f"({label_b}), {100 * r:+.0f}%")
        ok.append(abs(y - x) <= tol)
        rel.append(r)
    return rows, ok, rel


def check_domain_size(base: xr.Dataset | None, doubled: xr.Dataset | None, flux: str = "A",
                      chi: float = 3.0) -> Claim:
    """L_patt does not depend on the domain size (L against 2L).

    Consistent when the mean L_patt at t_end differs by less than twice the combined standard
    error (or 5%).
    """
    key, title = "domain_size", "L_patt does not depend on the domain size"
    paper = ("Section 5: 'the value of L_patt is robust to variations in the size of the "
             "simulation domain' (no numbers given).")
    if base is None or doubled is None:
        return _missing(key, title, paper)
    L1 = float(json.loads(base.attrs["sweep"])["grid"]["L"])
    L2 = float(json.loads(doubled.attrs["sweep"])["grid"]["L"])
    rows, ok, rel = _compare(_sel(base, chi=chi), doubled, "pattern_length", f"L = {L1:g}",
                             f"L = {L2:g}", flux)
    if not rows:
        return Claim(key, title, paper, "no common modulus with droplets", INCONCLUSIVE)
    verdict = SUPPORTED if all(ok) else (PARTLY if any(ok) else NOT_SUPPORTED)
    finding = ("Mean L_patt at t_end: " + "; ".join(rows) + ". "
               + ("Consistent within twice the standard error (or 5%)." if all(ok) else
                  "Not consistent within twice the standard error (or 5%) everywhere."))
    return Claim(key, title, paper, finding, verdict, value=float(max(np.abs(rel))))


def check_resolution(base: xr.Dataset | None, fine: xr.Dataset | None, flux: str = "A",
                     chi: float = 3.0) -> Claim:
    """Does the paper's grid (dx = 0.5) resolve the statistics it reports? (dx = 0.5 vs 0.25)

    Not a claim of the paper. Consistent when the droplet count and L_patt at t_end differ by
    less than twice the combined standard error (or 5%).
    """
    key, title = "resolution", "The paper's grid dx = 0.5 resolves its statistics"
    paper = "Not stated in the paper (it uses dx = 0.5 throughout without a convergence study)."
    if base is None or fine is None:
        return _missing(key, title, paper)
    dx1 = float(json.loads(base.attrs["sweep"])["grid"]["dx"])
    dx2 = float(json.loads(fine.attrs["sweep"])["grid"]["dx"])
    rows, ok, rel = [], [], []
    for name, label in (("droplet_count", "droplet count"), ("pattern_length", "L_patt")):
        r, o, e = _compare(_sel(base, chi=chi), fine, name, f"dx = {dx1:g}", f"dx = {dx2:g}", flux)
        rows += [f"{label}, {row}" for row in r]
        ok += o
        rel += e
    if not rows:
        return Claim(key, title, paper, "no common modulus with droplets", INCONCLUSIVE)
    verdict = SUPPORTED if all(ok) else (PARTLY if any(ok) else NOT_SUPPORTED)
    finding = ("At t_end: " + "; ".join(rows) + ". "
               + ("Differences within twice the standard error (or 5%): the grid resolves these "
                  "statistics." if all(ok) else "Some differences exceed twice the standard error "
                  "(and 5%): the statistics depend on the grid."))
    return Claim(key, title, paper, finding, verdict, value=float(max(np.abs(rel))))


def check_flux_forms(kymographs: Sequence[tuple[Mapping[str, Any], xr.Dataset]] | None,
                     G: float = 0.035) -> Claim:
    """The stiff local network of figure 4A (G = K = 0.035) phase separates — under which flux form?

    Decides on linear stability (largest growth rate) and on the simulated amplitude of phi
    (max - min) at t_end, for flux forms A and B.
    """
    from . import stability as st

    key, title = "flux_forms", f"The stiff network (G = K = {G:g}, ell = 0) phase separates"
    paper = ("Figure 4A (bottom): the stiff network phase separates. The paper's dispersion "
             "relation is that of flux form B; the flux it writes (eq. jDef) is form A.")
    rows, amp = [], {}
    for flux in ("A", "B"):
        p = Parameters(phi_mean=0.4, chi=2.5, G=G, K=G, ell=0.0, flux=flux)
        s = float(st.most_unstable_wavenumber(p)[1])
        text = f"form {flux}: s_max = {s:.2e} ({'unstable' if s > 0 else 'linearly stable'})"
        for coords, run in kymographs or ():
            if coords.get("flux") == flux and np.isclose(float(coords.get("G", -1)), G):
                phi = np.asarray(run["phi"].isel(time=-1), float)
                amp[flux] = float(np.nanmax(phi) - np.nanmin(phi))
                text += (f", simulated amplitude max phi - min phi = {amp[flux]:.3g} at "
                         f"t = {float(run['time'][-1]):.3g}, {int(run['droplet_count'][-1])} droplets")
        rows.append(text)
    if set(amp) != {"A", "B"}:
        verdict, value = INCONCLUSIVE, math.nan
        rows.append("(simulations not available)")
    else:
        sep = {f: a > 0.1 for f, a in amp.items()}
        verdict = SUPPORTED if sep["A"] else (PARTLY if sep["B"] else NOT_SUPPORTED)
        value = amp["A"]
    finding = ("; ".join(rows) + ". The flux forms disagree: the stiff case separates only where "
               "the model is linearly unstable. Figure 4 shows both forms.")
    if verdict == PARTLY:
        finding += (" The claim holds for form B (the paper's dispersion relation), not for form A "
                    "(the flux the paper writes).")
    return Claim(key, title, paper, finding, verdict, value=value, figure="fig4_local_coarsening_A")


def check_pattern_selection(pattern: xr.Dataset | None, coarsening: xr.Dataset | None,
                            flux: str = "A", chi: float = 3.0) -> Claim:
    """Are the arrested runs trapped in non-equilibrium patterned states?

    Compares the simulated mean L_patt at t_end with the equilibrium period lambda_eq and the
    band of linearly stable periods at each G = K computed by both.
    """
    key, title = "pattern_selection", "Runs are trapped in non-equilibrium patterned states"
    paper = ("Section 5: L_patt depends on G more weakly than equilibrium theory; the paper "
             "hypothesises that the simulations are trapped in non-equilibrium patterned states "
             "(finite size, periodic boundaries).")
    if pattern is None or coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    G, m, se = _lpatt_table(ds, flux)
    rows, inside, below = [], [], []
    for g, lp in zip(G, m):
        match = np.isclose(np.asarray(pattern["G"], float), g, rtol=1e-6)
        if not match.any() or not np.isfinite(lp):
            continue
        row = pattern.isel(G=int(np.argmax(match)))
        eq = float(row["period_eq"])
        lo, hi = float(row["band_lower"]), float(row["band_upper"])
        hi_open = bool(row["band_upper_open"])
        in_band = np.isfinite(lo) and lp >= lo and (lp <= hi or hi_open or not np.isfinite(hi))
        inside.append(bool(in_band))
        below.append(bool(lp < 0.8 * eq) if np.isfinite(eq) or math.isinf(eq) else False)
        rows.append(f"G = K = {_g(g)}: L_patt = {lp:.1f}, lambda_eq = "
                    + (f"{eq:.1f}" if np.isfinite(eq) else "none (inf)")
                    + f", stable band [{lo:.1f}, {hi:.1f}{'+' if hi_open else ''}], "
                    f"2 pi/k* = {float(row['fastest_wavelength']):.1f}")
    if not rows:
        return Claim(key, title, paper, "no common modulus of simulations and pattern data",
                     INCONCLUSIVE)
    n_in, n_below = sum(inside), sum(below)
    a_eq = float(pattern.attrs.get("period_eq_exponent", math.nan))
    a_sim, _ = _fit_power(G, m)
    if n_in >= 0.75 * len(rows) and n_below >= 0.75 * len(rows):
        verdict = SUPPORTED
        plain = ("The simulations arrest at periods that are linearly stable but shorter than the "
                 "equilibrium period: they are trapped in metastable (non-equilibrium) patterns, "
                 "as the paper hypothesises. Which period is reached is set by the early dynamics "
                 "(close to the spinodal length 2 pi/k*) and the stable band, not by lambda_eq.")
    elif n_below < 0.25 * len(rows):
        verdict = NOT_SUPPORTED
        plain = ("The simulated L_patt is close to (or above) lambda_eq: the runs reach "
                 "near-equilibrium patterns, so trapping is not needed to explain them.")
    else:
        verdict = INCONCLUSIVE
        plain = "The simulated periods are partly inside, partly outside the stable band."
    finding = ("; ".join(rows) + f". L_patt lies in the stable band at {n_in} of {len(rows)} "
               f"moduli and below 0.8 lambda_eq at {n_below}. Exponents: lambda_eq ~ G^{a_eq:.2f}, "
               f"simulated L_patt ~ G^{a_sim:.2f}. " + plain)
    return Claim(key, title, paper, finding, verdict, value=n_in / len(rows),
                 figure=f"fig9_pattern_selection_{flux}")


_SCALE_NOTES: dict[str, dict[str, str]] = {
    "demo": {
        "local_coarsening": "t_end = 1e6 on L = 1000 (paper: 1e8 on 1e4): only the early coarsening is seen.",
        "local_stiffness": "3 realisations: the ordering of the counts is indicative only.",
        "nonlocal_arrest": "t_end = 1e6: soft networks have not had time to arrest.",
        "lpatt_stiffness": "few moduli, 3 realisations, L = 500: the exponent is indicative only.",
        "lpatt_chi": "3 realisations per point: indicative only.",
        "domain_size": "3 realisations at L = 500 and 1000: only large differences would show.",
        "resolution": "3 realisations: only large differences would show.",
        "flux_forms": "one run per form; linear stability decides independently of scale.",
        "pattern_selection": "pattern data on a coarse grid (dx = 1) at few moduli: indicative only.",
    },
    "medium": {
        "local_coarsening": "t_end = 1e7 on L = 2000 (paper: 1e8 on 1e4).",
        "nonlocal_arrest": "t_end = 1e7: the softest networks may still coarsen.",
        "lpatt_stiffness": "8 realisations per point on L = 2000.",
        "domain_size": "8 realisations per point: differences below ~10% are not resolved.",
        "resolution": "8 realisations per point: differences below ~10% are not resolved.",
    },
}


def evaluate_claims(data: Mapping[str, Any], flux: Sequence[str] = ("A",),
                    scale: str = "") -> list[Claim]:
    """Every claim check on the data of a reproduction.

    Parameters
    ----------
    data : mapping
        Collated sweeps by sweep name (``fig4_counts``, ``fig8_coarsening``, ...), plus
        ``"fig4_kymographs_runs"`` (from :func:`load_runs`) and ``"pattern_<flux>"``
        (pattern-selection datasets); missing entries give claims marked ``not computed``.
    flux : sequence of str
        Flux forms to evaluate (each claim once per form, the forms' comparison once).
    scale : str
        Scale name, for the notes on the limits of the evidence.
    """
    get = data.get
    claims: list[Claim] = []
    for f in flux:
        suffix = "" if len(flux) == 1 else f" (flux {f})"
        batch = [
            check_local_coarsening(get("fig4_counts"), f),
            check_local_stiffness(get("fig4_counts"), f),
            check_nonlocal_arrest(get("fig8_coarsening"), f, local=get("fig4_counts")),
            check_lpatt_stiffness(get("fig8_coarsening"), f),
            check_lpatt_chi(get("fig8_coarsening"), f),
            check_kstar_patterned(f),
            check_domain_size(get("fig8_coarsening"), get("check_domain_size"), f),
            check_resolution(get("fig8_coarsening"), get("check_resolution"), f),
            check_pattern_selection(get(f"pattern_{f}"), get("fig8_coarsening"), f),
        ]
        for c in batch:
            if not c.key.startswith("kstar"):
                c.title += suffix
        claims += batch
    claims.insert(2, check_flux_forms(get("fig4_kymographs_runs")))
    notes = _SCALE_NOTES.get(scale, {})
    for c in claims:
        base_key = c.key.split("_A")[0].split("_B")[0] if c.key.startswith("kstar") else c.key
        c.note = c.note or notes.get(base_key, "")
    return claims


# =========================================================================== report
def _verdict_mark(verdict: str) -> str:
    return {SUPPORTED: "yes", PARTLY: "partly", NOT_SUPPORTED: "NO", INCONCLUSIVE: "?",
            NOT_COMPUTED: "-"}.get(verdict, verdict)


def write_report(directory: str | os.PathLike, claims: Sequence[Claim], *, scale: Scale | None = None,
                 figures: Sequence[str] = (), flux: Sequence[str] = ("A",),
                 extra: str = "") -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` (figures inline as relative images) to ``directory``.

    Parameters
    ----------
    directory : path
    claims : sequence of Claim
    scale : Scale, optional
        The scale the data come from (its sizes and limits are stated).
    figures : sequence of str
        File stems of the figures written (PNG files in ``directory``).
    flux : sequence of str
        Flux forms simulated.
    extra : str
        Further markdown appended (e.g. run statistics).

    Returns
    -------
    (Path, Path)
        The markdown and HTML files.
    """
    directory = Path(directory)
    md: list[str] = ["# gelphase: reproduction of Paulin, Qiang & Zwicker (2025)", ""]
    if scale is not None:
        md += [f"**Scale:** `{scale.name}` — {scale.describe()}.", "",
               f"**Limits of this scale:** {scale.limits}.", ""]
    md += [f"**Flux forms simulated:** {', '.join(flux)}. Form A is the flux the paper writes "
           "(eq. jDef, a gradient flow of the free energy); form B is the one whose linearisation "
           "is the paper's printed dispersion relation. They differ by a factor 1/phi_mean (2.5 "
           "at phi_mean = 0.4) in the effective stiffness.", "",
           "## Summary", "", "| # | claim | verdict | deciding number |", "|---|---|---|---|"]
    for i, c in enumerate(claims, 1):
        val = f"{c.value:.3g}" if np.isfinite(c.value) else "-"
        md.append(f"| {i} | {c.title} | **{c.verdict}** | {val} |")
    md += ["", "## Claims", ""]
    for i, c in enumerate(claims, 1):
        md += [f"### {i}. {c.title} — {c.verdict}", "", f"*Paper:* {c.paper}", "",
               f"*gelphase:* {c.finding}", ""]
        if c.note:
            md += [f"*Limits at this scale:* {c.note}", ""]
        if c.figure and (directory / f"{c.figure}.png").exists():
            md += [f"See `{c.figure}.png`.", ""]
    if figures:
        md += ["## Figures", ""]
        for stem in figures:
            md += [f"![{stem}]({stem}.png)", ""]
    if extra:
        md += [extra, ""]
    md_path = directory / "report.md"
    md_path.write_text("\n".join(md))

    def esc(s: str) -> str:
        return html.escape(s)

    css = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
           "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em}"
           ".supported{color:#1a7f37}.not{color:#b42318}.partly{color:#b35c00}img{max-width:100%}")
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>gelphase reproduction</title>",
         f"<style>{css}</style></head><body>",
         "<h1>gelphase: reproduction of Paulin, Qiang &amp; Zwicker (2025)</h1>"]
    if scale is not None:
        h += [f"<p><b>Scale:</b> <code>{esc(scale.name)}</code> — {esc(scale.describe())}.</p>",
              f"<p><b>Limits of this scale:</b> {esc(scale.limits)}.</p>"]
    h += [f"<p><b>Flux forms simulated:</b> {esc(', '.join(flux))}.</p>",
          "<h2>Summary</h2><table><tr><th>#</th><th>claim</th><th>verdict</th><th>number</th></tr>"]

    def cls(v: str) -> str:
        return {SUPPORTED: "supported", NOT_SUPPORTED: "not", PARTLY: "partly"}.get(v, "")

    for i, c in enumerate(claims, 1):
        val = f"{c.value:.3g}" if np.isfinite(c.value) else "-"
        h.append(f"<tr><td>{i}</td><td>{esc(c.title)}</td><td class='{cls(c.verdict)}'>"
                 f"<b>{esc(c.verdict)}</b></td><td>{val}</td></tr>")
    h.append("</table><h2>Claims</h2>")
    for i, c in enumerate(claims, 1):
        h += [f"<h3>{i}. {esc(c.title)} — <span class='{cls(c.verdict)}'>{esc(c.verdict)}</span></h3>",
              f"<p><i>Paper:</i> {esc(c.paper)}</p>", f"<p><i>gelphase:</i> {esc(c.finding)}</p>"]
        if c.note:
            h.append(f"<p><i>Limits at this scale:</i> {esc(c.note)}</p>")
        if c.figure and (directory / f"{c.figure}.png").exists():
            h.append(f"<p><img src='{esc(c.figure)}.png' alt='{esc(c.figure)}'></p>")
    if figures:
        h.append("<h2>Figures</h2>")
        for stem in figures:
            h.append(f"<figure><img src='{esc(stem)}.png' alt='{esc(stem)}'>"
                     f"<figcaption>{esc(stem)}</figcaption></figure>")
    if extra:
        h.append(f"<pre>{esc(extra)}</pre>")
    h.append("</body></html>")
    html_path = directory / "report.html"
    html_path.write_text("\n".join(h))
    return md_path, html_path


# =========================================================================== driver
def _pattern_data(scale: Scale, flux: str, path: Path, log: Callable[[str], None]) -> xr.Dataset:
    """Pattern-selection data (cached in ``path``; recomputed only if the settings differ)."""
    from .figures.patterns import PAPER_BASE, pattern_selection_data

    settings = json.dumps({"G": list(scale.pattern_G), "dx": scale.pattern_dx, "n": scale.pattern_n,
                           "flux": flux}, sort_keys=True)
    if path.exists():
        with xr.open_dataset(path, engine="h5netcdf") as cached:
            if cached.attrs.get("reproduce_settings") == settings:
                return cached.load()
    log(f"pattern selection (flux {flux}): {len(scale.pattern_G)} moduli at dx = {scale.pattern_dx:g}")
    data = pattern_selection_data(
        PAPER_BASE.replace(flux=flux), G=list(scale.pattern_G), dx=scale.pattern_dx,
        n=scale.pattern_n,
        progress=lambda g, row: log(f"  G = K = {g:g}: lambda_eq = {row['period_eq']:.3g}, "
                                    f"band [{row['band_lower']:.3g}, {row['band_upper']:.3g}]"))
    data.attrs["reproduce_settings"] = settings
    tmp = path.with_name(path.name + ".tmp")
    attrs = {k: (np.asarray(v) if isinstance(v, (list, tuple)) else v) for k, v in data.attrs.items()}
    data.attrs = attrs
    data.to_netcdf(tmp, engine="h5netcdf")
    os.replace(tmp, path)
    return data


def _save(fig, directory: Path, stem: str, log: Callable[[str], None]) -> str:
    for ext in ("png", "pdf"):
        fig.savefig(directory / f"{stem}.{ext}", dpi=200)
    log(f"wrote {directory / stem}.png, .pdf")
    return stem


def reproduce(directory: str | os.PathLike, scale: Scale | str = "demo", *,
              figures: Sequence[int] = ALL_FIGURES, flux: Sequence[str] = ("A",),
              workers: int | None = None, scheduler: str | None = None, serial: bool = False,
              progress: bool | None = None, estimate_only: bool = False,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run what the figures need (cached), write the figures and the report.

    Parameters
    ----------
    directory : path
        Output directory: figures ``figN_*.png/.pdf``, ``report.md``, ``report.html``, and the
        sweeps under ``data/<scale>/``.
    scale : Scale or {"demo", "medium", "paper"}
    figures : sequence of int
        Figure numbers (2-9).
    flux : sequence of {"A", "B"}
        Flux forms (figures are written for each).
    workers, scheduler, serial, progress
        Execution: local Dask workers, a Dask scheduler address, no Dask at all, progress bars.
    estimate_only : bool
        Print the cost estimate and stop.
    log : callable
        Where messages go.

    Returns
    -------
    dict
        ``figures`` (stems written), ``claims``, ``report`` (paths), ``estimate``, ``seconds``.
    """
    import matplotlib

    matplotlib.use("Agg")
    from .figures import paper as pf
    from .figures import stability as sf

    start = _time.perf_counter()
    if isinstance(scale, str):
        if scale not in SCALES:
            raise ParameterError(f"scale = {scale!r}: choose one of {', '.join(SCALES)}")
        scale = SCALES[scale]
    figures = sorted({int(f) for f in figures})
    bad = [f for f in figures if f not in ALL_FIGURES]
    if bad:
        raise ParameterError(f"figures {bad}: choose among {', '.join(map(str, ALL_FIGURES))}")
    flux = [f for f in ("A", "B") if f in set(flux)]
    if not flux:
        raise ParameterError("flux: choose A, B or both")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    data_dir = out / "data" / scale.name
    all_specs = sweep_specs(scale, flux)
    specs = {name: all_specs[name] for name in sweeps_for(figures)}
    n_workers = workers or (1 if serial else ensembles._available_cores())
    est = estimate_cost(specs, data_dir)
    log(scale.describe())
    log(format_estimate(est, n_workers))
    if estimate_only:
        return {"figures": [], "claims": [], "report": None, "estimate": est, "seconds": 0.0}
    collated = run_sweeps(specs, data_dir, workers=workers, scheduler=scheduler, serial=serial,
                          progress=progress, log=log)
    data: dict[str, Any] = dict(collated)
    written: list[str] = []

    # linear-stability figures
    for number, stem, func in ((2, "fig2_dispersion", sf.figure2_dispersion),
                               (3, "fig3_local_lsa", sf.figure3_local_lsa),
                               (5, "fig5_nonlocal_lsa", sf.figure5_nonlocal_lsa)):
        if number in figures:
            for f in ("A", "B"):
                written.append(_save(func(flux=f), out, f"{stem}_{f}", log))
    if 4 in figures:
        runs = load_runs(data_dir / "fig4_kymographs")
        data["fig4_kymographs_runs"] = runs
        for f in flux:
            fig = pf.figure4(runs, collated["fig4_counts"], flux=f,
                             window=(0.0, min(scale.window_local, scale.L_local)))
            written.append(_save(fig, out, f"fig4_local_coarsening_{f}", log))
    if 6 in figures:
        for f in flux:
            fig = pf.figure6(collated["fig6_profiles"], flux=f,
                             window=(0.0, min(scale.window_nonlocal, scale.L_nonlocal)))
            written.append(_save(fig, out, f"fig6_nonlocal_stress_{f}", log))
    if 7 in figures:
        runs7 = load_runs(data_dir / "fig7_kymographs")
        for f in flux:
            fig = pf.figure7(runs7, flux=f, window=(0.0, min(scale.window_nonlocal, scale.L_nonlocal)))
            written.append(_save(fig, out, f"fig7_nonlocal_dynamics_{f}", log))
    if 8 in figures:
        for f in flux:
            written.append(_save(pf.figure8(collated["fig8_coarsening"], flux=f), out,
                                 f"fig8_nonlocal_coarsening_{f}", log))
    if 9 in figures:
        from .figures.patterns import pattern_selection_figure

        for f in flux:
            pdata = _pattern_data(scale, f, out / f"fig9_pattern_selection_{f}.nc", log)
            data[f"pattern_{f}"] = pdata
            fig = pattern_selection_figure(pdata, sweeps=pf.lpatt_table(collated["fig8_coarsening"], flux=f))
            written.append(_save(fig, out, f"fig9_pattern_selection_{f}", log))

    claims = evaluate_claims(data, flux=flux, scale=scale.name)
    stats = _run_statistics(collated)
    md, htm = write_report(out, claims, scale=scale, figures=written, flux=flux, extra=stats)
    seconds = _time.perf_counter() - start
    log(f"report: {md} and {htm}")
    log(f"figures: {out}/ ({len(written)} figures, {seconds:.0f} s)")
    return {"figures": written, "claims": claims, "report": (md, htm), "estimate": est,
            "seconds": seconds}


def _run_statistics(collated: Mapping[str, xr.Dataset]) -> str:
    lines = ["## Runs", "", "| sweep | runs complete | failed | integration time (s, sum) |",
             "|---|---|---|---|"]
    for name, ds in collated.items():
        wall = float(np.nansum(np.asarray(ds["wall_time"], float)))
        lines.append(f"| {name} | {ds.attrs.get('runs_complete', '?')} | "
                     f"{ds.attrs.get('runs_failed', '?')} | {wall:.0f} |")
    return "\n".join(lines)
