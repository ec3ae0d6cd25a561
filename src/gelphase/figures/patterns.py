r"""The pattern-selection figure: which period is selected, against the network stiffness.

:func:`pattern_selection_figure` draws, on log-log axes against :math:`G = K`, the data of
:func:`gelphase.patterns.selection.pattern_selection_data` (the equilibrium period
:math:`\lambda_\mathrm{eq}`, the band of linearly stable periods and the fastest-growing
wavelength :math:`2\pi/k_*`) with the simulated :math:`L_\mathrm{patt}` (mean and spread over
runs) when such data are given; :func:`sweep_arrays` reads the simulated lengths from any of
several layouts. Nothing is computed here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from .style import PAPER_STYLE

__all__ = ["pattern_selection_figure", "sweep_arrays"]

_STYLE: dict[str, Any] = {**PAPER_STYLE, "axes.titlesize": 8}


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
        From :func:`gelphase.patterns.selection.pattern_selection_data` (computed by it with
        ``data_kwargs`` if omitted).
    sweeps : dataset, mapping or sequence, optional
        Simulated ``L_patt`` against ``G`` in any layout of :func:`sweep_arrays`.
    ax : matplotlib.axes.Axes, optional
        Draw into this axes (its figure is returned).
    show_fits : bool
        Put the fitted exponents into the legend.
    **data_kwargs
        Passed to :func:`~gelphase.patterns.selection.pattern_selection_data` when ``data`` is
        None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if data is None:
        from ..patterns.selection import pattern_selection_data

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
