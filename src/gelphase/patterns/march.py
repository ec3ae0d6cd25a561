"""Period scans by natural continuation: :func:`scan_periods`.

One-droplet patterns at given periods, each solved from its neighbour's state (resampled onto a
grid with ``dx`` near its target), with bisection of the steps that fail; also the default start
period (1.5 times the fastest-growing wavelength) used by every period search.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from .. import stability as st
from ..parameters import ParameterError, Parameters
from .model import _DEFAULT_TOL, PatternError
from .newton import steady_state
from .state import PatternState

__all__ = ["scan_periods"]


def _default_start_period(params: Parameters) -> float:
    """A period at which a one-droplet pattern is expected: 1.5 times the fastest wavelength."""
    k_star, _ = st.most_unstable_wavenumber(params)
    k_star = float(k_star)
    if not (k_star > 0 and math.isfinite(k_star)):
        k_star = math.sqrt(max(float(st.dispersion_coefficients(params).Df), 0.05) / 2.0)
    return 1.5 * 2.0 * math.pi / k_star


def _solve_near(
    params: Parameters, period: float, dx: float, previous: PatternState | None, tol: float,
    droplets: int | None = 1,
) -> PatternState:
    """Steady state at ``period`` with N = round(period/dx), from ``previous`` if given."""
    n = max(int(round(period / dx)), 16)
    if previous is not None:
        return steady_state(params, period, n_points=n, initial=previous, tol=tol,
                            droplets=droplets)
    return steady_state(params, period, n_points=n, tol=tol, droplets=droplets)


def scan_periods(
    params: Parameters,
    periods: ArrayLike,
    *,
    dx: float = 0.5,
    start: PatternState | float | None = None,
    tol: float = _DEFAULT_TOL,
    max_refinements: int = 5,
) -> list[PatternState | None]:
    """One-droplet patterns at the given periods, each on a grid with ``dx ~ dx``.

    Natural continuation: starting from ``start`` (a state, a period, or by default the
    requested period nearest 1.5 times the fastest-growing wavelength ``2 pi / k*``), each
    period is solved from its neighbour's state (resampled), with up to ``max_refinements``
    bisections of a step that fails. Where the one-droplet branch ends (a fold in the
    period, or its join with the homogeneous state) the remaining entries are None.

    Returns
    -------
    list of PatternState or None
        In the order of ``periods``.
    """
    lam = np.asarray(periods, dtype=float).ravel()
    if lam.size == 0 or np.any(~np.isfinite(lam)) or np.any(lam <= 0):
        raise ParameterError("periods must be positive and finite")
    order = np.argsort(lam)
    sorted_lam = lam[order]
    out: list[PatternState | None] = [None] * lam.size
    # the start state
    if isinstance(start, PatternState):
        seed = start
    else:
        target = float(start) if start is not None else _default_start_period(params)
        candidates = sorted(sorted_lam, key=lambda v: abs(math.log(v / target)))
        seed = None
        try:
            seed = _solve_near(params, target, dx, None, tol)
        except PatternError:
            for v in candidates:
                try:
                    seed = _solve_near(params, float(v), dx, None, tol)
                    break
                except PatternError:
                    continue
        if seed is None:
            return out
    i0 = int(np.searchsorted(sorted_lam, seed.period))

    def march(indices: Iterable[int]) -> None:
        prev = seed
        for i in indices:
            target = float(sorted_lam[i])
            state = _march_to(params, prev, target, dx, tol, max_refinements)
            if state is None:
                return
            out[order[i]] = state
            prev = state

    march(range(i0, lam.size))
    march(range(i0 - 1, -1, -1))
    return out


def _march_to(
    params: Parameters, prev: PatternState, target: float, dx: float, tol: float, depth: int
) -> PatternState | None:
    try:
        return _solve_near(params, target, dx, prev, tol)
    except PatternError:
        if depth <= 0:
            return None
    mid = math.sqrt(prev.period * target)
    half = _march_to(params, prev, mid, dx, tol, depth - 1)
    if half is None:
        return None
    return _march_to(params, half, target, dx, tol, depth - 1)
