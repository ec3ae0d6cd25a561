"""The cost model: estimated core time and disk space of the runs still to do.

One run's wall time is scaled from the benchmark problems of ``benchmarks/RESULTS.md``
(:func:`run_cost`); :func:`estimate_cost` sums it over the runs of a set of sweeps that are not
done yet in a directory, :func:`format_estimate` tabulates it.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .. import ensembles
from ..twod.schemes import DEFAULT_SCHEME

__all__ = ["B1_SECONDS", "P1_SECONDS", "T_EXPONENT", "G_EXPONENT", "TWOD_SECONDS",
           "TWOD_G_EXPONENT", "TWOD_SEPARATION", "TWOD_QUIET_FRACTION",
           "TWOD_LOCAL_SECONDS", "TWOD_LOCAL_G_EXPONENT", "TWOD_LOCAL_ELL0_FRACTION",
           "TWOD_LOCAL_POINTS_EXPONENT", "TWOD_LOCAL_QUIET_FRACTION", "TWOD_LOCAL_SUPERLU_FACTOR", "run_cost", "run_cost_2d", "CostEstimate", "estimate_cost",
           "format_estimate"]


#: measured cost of reference problem B1 (L = 1000, dx = 0.5, ell = 2, t = 1e5), seconds
B1_SECONDS = 2.0


#: measured cost of one ell = 2 run at the paper's size (L = 2e4, dx = 0.5, t_end = 1e8) at
#: G = K = 0.01, seconds (benchmarks/RESULTS.md, "Paper-size slice of figure 8")
P1_SECONDS = 195.0


#: exponent of the growth of the cost with t_end: B1 (t = 1e5) scaled to P1 (t = 1e8),
#: ``B1_SECONDS * 20 * 1000**T_EXPONENT = P1_SECONDS``
T_EXPONENT = 0.23


#: exponent of the stiffness dependence of non-local runs, cost ~ (G / 0.01)**-G_EXPONENT: soft
#: networks coarsen for longer (fit of the paper-size runs of the eight moduli 1e-4 .. 0.3)
G_EXPONENT = 0.32


def run_cost(params: Mapping[str, Any], L: float, dx: float, t_end: float) -> float:
    """Estimated wall time (s, one core) of one run, scaled from the benchmark problems.

    ``B1_SECONDS * (L / 1000) * (0.5 / dx)**1.5 * (t_end / 1e5)**T_EXPONENT``, times, for
    non-local elasticity (ell > 0), ``(G / 0.01)**-G_EXPONENT`` (G taken at least 1e-4: soft
    networks coarsen for longer, 4.4x the cost of G = 0.01 at G = 1e-4, 0.34x at G = 0.3), and for
    local elasticity (ell = 0) 0.6 (fewer fields) and 2 if G < 1e-3. For P1-like runs (L = 2e4,
    t = 1e8, G = 0.01) this is ``P1_SECONDS``; costs measured on the shared two-core machine
    under load are up to 2x higher.
    """
    cost = B1_SECONDS * (L / 1000.0) * (0.5 / dx) ** 1.5 * (max(t_end, 1e3) / 1e5) ** T_EXPONENT
    G = float(params.get("G", 0.0))
    if float(params.get("ell", 0.0)) == 0.0:
        cost *= 0.6
        if G < 1e-3:
            cost *= 2.0
    else:
        cost *= (max(G, 1e-4) / 0.01) ** -G_EXPONENT
    return cost


#: measured cost of the 2D benchmark case (32 x 32, dx = 0.5, phi_mean 0.4, chi 3,
#: G = K = 0.05, ell 2, noise to t = 300), seconds (benchmarks/RESULTS.md, "2D solver", part 5)
TWOD_SECONDS = 47.0


#: exponent of the stiffness dependence of 2D runs, cost ~ (G / 0.05)**-TWOD_G_EXPONENT: soft
#: networks separate into sharper domains, whose Newton systems need more GMRES iterations (a
#: fit of 32 x 32 runs to t = 300 at G = 1e-3, 0.01, 0.05, 0.1; docs/reproduction.md, figure 11)
TWOD_G_EXPONENT = 0.4

#: a 2D run whose fastest mode grows by less than exp(TWOD_SEPARATION) by t_end (from noise
#: 1e-3) stays near the homogeneous state and costs only this fraction of a separating run
TWOD_SEPARATION = 7.0
TWOD_QUIET_FRACTION = 0.02

#: measured cost of a separating run of the local scheme with PARDISO (32 x 32, dx = 0.5, chi 3,
#: ell 2, noise to t = 1e5, at G = K = 0.05), seconds: a fit ``C (G / 0.05)**-a`` of the 43
#: separated ell = 2 runs of the morphology map to rest (C = 80 s, a = 0.16; docs/twod.md, "The
#: morphology map to rest"); ell = 0 runs cost TWOD_LOCAL_ELL0_FRACTION of it (C = 30 s)
TWOD_LOCAL_SECONDS = 80.0
TWOD_LOCAL_G_EXPONENT = 0.16
TWOD_LOCAL_ELL0_FRACTION = 0.4
#: its cost grows about as log(t_end / 10) (the steps of those runs: half by t = 1e3, 88 % by
#: 1e4), and as points**TWOD_LOCAL_POINTS_EXPONENT (the benchmark case to t = 2000 took 49 s
#: on 32 x 32 and 287 s on 64 x 64: exponent 1.28; benchmarks/bench_local_scheme_run.py)
TWOD_LOCAL_POINTS_EXPONENT = 1.3
#: a local-scheme run that does not separate costs this fraction (the initial solve and about 50
#: steps: 3-8 s of the map's runs)
TWOD_LOCAL_QUIET_FRACTION = 0.08
#: the local scheme's runs with SuperLU instead of PARDISO: its factorisations of 32 x 32 are
#: 4.4 times slower (benchmarks/RESULTS.md, "Local P1 scheme"), taken for the whole run (an
#: upper bound: the factorisations are not all of a run)
TWOD_LOCAL_SUPERLU_FACTOR = 4.4


def run_cost_2d(params: Mapping[str, Any], L: tuple[float, float], dx: float | tuple[float, float],
                t_end: float, scheme: str = "spectral", linear_solver: str | None = None) -> float:
    """Estimated wall time (s, one core) of one 2D run, scaled from measured runs.

    Spectral scheme: ``TWOD_SECONDS * (points / 1024) * (t_end / 300) * (G /
    0.05)**-TWOD_G_EXPONENT`` (G taken at least 1e-4): linear in the grid points (transforms of
    these sizes) and, once the mixture has separated, in time (the step size stays about
    constant). Local scheme: ``TWOD_LOCAL_SECONDS * (points / 1024)**TWOD_LOCAL_POINTS_EXPONENT
    * log(t_end / 10) / log(1e4) * (G / 0.05)**-TWOD_LOCAL_G_EXPONENT``, times
    ``TWOD_LOCAL_ELL0_FRACTION`` at ell = 0 and ``TWOD_LOCAL_SUPERLU_FACTOR`` with SuperLU
    (``linear_solver`` None: the local scheme's default, :mod:`gelphase.twod.schemes`). Either
    times its quiet fraction if the homogeneous state does not separate by ``t_end`` (largest 2D
    growth rate ``s_max`` with ``s_max t_end < TWOD_SEPARATION``: stable, or too slow to leave
    the noise; :func:`gelphase.twod.stability.most_unstable_wavenumber`). A crude model from a
    few measurements (``docs/reproduction.md``, figure 11).
    """
    from ..twod import stability as st2
    from ..twod.schemes import get_scheme

    d1, d2 = (dx, dx) if np.ndim(dx) == 0 else dx
    points = (float(L[0]) / float(d1)) * (float(L[1]) / float(d2))
    G = max(float(params.get("G", 0.05)), 1e-4)
    if scheme == "local":
        cost = (TWOD_LOCAL_SECONDS * (points / 1024.0) ** TWOD_LOCAL_POINTS_EXPONENT
                * math.log(max(float(t_end), 30.0) / 10.0) / math.log(1e4)
                * (G / 0.05) ** -TWOD_LOCAL_G_EXPONENT)
        if float(params.get("ell", 2.0)) == 0.0:
            cost *= TWOD_LOCAL_ELL0_FRACTION
        if (linear_solver or get_scheme("local").settings["linear_solver"]) != "pardiso":
            cost *= TWOD_LOCAL_SUPERLU_FACTOR
        quiet = TWOD_LOCAL_QUIET_FRACTION
    else:
        cost = TWOD_SECONDS * points / 1024.0 * max(float(t_end), 30.0) / 300.0 * (G / 0.05) ** -TWOD_G_EXPONENT
        quiet = TWOD_QUIET_FRACTION
    if "phi_mean" in params and "chi" in params:
        keep = {k: v for k, v in params.items() if k not in ("flux",)}
        keep.setdefault("stress", "variational")
        _, s_max = st2.most_unstable_wavenumber(keep, base=str(params.get("base", "isotropic")),
                                               direction=1)
        if not float(np.max(s_max)) * float(t_end) >= TWOD_SEPARATION:
            cost *= quiet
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
        twod = spec.dims == 2
        if twod:
            d1, d2 = (spec.grid.dx, spec.grid.dx) if np.ndim(spec.grid.dx) == 0 else spec.grid.dx
            N = 4 * (spec.grid.L[0] / d1) * (spec.grid.L[1] / d2)  # J, u1, u2, p per point
        else:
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
            if twod:
                seconds[name] += run_cost_2d(task.parameters, spec.grid.L, spec.grid.dx,
                                             spec.time.t_end or 300.0, spec.grid.scheme or DEFAULT_SCHEME,
                                             spec.grid.linear_solver)
            else:
                seconds[name] += run_cost(task.parameters, spec.grid.L, spec.grid.dx,
                                          spec.time.t_end or 1e5)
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
                 f"(estimated from benchmarks/RESULTS.md: B1 ~{B1_SECONDS:g} s, paper-size run at "
                 f"G = K = 0.01 ~{P1_SECONDS:g} s)")
    return "\n".join(lines)
