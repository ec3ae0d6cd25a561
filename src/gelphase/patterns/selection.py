r"""Which period is selected: the quantities that decide it, against the network stiffness.

The paper (section 5, figure fig:NonLocalCoarsening B) measures the pattern length
:math:`L_\mathrm{patt}` that its simulations arrest at and finds it falls with the stiffness
:math:`G = K` more weakly than the square-root law of equilibrium theory; it suggests its runs are
trapped in non-equilibrium patterned states. :func:`pattern_selection_data` computes, for each
stiffness:

* ``period_eq``: the period :math:`\lambda_\mathrm{eq}` minimising the free energy per length of
  one-droplet patterns (computed with an energy-consistent model: flux form A with the variational
  stress unless the base model is energy-consistent itself);
* ``band_lower``, ``band_upper``: the band of periods whose patterns are linearly stable against
  Bloch perturbations spanning any number of periods (of the base model, i.e. the model the
  simulations use) - the set a simulation can be trapped in;
* ``fastest_wavelength``: :math:`2\pi/k_*` of the homogeneous state.

:func:`gelphase.figures.patterns.pattern_selection_figure` draws them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from .. import stability as st
from ..parameters import Parameters
from .band import stable_band
from .equilibrium import equilibrium_period
from .fits import fit_power_law
from .model import PatternError
from .state import PatternState

__all__ = ["PAPER_BASE", "pattern_selection_data"]

#: The paper's parameters of figure fig:NonLocalCoarsening (G = K varies).
PAPER_BASE: Parameters = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)


def pattern_selection_data(
    base: Parameters = PAPER_BASE,
    G: ArrayLike | None = None,
    *,
    dx: float = 0.5,
    periods: tuple[float, float] = (4.0, 150.0),
    n: int = 24,
    n_q: int = 4,
    energy_stress: str | None = "variational",
    equilibrium_bounds: tuple[float, float] = (4.0, 1000.0),
    fit_min_G: float | None = None,
    progress: Callable[[float, dict[str, float]], None] | None = None,
) -> xr.Dataset:
    r"""Equilibrium period, stable band and fastest wavelength against ``G = K``.

    Parameters
    ----------
    base : Parameters
        Base parameters (``G`` and ``K`` are replaced by each value of ``G``); default the
        paper's ``phi_mean = 0.4``, ``chi = 3``, ``ell = 2``, flux form A, paper stress.
    G : array, optional
        Moduli ``G = K`` (default 15 values from 1e-4 to 0.3, log-spaced).
    dx : float
        Target grid spacing of the patterns.
    periods : (float, float)
        Range of periods examined for the stable band.
    n : int
        Periods sampled in that range (edges then refined by bisection).
    n_q : int
        Bloch wavenumbers per period (:func:`gelphase.patterns.pattern_stability`).
    energy_stress : {"variational", "paper"} or None
        Stress law of the model whose free energy defines ``period_eq``. Steady states of a model
        that is not a gradient flow are not critical points of the free energy, so for the
        paper stress (``ell > 0``, ``G > 0``) the energy-consistent variational law is used;
        None uses ``base`` as it is (it must then be energy-consistent).
    equilibrium_bounds : (float, float)
        Period bounds of the search for ``period_eq`` (inf is stored where ``E`` still
        decreases at the upper bound: no finite optimum, macroscopic phase separation).
    fit_min_G : float, optional
        Fit the power law of ``period_eq`` only for ``G >= fit_min_G`` (default: all finite).
    progress : callable, optional
        Called as ``progress(G, row)`` after each modulus.

    Returns
    -------
    xarray.Dataset
        Variables ``period_eq``, ``energy_eq``, ``band_lower``, ``band_upper``,
        ``band_lower_open``, ``band_upper_open``, ``branch_end``, ``fastest_wavelength``,
        ``instability_case`` and ``stable_intervals`` (every stable interval; the band is the
        one containing ``period_eq``) against ``G``; attributes the base parameters and the power-law fits
        ``<name>_exponent``, ``<name>_exponent_error``, ``<name>_prefactor`` for ``period_eq``,
        ``band_lower`` and ``fastest_wavelength``.
    """
    if G is None:
        G = np.geomspace(1e-4, 0.3, 15)
    G_values = np.sort(np.asarray(G, dtype=float).ravel())
    rows: dict[str, NDArray] = {
        name: np.full(G_values.size, np.nan)
        for name in ("period_eq", "energy_eq", "band_lower", "band_upper", "branch_end",
                     "fastest_wavelength")
    }
    max_intervals = 4
    intervals = np.full((G_values.size, max_intervals, 2), np.nan)
    lower_open = np.zeros(G_values.size, bool)
    upper_open = np.zeros(G_values.size, bool)
    case = np.zeros(G_values.size, np.int8)
    energy_model = base if energy_stress is None else base.replace(stress=energy_stress)
    prev_eq: PatternState | None = None
    # stiff to soft: the equilibrium period grows, each search starts from the last minimiser
    for i in range(G_values.size - 1, -1, -1):
        g = float(G_values[i])
        params = base.replace(G=g, K=g)
        k_star, s_max = st.most_unstable_wavenumber(params)
        case[i] = int(st.instability_case(params))
        if float(s_max) > 0:
            rows["fastest_wavelength"][i] = 2.0 * math.pi / float(k_star)
        try:
            eq = equilibrium_period(energy_model.replace(G=g, K=g), dx=dx, start=prev_eq,
                                       bounds=equilibrium_bounds)
        except PatternError:
            eq = None
        if eq is not None:
            rows["period_eq"][i] = eq.period if eq.found else math.inf
            rows["energy_eq"][i] = eq.energy_density
            if eq.found:
                prev_eq = eq.state
        reference = eq.period if eq is not None and eq.found else None
        band = stable_band(params, periods, n=n, dx=dx, n_q=n_q, reference=reference)
        rows["band_lower"][i] = band.lower
        rows["band_upper"][i] = band.upper
        rows["branch_end"][i] = band.branch_end
        lower_open[i], upper_open[i] = band.lower_open, band.upper_open
        for k, (a, b) in enumerate(band.intervals[:max_intervals]):
            intervals[i, k] = a, b
        if progress is not None:
            progress(g, {k: float(v[i]) for k, v in rows.items()})

    attrs: dict[str, Any] = {k: v for k, v in base.to_dict().items() if k not in ("G", "K")}
    attrs.update({"dx": dx, "period_range": np.array(periods, float), "n_q": n_q,
                  "energy_stress": energy_model.stress, "K_over_G": 1.0})
    for name in ("period_eq", "band_lower", "fastest_wavelength"):
        values = np.where(np.isfinite(rows[name]), rows[name], np.nan)
        x_range = None if fit_min_G is None or name != "period_eq" else (fit_min_G, np.inf)
        try:
            fit = fit_power_law(G_values, values, x_range=x_range)
            attrs.update({f"{name}_exponent": fit.exponent,
                          f"{name}_exponent_error": fit.exponent_error,
                          f"{name}_prefactor": fit.prefactor,
                          f"{name}_fit_range": np.array(fit.x_range)})
        except ValueError:
            attrs[f"{name}_exponent"] = math.nan
    long_names = {
        "period_eq": "equilibrium period lambda_eq (minimum of F/lambda; inf: none)",
        "energy_eq": "free energy per length at lambda_eq",
        "band_lower": "lower edge of the stable band of periods",
        "band_upper": "upper edge of the stable band of periods",
        "branch_end": "largest period with a one-droplet pattern found",
        "fastest_wavelength": "2 pi / k* of the homogeneous state",
    }
    data = {k: ("G", v, {"long_name": long_names[k]}) for k, v in rows.items()}
    data["band_lower_open"] = ("G", lower_open.astype(np.int8))
    data["band_upper_open"] = ("G", upper_open.astype(np.int8),
                               {"long_name": "1 if the band extends beyond the periods examined"})
    data["instability_case"] = ("G", case)
    data["stable_intervals"] = (("G", "interval", "edge"), intervals,
                                {"long_name": "all stable intervals of periods (NaN-padded)"})
    return xr.Dataset(data, coords={"G": G_values}, attrs=attrs)
