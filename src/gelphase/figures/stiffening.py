r"""The strain-stiffening figure (beyond the paper): Gent networks against the neo-Hookean one.

:func:`figure10_stiffening` draws, against :math:`G = K` at the parameters of the paper's
figure 8 (:math:`\bar\phi = 0.4`, :math:`\chi = 3`, :math:`\ell = 2`):

A. the simulated pattern length :math:`L_\mathrm{patt}` at :math:`t_\mathrm{end}` (mean and one
   standard deviation) and the lower edge of the Bloch-stable band, for each law;
B. the Bloch-stable band of periods and the equilibrium period for each law;
C. the patterned spinodal :math:`\chi` for each law, with the paper's :math:`\chi = 3`.

The data come from :mod:`gelphase.reproduce.stiffening`; nothing is computed here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .style import PAPER_STYLE

__all__ = ["figure10_stiffening"]

_COLOURS = ("k", "#2171b5", "#cb181d", "#238b45", "#6a51a3")


def _label(Jm) -> str:
    return "neo-Hookean" if Jm is None else rf"Gent, $J_m = {Jm:g}$"


def figure10_stiffening(lengths: Mapping, bands: Mapping, spinodals: xr.Dataset,
                        flux: str = "A") -> Figure:
    """Strain stiffening: pattern lengths, stable bands and spinodals for each network law.

    Parameters
    ----------
    lengths : mapping
        Law key (None for neo-Hookean, ``Jm`` for Gent) -> dataset with ``G``, ``L_patt_mean``,
        ``L_patt_std`` (:func:`gelphase.reproduce.stiffening.pattern_lengths`).
    bands : mapping
        Law key -> :func:`gelphase.patterns.selection.pattern_selection_data` output.
    spinodals : xarray.Dataset
        :func:`gelphase.reproduce.stiffening.spinodal_shift` output.
    flux : str
        Flux form (title).
    """
    keys = list(lengths) + [k for k in bands if k not in lengths]
    colour = {k: _COLOURS[i % len(_COLOURS)] for i, k in enumerate(keys)}
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(7.6, 2.7), layout="constrained")
        axA, axB, axC = fig.subplots(1, 3)
        for k in keys:
            c = colour[k]
            if k in lengths:
                L = lengths[k]
                G = np.asarray(L["G"], float)
                axA.errorbar(G, L["L_patt_mean"], yerr=L["L_patt_std"], fmt="o", ms=3.5,
                             color=c, capsize=2, lw=0.9, label=_label(k))
            if k in bands:
                b = bands[k]
                Gb = np.asarray(b["G"], float)
                lo, hi = np.asarray(b["band_lower"], float), np.asarray(b["band_upper"], float)
                axA.plot(Gb, lo, color=c, lw=1.0, ls="--")
                closed = np.isfinite(lo) & np.isfinite(hi)
                axB.fill_between(Gb, lo, hi, where=closed, color=c, alpha=0.12, lw=0)
                axB.plot(Gb, lo, color=c, lw=1.0)
                shut = ~np.asarray(b["band_upper_open"], bool) if "band_upper_open" in b else closed
                axB.plot(Gb[shut], hi[shut], color=c, lw=0.8, ls=":")
                eq = np.asarray(b["period_eq"], float)
                fin = np.isfinite(eq)
                axB.plot(Gb[fin], eq[fin], "s-", color=c, ms=2.5, lw=0.8, label=_label(k))
        axA.plot([], [], color="0.4", ls="--", lw=1.0, label="stable band, lower edge")
        for ax in (axA, axB):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(r"stiffness $G = K$")
        axA.set_ylabel(r"$L_\mathrm{patt}$ at $t_\mathrm{end}$")
        axA.set_title(r"A  simulated $L_\mathrm{patt}$", loc="left")
        axB.set_ylabel(r"period $\lambda$")
        axB.set_title(r"B  stable band, $\lambda_\mathrm{eq}$ ($\blacksquare$)", loc="left")
        G = np.asarray(spinodals["G"], float)
        for i, name in enumerate(spinodals["law"].values):
            Jm = float(spinodals["Jm"].values[i])
            k = None if math.isnan(Jm) else Jm
            axC.plot(G, spinodals["chi_patterned"].values[i], color=colour.get(k, "0.5"),
                     label=_label(k))
        axC.axhline(3.0, color="0.5", lw=0.8, ls=":")
        axC.set_xscale("log")
        axC.set_xlabel(r"stiffness $G = K$")
        axC.set_ylabel(r"$\chi$ on the patterned spinodal")
        axC.set_title(r"C  patterned spinodal", loc="left")
        axA.legend(frameon=False, fontsize=6)
        axC.legend(frameon=False, fontsize=6)
        fig.suptitle(rf"Strain stiffening at $\bar\phi = 0.4$, $\chi = 3$, $\ell = 2$ "
                     rf"(flux {flux}): Gent against neo-Hookean", fontsize=8)
    return fig
