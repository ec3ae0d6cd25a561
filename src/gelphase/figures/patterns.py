r"""Which period is selected: the equilibrium period, the stable band, the fastest-growing
wavelength and the dynamically selected pattern length against the network stiffness.

The paper (section 5, figure fig:NonLocalCoarsening B) measures the pattern length
:math:`L_\mathrm{patt}` that its simulations arrest at and finds it falls with the stiffness
:math:`G = K` more weakly than the square-root law of equilibrium theory; it suggests its runs are
trapped in non-equilibrium patterned states. :func:`pattern_selection_data` computes, for each
stiffness, the quantities that decide this (:mod:`gelphase.patterns`):

* ``period_eq``: the period :math:`\lambda_\mathrm{eq}` minimising the free energy per length of
  one-droplet patterns (computed with an energy-consistent model: flux form A with the variational
  stress unless the base model is energy-consistent itself);
* ``band_lower``, ``band_upper``: the band of periods whose patterns are linearly stable against
  Bloch perturbations spanning any number of periods (of the base model, i.e. the model the
  simulations use) - the set a simulation can be trapped in;
* ``fastest_wavelength``: :math:`2\pi/k_*` of the homogeneous state;

and :func:`pattern_selection_figure` draws them on log-log axes, with the simulated
:math:`L_\mathrm{patt}` (mean and spread over runs) when such data are given.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from .. import patterns as pt
from .. import stability as st
from ..parameters import Parameters
from .style import PAPER_STYLE

__all__ = [
    "PAPER_BASE",
    "pattern_selection_data",
    "pattern_selection_figure",
    "sweep_arrays",
]

#: The paper's parameters of figure fig:NonLocalCoarsening (G = K varies).
PAPER_BASE: Parameters = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)

_STYLE: dict[str, Any] = {**PAPER_STYLE, "axes.titlesize": 8}


# ----------------------------------------------------------------------------- data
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
    prev_eq: pt.PatternState | None = None
    # stiff to soft: the equilibrium period grows, each search starts from the last minimiser
    for i in range(G_values.size - 1, -1, -1):
        g = float(G_values[i])
        params = base.replace(G=g, K=g)
        k_star, s_max = st.most_unstable_wavenumber(params)
        case[i] = int(st.instability_case(params))
        if float(s_max) > 0:
            rows["fastest_wavelength"][i] = 2.0 * math.pi / float(k_star)
        try:
            eq = pt.equilibrium_period(energy_model.replace(G=g, K=g), dx=dx, start=prev_eq,
                                       bounds=equilibrium_bounds)
        except pt.PatternError:
            eq = None
        if eq is not None:
            rows["period_eq"][i] = eq.period if eq.found else math.inf
            rows["energy_eq"][i] = eq.energy_density
            if eq.found:
                prev_eq = eq.state
        reference = eq.period if eq is not None and eq.found else None
        band = pt.stable_band(params, periods, n=n, dx=dx, n_q=n_q, reference=reference)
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
            fit = pt.fit_power_law(G_values, values, x_range=x_range)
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


# ----------------------------------------------------------------------------- sweeps
def sweep_arrays(
    sweeps: xr.Dataset | Mapping[str, ArrayLike] | Sequence[ArrayLike],
) -> tuple[NDArray, NDArray, NDArray]:
    """``(G, mean, std)`` of a simulated pattern length from one of several layouts.

    Accepted: a sequence ``(G, mean, std)``; a mapping with ``"G"`` and ``"mean"``/``"std"``
    (or ``"L_patt_mean"``/``"L_patt_std"``); an :class:`xarray.Dataset` with a coordinate ``G``
    and either variables ``L_patt_mean`` and ``L_patt_std`` (or ``mean``/``std``), or a variable
    ``L_patt`` with further dimensions (runs, seeds) over which mean and standard deviation are
    taken (NaNs ignored).
    """
    if isinstance(sweeps, xr.Dataset):
        if "G" not in sweeps.coords and "G" not in sweeps:
            raise ValueError("sweeps dataset needs a coordinate 'G'")
        G = np.asarray(sweeps["G"], dtype=float)
        for m, s in (("L_patt_mean", "L_patt_std"), ("mean", "std")):
            if m in sweeps and s in sweeps:
                return G, np.asarray(sweeps[m], float), np.asarray(sweeps[s], float)
        if "L_patt" in sweeps:
            da = sweeps["L_patt"]
            other = [d for d in da.dims if d != "G"]
            if not other:
                return G, np.asarray(da, float), np.zeros(G.size)
            return (G, np.asarray(da.mean(other, skipna=True), float),
                    np.asarray(da.std(other, skipna=True), float))
        raise ValueError("sweeps dataset needs L_patt_mean and L_patt_std, mean and std, or L_patt")
    if isinstance(sweeps, Mapping):
        G = np.asarray(sweeps["G"], dtype=float)
        for m, s in (("L_patt_mean", "L_patt_std"), ("mean", "std")):
            if m in sweeps:
                std = np.asarray(sweeps[s], float) if s in sweeps else np.zeros(G.size)
                return G, np.asarray(sweeps[m], float), std
        raise ValueError("sweeps mapping needs 'G' and 'mean' (and 'std')")
    parts = list(sweeps)
    if len(parts) not in (2, 3):
        raise ValueError("sweeps sequence must be (G, mean) or (G, mean, std)")
    G = np.asarray(parts[0], float)
    mean = np.asarray(parts[1], float)
    std = np.asarray(parts[2], float) if len(parts) == 3 else np.zeros(G.size)
    if not (G.shape == mean.shape == std.shape):
        raise ValueError("sweeps arrays G, mean and std must have the same shape")
    return G, mean, std


# ----------------------------------------------------------------------------- figure
def pattern_selection_figure(
    data: xr.Dataset | None = None,
    sweeps: xr.Dataset | Mapping[str, ArrayLike] | Sequence[ArrayLike] | None = None,
    *,
    ax=None,
    show_fits: bool = True,
    **data_kwargs: Any,
) -> Figure:
    r"""Lengths selected against stiffness ``G = K`` (log-log).

    Draws the stable band of periods (shaded; lighter where it extends beyond the periods
    examined), the equilibrium period :math:`\lambda_\mathrm{eq}` (black; the soft end where no
    finite optimum exists is marked), the fastest-growing wavelength :math:`2\pi/k_*` (red,
    dashed) and, if given, the simulated pattern length :math:`L_\mathrm{patt}` (mean with one
    standard deviation).

    Parameters
    ----------
    data : xarray.Dataset, optional
        From :func:`pattern_selection_data` (computed with ``data_kwargs`` if omitted).
    sweeps : dataset, mapping or sequence, optional
        Simulated ``L_patt`` against ``G`` in any layout of :func:`sweep_arrays`.
    ax : matplotlib.axes.Axes, optional
        Draw into this axes (its figure is returned).
    show_fits : bool
        Put the fitted exponents into the legend.
    **data_kwargs
        Passed to :func:`pattern_selection_data` when ``data`` is None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if data is None:
        data = pattern_selection_data(**data_kwargs)
    G = np.asarray(data["G"], float)
    eq = np.asarray(data["period_eq"], float)
    lo = np.asarray(data["band_lower"], float)
    hi = np.asarray(data["band_upper"], float)
    hi_open = np.asarray(data["band_upper_open"], bool)
    fast = np.asarray(data["fastest_wavelength"], float)
    with mpl.rc_context(_STYLE):
        if ax is None:
            fig = Figure(figsize=(5.8, 3.4), layout="constrained")
            ax = fig.add_subplot()
        else:
            fig = ax.figure
        finite = np.concatenate([v[np.isfinite(v)] for v in (eq, lo, hi, fast)])
        if sweeps is not None:
            sG, smean, sstd = sweep_arrays(sweeps)
            finite = np.concatenate([finite, (smean + sstd)[np.isfinite(smean)]])
        y_top = float(np.nanmax(finite)) * 2.0 if finite.size else 100.0
        y_bottom = float(np.nanmin(finite)) / 1.6 if finite.size else 1.0
        top = np.where(np.isfinite(hi), hi, np.nan)
        closed = np.isfinite(lo) & np.isfinite(top)
        ax.fill_between(G, lo, top, where=closed, color="#6baed6", alpha=0.45, lw=0,
                        label="stable band (Bloch)")
        if np.any(closed & hi_open):
            ax.fill_between(G, top, y_top, where=closed & hi_open, color="#9ecae1", alpha=0.3,
                            lw=0, label="band beyond the periods examined")
        if "stable_intervals" in data:
            iv = np.asarray(data["stable_intervals"], float)
            for k in range(iv.shape[1]):
                a, b = iv[:, k, 0], iv[:, k, 1]
                other = np.isfinite(a) & ~(np.isclose(a, lo) & np.isclose(b, top))
                if other.any():
                    ax.vlines(G[other], a[other], b[other], color="#6baed6", lw=3.0, alpha=0.6)
        ax.plot(G, lo, color="#2171b5", lw=1.2)
        ax.plot(G[~hi_open], top[~hi_open], color="#2171b5", lw=1.0, ls="--")
        label_eq = r"$\lambda_\mathrm{eq}$ (min. of $F/\lambda$)"
        label_lo = None
        if show_fits:
            e = data.attrs.get("period_eq_exponent", math.nan)
            if np.isfinite(e):
                label_eq += rf", $\propto G^{{{e:.2f}}}$"
            e_lo = data.attrs.get("band_lower_exponent", math.nan)
            if np.isfinite(e_lo):
                label_lo = rf"lower edge $\propto G^{{{e_lo:.2f}}}$"
        if label_lo:
            ax.plot([], [], color="#2171b5", lw=1.2, label=label_lo)
        finite_eq = np.isfinite(eq)
        ax.plot(G[finite_eq], eq[finite_eq], "o-", color="k", ms=3, label=label_eq)
        none_eq = np.isinf(eq)
        if none_eq.any():
            ax.plot(G[none_eq], np.full(none_eq.sum(), y_top / 1.3), marker="^", ls="none",
                    color="k", ms=4, label=r"no finite $\lambda_\mathrm{eq}$")
        ax.plot(G, fast, ls="--", color="#cb181d", label=r"$2\pi/k_*$")
        if sweeps is not None:
            ax.errorbar(sG, smean, yerr=sstd, fmt="s", color="#525252", ms=3.5, capsize=2,
                        lw=0.9, label=r"$L_\mathrm{patt}$ (simulations)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(G.min() / 1.3, G.max() * 1.3)
        ax.set_ylim(y_bottom, y_top)
        ax.set_xlabel(r"stiffness $G = K$")
        ax.set_ylabel(r"length")
        a = data.attrs
        ax.set_title(
            rf"$\bar\phi={a.get('phi_mean', 0):g}$, $\chi={a.get('chi', 0):g}$, "
            rf"$\ell={a.get('ell', 0):g}$ (flux {a.get('flux', 'A')}, {a.get('stress', 'paper')} "
            rf"stress; $\lambda_\mathrm{{eq}}$: {a.get('energy_stress', '')})")
        ax.legend(frameon=False, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig
