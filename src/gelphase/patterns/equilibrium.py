"""Free energy per length and the equilibrium period: :func:`equilibrium_period`.

``E(lambda) = F / lambda`` with ``F`` the discrete free energy
(:meth:`~gelphase.discretisation.Discretisation.free_energy`). For the energy-consistent models
(:func:`~gelphase.patterns.model.is_energy_consistent`: flux form A with ``ell = 0``, ``G = 0`` or
the variational stress) steady states are the constrained critical points of ``F`` and the
equilibrium period of an infinite lattice is ``lambda_eq = argmin E``. For ``ell = 0`` ``E`` falls
monotonically (the local model coarsens without end); for ``ell > 0`` and stiff enough networks it
has a finite minimum. :func:`equilibrium_period_scan` tabulates it against a parameter with a
power-law fit (:func:`~gelphase.patterns.fits.fit_power_law`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from .. import stability as st
from ..parameters import ParameterError, Parameters
from .branches import _with_parameter
from .fits import fit_power_law
from .march import _default_start_period, _march_to, _solve_near
from .model import _DEFAULT_TOL, PatternError, is_energy_consistent
from .newton import steady_state
from .state import PatternState

__all__ = ["energy_per_length", "EquilibriumPeriod", "equilibrium_period",
           "equilibrium_period_scan"]


def energy_per_length(state: PatternState) -> float:
    """Free energy per unit length ``F / lambda`` of a pattern (:attr:`PatternState.energy_density`)."""
    return state.energy_density


@dataclass(frozen=True)
class EquilibriumPeriod:
    """The period minimising the free energy per unit length among one-droplet patterns.

    Attributes
    ----------
    period : float
        ``lambda_eq`` (inf if ``E`` still decreases where the search stopped).
    energy_density : float
        ``E(lambda_eq)`` (or at the last period examined).
    state : PatternState or None
        The pattern at ``lambda_eq`` (or the last one examined).
    found : bool
        A finite interior minimum was located.
    periods, energies : numpy.ndarray
        The samples of ``E(lambda)`` visited by the search (sorted by period).
    message : str
        How the search ended.
    """

    period: float
    energy_density: float
    state: PatternState | None
    found: bool
    periods: NDArray[np.float64]
    energies: NDArray[np.float64]
    message: str


def equilibrium_period(
    params: Parameters,
    *,
    dx: float = 0.5,
    guess: float | None = None,
    bounds: tuple[float, float] = (4.0, 2000.0),
    factor: float = 1.2,
    rtol: float = 1e-5,
    start: PatternState | None = None,
    tol: float = _DEFAULT_TOL,
    allow_inconsistent: bool = False,
) -> EquilibriumPeriod:
    """The period ``lambda_eq`` that minimises the free energy per unit length.

    The search marches downhill in ``E(lambda)`` with steps of ``factor`` (each state on a grid
    with spacing ``~ dx``) until ``E`` rises, then minimises ``E`` by Brent's method on the
    bracketing interval with the number of grid points fixed (so ``E`` is a smooth function of
    the period there).

    Parameters
    ----------
    params : Parameters
        Model parameters; the model must be energy-consistent (:func:`is_energy_consistent`),
        otherwise steady states are not critical points of ``F`` and ``lambda_eq`` has no
        meaning (override with ``allow_inconsistent``).
    dx : float
        Target grid spacing.
    guess : float, optional
        Start period (default: that of ``start``, else 1.5 times ``2 pi / k*``).
    bounds : (float, float)
        Periods outside which the search stops (``found = False``).
    factor : float
        Ratio of successive periods while bracketing.
    rtol : float
        Relative tolerance on ``lambda_eq``.
    start : PatternState, optional
        A pattern to start from.

    Returns
    -------
    EquilibriumPeriod
    """
    from scipy.optimize import minimize_scalar

    if not (is_energy_consistent(params) or allow_inconsistent):
        raise ParameterError(
            f"{params} is not a gradient flow of the free energy (flux form A with ell = 0, "
            "G = 0 or the variational stress is): its steady patterns are not critical points "
            "of F, so lambda_eq is not defined. Use stress='variational' (or "
            "allow_inconsistent=True)"
        )
    lo, hi = bounds
    if start is not None and start.params != params:
        start = start.with_params(params)
    if guess is None:
        guess = start.period if start is not None else _default_start_period(params)
    guess = float(np.clip(guess, lo, hi))
    samples: dict[float, PatternState] = {}

    def solve(period: float, prev: PatternState | None) -> PatternState | None:
        st_ = _march_to(params, prev, period, dx, tol, 3) if prev is not None else None
        if st_ is None and prev is None:
            try:
                st_ = _solve_near(params, period, dx, None, tol)
            except PatternError:
                st_ = None
        if st_ is not None:
            samples[st_.period] = st_
        return st_

    s0 = solve(guess, start)
    if s0 is None:
        raise PatternError(f"no one-droplet pattern at the start period {guess:g} for {params}")
    s1 = solve(min(guess * factor, hi), s0)
    if s1 is None or s1.energy_density > s0.energy_density:
        direction = -1
        s1 = solve(max(guess / factor, lo), s0)
        if s1 is not None and s1.energy_density > s0.energy_density:
            # s0 is already bracketed
            bracket = (s1, s0, samples[min(guess * factor, hi)] if min(guess * factor, hi) in samples else None)
        else:
            bracket = None
    else:
        direction = +1
        bracket = None
    message = ""
    if bracket is None or bracket[2] is None:
        prev2, prev1 = s0, s1
        if prev1 is None:
            return _eq_result(samples, None, False, "no pattern next to the start period")
        while True:
            nxt_period = prev1.period * factor ** direction
            if nxt_period > hi or nxt_period < lo:
                return _eq_result(samples, prev1, False,
                                  f"E still decreasing at the bound period {prev1.period:.6g}")
            nxt = solve(nxt_period, prev1)
            if nxt is None:
                return _eq_result(
                    samples, prev1, False,
                    f"E still decreasing where the one-droplet branch ends (period "
                    f"{prev1.period:.6g}); no interior minimum")
            if nxt.energy_density > prev1.energy_density:
                bracket = (prev2, prev1, nxt)
                break
            prev2, prev1 = prev1, nxt
    a_state, mid_state, c_state = bracket
    a, c = sorted((a_state.period, c_state.period))
    n_fixed = mid_state.n_points
    cache: dict[float, PatternState] = {}

    def energy(period: float) -> float:
        nearest = min([mid_state, *cache.values()], key=lambda s: abs(s.period - period))
        try:
            st_ = steady_state(params, period, n_points=n_fixed, initial=nearest, tol=tol)
        except PatternError:
            return math.inf
        cache[period] = st_
        return st_.energy_density

    res = minimize_scalar(energy, bounds=(a, c), method="bounded",
                          options={"xatol": rtol * mid_state.period})
    best = cache.get(float(res.x))
    if best is None:
        best = min(cache.values(), key=lambda s: s.energy_density) if cache else mid_state
    samples.update({s.period: s for s in cache.values()})
    message = message or f"minimum bracketed in [{a:.6g}, {c:.6g}], Brent converged"
    return _eq_result(samples, best, True, message)


def _eq_result(samples: dict[float, PatternState], state: PatternState | None, found: bool,
               message: str) -> EquilibriumPeriod:
    periods = np.array(sorted(samples))
    energies = np.array([samples[p].energy_density for p in periods])
    if state is None:
        return EquilibriumPeriod(math.nan, math.nan, None, False, periods, energies, message)
    return EquilibriumPeriod(state.period if found else math.inf, state.energy_density, state,
                             found, periods, energies, message)


def equilibrium_period_scan(
    params: Parameters,
    parameter: str,
    values: ArrayLike,
    *,
    dx: float = 0.5,
    bounds: tuple[float, float] = (4.0, 1000.0),
    fit_range: tuple[float, float] | None = None,
    progress: Callable[[float, EquilibriumPeriod], None] | None = None,
) -> xr.Dataset:
    """``lambda_eq`` against one parameter, with a power-law fit.

    Parameters
    ----------
    params : Parameters
        Base parameters (energy-consistent, see :func:`equilibrium_period`).
    parameter : str
        ``"G=K"``, ``"G"``, ``"K"``, ``"chi"``, ``"ell"``, ``"phi_mean"`` or ``"phi0"``.
    values : array
        Parameter values; each search starts from the previous minimiser (values are visited
        in the given order, so order them from the well-patterned end).
    dx : float
        Target grid spacing.
    bounds : (float, float)
        Period bounds of each search.
    fit_range : (float, float), optional
        Parameter range of the power-law fit (default: all values with a finite minimum).
    progress : callable, optional
        Called as ``progress(value, result)`` after each value.

    Returns
    -------
    xarray.Dataset
        ``period_eq``, ``energy_eq``, ``found`` and ``fastest_wavelength`` (``2 pi / k*``)
        against ``value``; attributes ``exponent``, ``prefactor``, ``exponent_error`` of the fit
        ``lambda_eq ~ value^exponent`` (NaN if fewer than two minima).
    """
    vals = np.asarray(values, dtype=float).ravel()
    period_eq = np.full(vals.size, np.nan)
    energy_eq = np.full(vals.size, np.nan)
    found = np.zeros(vals.size, bool)
    fastest = np.full(vals.size, np.nan)
    prev: PatternState | None = None
    for i, v in enumerate(vals):
        p, _ = _with_parameter(params, 1.0, parameter, float(v))
        k_star, s_max = st.most_unstable_wavenumber(p)
        if float(s_max) > 0:
            fastest[i] = 2.0 * math.pi / float(k_star)
        try:
            res = equilibrium_period(p, dx=dx, start=prev, bounds=bounds)
        except PatternError:
            res = None
        if res is not None and res.found:
            period_eq[i], energy_eq[i], found[i] = res.period, res.energy_density, True
            prev = res.state
        elif res is not None and res.state is not None:
            energy_eq[i] = res.energy_density
        if progress is not None and res is not None:
            progress(float(v), res)
    attrs: dict[str, Any] = {"parameter": parameter, "dx": dx}
    attrs.update({k: v for k, v in params.to_dict().items()
                  if k != parameter and not (parameter == "G=K" and k in ("G", "K"))})
    try:
        fit = fit_power_law(vals, period_eq, x_range=fit_range)
        attrs.update(exponent=fit.exponent, prefactor=fit.prefactor,
                     exponent_error=fit.exponent_error, fit_n=fit.n,
                     fit_range=np.array(fit.x_range))
    except ValueError:
        attrs.update(exponent=math.nan, prefactor=math.nan, exponent_error=math.nan, fit_n=0)
    return xr.Dataset(
        {
            "period_eq": ("value", period_eq, {"long_name": "equilibrium period lambda_eq"}),
            "energy_eq": ("value", energy_eq, {"long_name": "free energy per length at lambda_eq"}),
            "found": ("value", found.astype(np.int8), {"long_name": "finite minimum found"}),
            "fastest_wavelength": ("value", fastest, {"long_name": "2 pi / k*"}),
        },
        coords={"value": vals},
        attrs=attrs,
    )
