r"""The paper's simulation figures 4, 6, 7 and 8, drawn from saved data.

Every function takes data that :mod:`gelphase.reproduce` saves (collated sweep datasets,
``DIR/data/<scale>/<sweep>/collated.nc``, or run files loaded with
:func:`gelphase.reproduce.load_runs`) and returns a :class:`matplotlib.figure.Figure`, so a
figure can be restyled without rerunning anything::

    from gelphase.reproduce import load_collated, load_runs
    from gelphase.figures.paper import figure4
    d = "results/demo/data/demo"
    fig = figure4(load_runs(f"{d}/fig4_kymographs"), load_collated(f"{d}/fig4_counts"))
    fig.savefig("fig4.pdf")

* :func:`figure4` (fig:LocalCoarsening): A kymographs of phi for a soft and a stiff local
  network (and the stiff one under the other flux form), B mean droplet count vs t with one
  standard deviation.
* :func:`figure6` (fig:NonLocalStress): phi (blue) and sigma (orange) at t_end for several ell.
* :func:`figure7` (fig:NonLocalDynamics): kymographs of phi (top) and sigma (bottom) for several
  G = K.
* :func:`figure8` (fig:NonLocalCoarsening): A mean droplet size R(t), B mean L_patt vs G = K for
  several chi (log-log).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .kymograph import kymograph
from .style import PAPER_STYLE

__all__ = ["figure4", "figure6", "figure7", "figure8", "lpatt_table", "STYLE"]

#: rc parameters of the paper figures
STYLE: dict[str, Any] = {**PAPER_STYLE, "axes.titlesize": 8.5, "lines.linewidth": 1.3}

Runs = Sequence[tuple[Mapping[str, Any], xr.Dataset]]


def _label(ax, letter: str) -> None:
    ax.text(-0.02, 1.04, letter, transform=ax.transAxes, fontsize=11, fontweight="bold",
            ha="right", va="bottom")


def _shades(n: int, cmap: str = "viridis", lo: float = 0.0, hi: float = 0.85) -> list:
    """``n`` colours from dark to light."""
    c = mpl.colormaps[cmap]
    return [c(v) for v in (np.linspace(lo, hi, n) if n > 1 else [lo])]


def _sel_flux(ds: xr.Dataset, flux: str) -> xr.Dataset:
    if "flux" in ds.dims:
        return ds.sel(flux=flux)
    return ds


def _find(runs: Runs, **coords: Any) -> xr.Dataset | None:
    for c, ds in runs:
        if all((c.get(k) == v) if isinstance(v, str) else
               (k in c and np.isclose(float(c[k]), float(v))) for k, v in coords.items()):
            return ds
    return None


def _power(value: float) -> str:
    """``1e6`` -> ``10^{6}``, other values in %g."""
    e = np.log10(value) if value > 0 else np.nan
    if np.isfinite(e) and abs(e - round(e)) < 1e-9:
        return rf"10^{{{int(round(e))}}}"
    return f"{value:g}"


def _modulus(value: float) -> str:
    return rf"$\mathcal{{G}} = \mathcal{{K}} = {value:g}$"


def _mean_std(ds: xr.Dataset, name: str) -> tuple[np.ndarray, np.ndarray]:
    da = ds[name].astype(float)
    if "status" in ds:
        da = da.where(ds["status"] == 1)
    mean = np.asarray(da.mean("realisation", skipna=True), float)
    if da.sizes["realisation"] > 1:
        std = np.asarray(da.std("realisation", skipna=True, ddof=1), float)
    else:
        std = np.zeros_like(mean)
    return mean, np.nan_to_num(std)


def lpatt_table(coarsening: xr.Dataset, flux: str = "A", chi: float = 3.0) -> xr.Dataset:
    """Mean and standard deviation of L_patt at t_end against G = K (for the pattern figure).

    Points where the homogeneous state is linearly stable (no pattern forms) are NaN.
    """
    ds = _sel_flux(coarsening, flux)
    if "chi" in ds.dims:
        ds = ds.sel(chi=chi, method="nearest")
    ds = ds.isel(time=-1)
    mean, std = _mean_std(ds, "pattern_length")
    if "sweep" in ds.attrs:
        from ..reproduce.points import linearly_unstable

        keep = linearly_unstable(ds, flux)  # the parameters of the selected points
        mean, std = np.where(keep, mean, np.nan), np.where(keep, std, np.nan)
    return xr.Dataset({"L_patt_mean": ("G", mean), "L_patt_std": ("G", std)},
                      coords={"G": np.asarray(ds["G"], float)})


# ----------------------------------------------------------------------------- figure 4
def figure4(kymographs: Runs, counts: xr.Dataset, flux: str = "A",
            window: tuple[float, float] | None = None,
            G_soft: float = 0.01, G_stiff: float = 0.035) -> Figure:
    """Figure 4 (fig:LocalCoarsening): local elasticity.

    Parameters
    ----------
    kymographs : sequence of (coords, run)
        Runs of the sweep ``fig4_kymographs`` (coordinates ``flux`` and ``G``), with phi stored
        at every output time.
    counts : xarray.Dataset
        Collated sweep ``fig4_counts`` (dims flux, G, realisation, time).
    flux : {"A", "B"}
        Flux form of the figure; the stiff network under the other form is added as a third
        kymograph when present, since the two forms disagree on it.
    window : (x0, x1), optional
        Part of the domain shown in the kymographs.
    G_soft, G_stiff : float
        Moduli of the two kymographs.
    """
    other = "B" if flux == "A" else "A"
    panels = [(f, g) for f, g in ((flux, G_soft), (flux, G_stiff), (other, G_stiff))
              if _find(kymographs, flux=f, G=g) is not None]
    with mpl.rc_context(STYLE):
        fig = Figure(figsize=(7.2, 1.0 + 1.5 * max(2, len(panels))), layout="constrained")
        grid = fig.add_gridspec(max(1, len(panels)), 2, width_ratios=[1.25, 1.0])
        first = None
        for row, (f, g) in enumerate(panels):
            ax = fig.add_subplot(grid[row, 0], sharex=first, sharey=first)
            first = first or ax
            run = _find(kymographs, flux=f, G=g)
            kymograph(run, "phi", window=window, ax=ax, vmin=0.0, vmax=1.0)
            stiff = "stiff" if g == G_stiff else "soft"
            ax.set_title(f"{stiff}, {_modulus(g)}, flux {f}", loc="left")
            if row < len(panels) - 1:
                ax.set_xlabel("")
            if row == 0:
                _label(ax, "A")
        axb = fig.add_subplot(grid[:, 1])
        ds = _sel_flux(counts, flux)
        G = np.asarray(ds["G"], float)
        t = np.asarray(ds["time"], float)
        keep = t > 0
        for g, colour in zip(sorted(G), _shades(len(G))):
            mean, std = _mean_std(ds.sel(G=g), "droplet_count")
            axb.plot(t[keep], mean[keep], color=colour, lw=2.0, label=_modulus(g))
            axb.fill_between(t[keep], (mean - std)[keep], (mean + std)[keep], color=colour,
                             alpha=0.25, lw=0)
        axb.set_xscale("log")
        axb.set_xlabel(r"time $t$")
        axb.set_ylabel(r"mean droplet count $\bar N$")
        axb.set_ylim(bottom=0)
        axb.set_xlim(t[keep][0], t[keep][-1])
        R = ds.sizes.get("realisation", 1)
        axb.set_title(rf"$\chi = 2.5$, $\ell = 0$, flux {flux}; {R} runs", loc="left")
        axb.legend(frameon=False)
        _label(axb, "B")
    return fig


# ----------------------------------------------------------------------------- figure 6
def figure6(profiles: xr.Dataset, flux: str = "A", window: tuple[float, float] | None = None,
            realisation: int = 0) -> Figure:
    """Figure 6 (fig:NonLocalStress): phi (blue) and sigma (orange) at t_end for each ell.

    Parameters
    ----------
    profiles : xarray.Dataset
        Collated sweep ``fig6_profiles`` with the final fields (``phi_final``, ``sigma_final``;
        dims flux, ell, realisation, x).
    flux : {"A", "B"}
    window : (x0, x1), optional
        Part of the domain shown.
    realisation : int
    """
    ds = _sel_flux(profiles, flux).isel(realisation=realisation)
    x = np.asarray(ds["x"], float)
    keep = np.ones(x.size, bool) if window is None else (x >= window[0]) & (x <= window[1])
    ells = np.asarray(ds["ell"], float)
    t_end = float(ds["time"][-1])
    with mpl.rc_context({**STYLE, "axes.spines.right": True}):
        fig = Figure(figsize=(6.4, 1.0 + 1.45 * len(ells)), layout="constrained")
        axes = fig.subplots(len(ells), 1, sharex=True, squeeze=False)[:, 0]
        for ax, ell in zip(axes, ells):
            d = ds.sel(ell=ell)
            ax.plot(x[keep], np.asarray(d["phi_final"], float)[keep], color="C0")
            ax.set_ylabel(r"$\phi$", color="C0")
            ax.tick_params(axis="y", colors="C0")
            ax.set_ylim(0, 1)
            tw = ax.twinx()
            tw.plot(x[keep], np.asarray(d["sigma_final"], float)[keep], color="C1")
            tw.set_ylabel(r"$\sigma$", color="C1")
            tw.tick_params(axis="y", colors="C1")
            ax.set_title(rf"$\ell = {ell:g}$", loc="left")
            ax.set_xlim(x[keep][0], x[keep][-1])
        axes[-1].set_xlabel(r"$x$")
        fig.suptitle(rf"$t = {_power(t_end)}$, $\bar\phi = 0.4$, $\mathcal{{G}} = \mathcal{{K}} = 0.01$, "
                     rf"$\chi = 3$ (flux {flux})", fontsize=8.5)
    return fig


# ----------------------------------------------------------------------------- figure 7
def figure7(kymographs: Runs, flux: str = "A", window: tuple[float, float] | None = None) -> Figure:
    """Figure 7 (fig:NonLocalDynamics): kymographs of phi (top row) and sigma (bottom) per G = K.

    Parameters
    ----------
    kymographs : sequence of (coords, run)
        Runs of the sweep ``fig7_kymographs`` (coordinates ``flux`` and ``G``).
    flux : {"A", "B"}
    window : (x0, x1), optional
    """
    runs = sorted(((float(c["G"]), ds) for c, ds in kymographs if c.get("flux", flux) == flux),
                  key=lambda item: item[0])
    with mpl.rc_context(STYLE):
        n = max(1, len(runs))
        fig = Figure(figsize=(2.4 * n + 0.8, 4.4), layout="constrained")
        axes = fig.subplots(2, n, sharex=True, sharey=True, squeeze=False)
        for j, (g, ds) in enumerate(runs):
            last = j == n - 1
            kymograph(ds, "phi", window=window, ax=axes[0, j], vmin=0.0, vmax=1.0, colorbar=last)
            # sigma scales with the modulus: each column has its own colour scale
            kymograph(ds, "sigma", window=window, ax=axes[1, j], colorbar=True)
            axes[0, j].set_title(_modulus(g))
            axes[0, j].set_xlabel("")
            if j:
                axes[0, j].set_ylabel("")
                axes[1, j].set_ylabel("")
        fig.suptitle(rf"$\bar\phi = 0.4$, $\chi = 3$, $\ell = 2$ (flux {flux})", fontsize=8.5)
    return fig


# ----------------------------------------------------------------------------- figure 8
def figure8(coarsening: xr.Dataset, flux: str = "A", chi: float = 3.0) -> Figure:
    """Figure 8 (fig:NonLocalCoarsening): A mean droplet size R(t); B mean L_patt vs G = K.

    Parameters
    ----------
    coarsening : xarray.Dataset
        Collated sweep ``fig8_coarsening`` (dims flux, chi, G, realisation, time).
    flux : {"A", "B"}
    chi : float
        chi of panel A.
    """
    ds = _sel_flux(coarsening, flux)
    G = np.sort(np.asarray(ds["G"], float))
    t = np.asarray(ds["time"], float)
    keep = t > 0
    chis = np.asarray(ds["chi"], float) if "chi" in ds.dims else np.array([chi])
    R = ds.sizes.get("realisation", 1)
    with mpl.rc_context(STYLE):
        fig = Figure(figsize=(7.2, 3.0), layout="constrained")
        ax_a, ax_b = fig.subplots(1, 2)
        da = ds.sel(chi=chi, method="nearest") if "chi" in ds.dims else ds
        for g, colour in zip(G, _shades(len(G), "magma", 0.05, 0.85)):
            mean, std = _mean_std(da.sel(G=g), "mean_droplet_size")
            ax_a.plot(t[keep], mean[keep], color=colour, label=f"{g:g}")
            ax_a.fill_between(t[keep], (mean - std)[keep], (mean + std)[keep], color=colour,
                              alpha=0.2, lw=0)
        ax_a.set_xscale("log")
        ax_a.set_yscale("log")
        ax_a.set_xlabel(r"time $t$")
        ax_a.set_ylabel(r"mean droplet size $\bar R$")
        ax_a.set_xlim(t[keep][0], t[keep][-1])
        ax_a.legend(title=r"$\mathcal{G} = \mathcal{K}$", frameon=False, ncol=2)
        ax_a.set_title(rf"$\chi = {chi:g}$, $\ell = 2$; mean $\pm$ 1 s.d. of {R} runs", loc="left")
        _label(ax_a, "A")
        final = ds.isel(time=-1)
        for c, colour in zip(np.sort(chis), _shades(len(chis), "viridis", 0.0, 0.75)):
            d = final.sel(chi=c) if "chi" in ds.dims else final
            d = d.sortby("G")
            mean, std = _mean_std(d, "pattern_length")
            ok = np.isfinite(mean) & (mean > 0)
            if "sweep" in ds.attrs:
                from ..reproduce.points import linearly_unstable

                ok &= linearly_unstable(d, flux)
            ax_b.errorbar(np.asarray(d["G"], float)[ok], mean[ok], yerr=std[ok], fmt="o-",
                          color=colour, ms=3.5, capsize=2, label=rf"$\chi = {c:g}$")
        # reference slope of equilibrium theory
        ref_g = np.array([G[0], G[-1]])
        lp = lpatt_table(ds, flux, chi)
        m0 = np.asarray(lp["L_patt_mean"], float)
        if np.isfinite(m0).any():
            finite = np.flatnonzero(np.isfinite(m0))
            i = int(finite[finite.size // 2])
            ax_b.plot(ref_g, m0[i] * (ref_g / float(lp["G"][i])) ** -0.5, color="0.5", ls=":",
                      label=r"$\propto \mathcal{G}^{-1/2}$")
        ax_b.set_xscale("log")
        ax_b.set_yscale("log")
        ax_b.set_xlabel(r"stiffness $\mathcal{G} = \mathcal{K}$")
        ax_b.set_ylabel(r"mean pattern length $\bar L_\mathrm{patt}$")
        ax_b.set_title(rf"$t = {_power(t[-1])}$, $\ell = 2$ (flux {flux}); points: mean $\pm$ 1 s.d.",
                       loc="left")
        ax_b.legend(frameon=False)
        _label(ax_b, "B")
    return fig
