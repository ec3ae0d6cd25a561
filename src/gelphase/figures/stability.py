r"""Linear-stability figures of the paper: figures 2 (fig:Dispersion), 3 (fig:LocalLSA) and
5 (fig:NonLocalLSA).

Each figure has a data function returning an :class:`xarray.Dataset` (``figure2_data``,
``figure3_data``, ``figure5_data``) and a plotting function that accepts such a dataset (or
computes it) and returns a :class:`matplotlib.figure.Figure`, so figures can be restyled
without recomputing. All data come from :mod:`gelphase.stability`, i.e. from the growth rate of
the model as simulated; ``flux="A"`` is the flux law the paper writes, ``flux="B"`` the one
whose linearisation the paper prints (its eq. Dispersion). The two differ by a factor
:math:`1/\bar\phi` in the effective stiffness, so the figures differ between the forms.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from .. import stability as st
from .style import PAPER_STYLE

__all__ = [
    "FIGURE2_BASE",
    "FIGURE2_CHI",
    "figure2_data",
    "figure2_dispersion",
    "figure3_data",
    "figure3_local_lsa",
    "figure5_data",
    "figure5_nonlocal_lsa",
]

#: Common parameters of the four dispersion curves of figure 2.
FIGURE2_BASE: dict[str, float] = {"phi_mean": 0.4, "G": 0.05, "K": 0.05, "ell": 2.0, "phi0": 1.0}

#: Interaction parameter chi of the curve of each case in figure 2, per flux form. With
#: ``FIGURE2_BASE`` these lie inside the respective case regions for both stress laws
#: (form A: chi_local_max ~ 2.25, chi_patterned ~ 2.32, chi_macro = 2.93;
#: form B: 2.20, 2.23, 2.42).
FIGURE2_CHI: dict[str, dict[int, float]] = {
    "A": {1: 3.05, 2: 2.6, 3: 2.29, 4: 2.2},
    "B": {1: 2.5, 2: 2.33, 3: 2.212, 4: 2.15},
}

_STYLE: dict[str, Any] = PAPER_STYLE
_CASE_COLORS = {1: "#1b3a6b", 2: "#2f7fc1", 3: "#e08a2b", 4: "#8c8c8c"}


def _label_panel(ax, letter: str) -> None:
    ax.text(-0.16, 1.04, letter, transform=ax.transAxes, fontsize=11, fontweight="bold",
            va="bottom", ha="left")


def _flux_title(ds: xr.Dataset) -> str:
    flux, stress = ds.attrs.get("flux", "A"), ds.attrs.get("stress", "paper")
    law = "as written (eq. jDef)" if flux == "A" else "as linearised in eq. Dispersion"
    return f"flux form {flux} ({law}), {stress} stress"


# ----------------------------------------------------------------------------- figure 2
def figure2_data(
    flux: str = "A",
    stress: str = "paper",
    *,
    base: dict[str, float] | None = None,
    chi: dict[int, float] | None = None,
    num: int = 2001,
) -> xr.Dataset:
    r"""Dispersion curves :math:`s(k^2)` for the four instability cases (paper, fig:Dispersion).

    Parameters
    ----------
    flux : {"A", "B"}
        Flux form.
    stress : {"paper", "variational"}
        Stress law.
    base : dict, optional
        Common parameters (default :data:`FIGURE2_BASE`: ``phi_mean = 0.4``, ``G = K = 0.05``,
        ``ell = 2``, ``phi0 = 1``).
    chi : dict, optional
        ``{case: chi}`` for the four curves (default :data:`FIGURE2_CHI` ``[flux]``).
    num : int
        Number of points in :math:`k^2`.

    Returns
    -------
    xarray.Dataset
        ``s(case, k2)``, the computed ``instability_case(case)`` (equal to ``case`` for the
        default sets), ``k_star``, ``s_max``, ``k1``, ``k2_edge`` and ``chi(case)``.
    """
    base = dict(FIGURE2_BASE if base is None else base)
    chi_by_case = dict(FIGURE2_CHI[flux] if chi is None else chi)
    cases = np.array(sorted(chi_by_case), dtype=int)
    chis = np.array([chi_by_case[c] for c in cases], dtype=float)
    kw = dict(base, chi=chis[:, None], flux=flux, stress=stress)
    k1, k2 = st.unstable_band(kw)
    k_star, s_max = st.most_unstable_wavenumber(kw)
    extent = np.nanmax(np.concatenate([np.ravel(k2), np.ravel(k_star)]))
    u = np.linspace(0.0, 1.35 * extent**2, num)
    s = st.growth_rate(np.sqrt(u)[None, :], kw)
    ds = xr.Dataset(
        {
            "s": (("case", "k2"), s, {"long_name": "growth rate s"}),
            "instability_case": ("case", np.ravel(st.instability_case(kw))),
            "k_star": ("case", np.ravel(k_star)),
            "s_max": ("case", np.ravel(s_max)),
            "k1": ("case", np.ravel(k1)),
            "k2_edge": ("case", np.ravel(k2)),
        },
        coords={"case": cases, "k2": ("k2", u, {"long_name": "k^2"}), "chi": ("case", chis)},
        attrs=dict(base, flux=flux, stress=stress),
    )
    return ds


def figure2_dispersion(
    data: xr.Dataset | None = None, *, flux: str = "A", stress: str = "paper"
) -> Figure:
    """Figure 2: growth rate vs :math:`k^2` for cases 1-4, with an inset at small :math:`k`.

    Parameters
    ----------
    data : xarray.Dataset, optional
        Output of :func:`figure2_data`; computed for ``flux`` and ``stress`` if omitted.
    flux, stress : str
        Used only when ``data`` is omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ds = figure2_data(flux, stress) if data is None else data
    with mpl.rc_context(_STYLE):
        fig = Figure(figsize=(3.8, 3.1), layout="constrained")
        ax = fig.add_subplot()
        u = ds["k2"].values
        for case in ds["case"].values:
            s = ds["s"].sel(case=case).values
            ax.plot(u, s, color=_CASE_COLORS.get(int(case), "k"),
                    label=f"case {case} ($\\chi={float(ds['chi'].sel(case=case)):g}$)")
        ax.axhline(0.0, color="0.5", lw=0.6, zorder=0)
        top = float(np.nanmax(ds["s"].values))
        ax.set_ylim(-1.5 * top, 2.1 * top)
        ax.set_xlim(u[0], u[-1])
        ax.set_xlabel(r"squared wavenumber $k^2$")
        ax.set_ylabel(r"growth rate $s$")
        ax.legend(loc="lower left", frameon=False)
        ax.set_title(
            rf"$\bar\phi={ds.attrs['phi_mean']:g}$, $G=K={ds.attrs['G']:g}$, "
            rf"$\ell={ds.attrs['ell']:g}$; flux {ds.attrs['flux']}", fontsize=8,
        )

        # inset: small k, where cases 2-4 differ (the dip of case 2 below zero, the local
        # maximum of case 3)
        ins = ax.inset_axes([0.58, 0.66, 0.4, 0.32])
        cases = [int(c) for c in ds["case"].values]
        computed = dict(zip(cases, (int(c) for c in ds["instability_case"].values)))
        marks = []
        for c in cases:
            if computed[c] == 3:
                marks.append(float(ds["k_star"].sel(case=c)) ** 2)
            elif computed[c] == 2:
                marks.append(float(ds["k1"].sel(case=c)) ** 2)
        edge = 2.2 * max(marks) if marks else 0.1 * u[-1]
        sel = u <= edge
        scale = [abs(float(ds["s_max"].sel(case=c))) for c in cases if computed[c] == 3]
        if not scale:
            scale = [float(np.abs(ds["s"].values[:, sel]).max()) * 0.3]
        span = 3.0 * max(scale[0], 1e-15)
        for c in cases:
            ins.plot(u[sel], ds["s"].sel(case=c).values[sel], color=_CASE_COLORS.get(c, "k"),
                     lw=1.0)
        ins.set_ylim(-span, 0.8 * span)
        ins.set_xlim(0.0, u[sel][-1])
        ins.axhline(0.0, color="0.5", lw=0.5, zorder=0)
        ins.tick_params(labelsize=6)
        ins.ticklabel_format(axis="y", style="sci", scilimits=(-2, 2))
        ins.yaxis.get_offset_text().set_fontsize(6)
        ins.set_xlabel(r"$k^2$", fontsize=7, labelpad=1)
        ins.set_ylabel(r"$s$", fontsize=7, labelpad=1)
    return fig


# ----------------------------------------------------------------------------- figure 3
def figure3_data(
    flux: str = "A",
    stress: str = "paper",
    *,
    stiffness_values: Sequence[float] = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05),
    phi_mean_values: Sequence[float] = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7),
    stiffness_max: float = 0.05,
    chi_star: float = 2.5,
    phi_mean_star: float = 0.4,
    phi0: float = 1.0,
    num: int = 401,
) -> xr.Dataset:
    r"""Data of figure 3 (fig:LocalLSA): spinodals for local elasticity (``ell = 0``).

    Parameters
    ----------
    flux, stress : str
        Flux form and stress law (the stress law does not matter for ``ell = 0``).
    stiffness_values : sequence of float
        :math:`G = K` of the panel-A spinodals (dark to light); 0 is the Flory-Huggins curve.
    phi_mean_values : sequence of float
        :math:`\bar\phi` of the panel-B spinodals (light to dark).
    stiffness_max : float
        Upper end of the :math:`G = K` axis of panel B.
    chi_star, phi_mean_star : float
        State at which :math:`k_*(G = K)` is shown in panel B (paper: 2.5 and 0.4).
    phi0 : float
        Relaxed network fraction (paper: 1).
    num : int
        Number of grid points along :math:`\bar\phi` and :math:`G`.

    Returns
    -------
    xarray.Dataset
        ``chi_spinodal_A(stiffness_A, phi_mean)``, ``chi_spinodal_B(phi_mean_B, stiffness)``,
        ``k_star(stiffness)`` (NaN where stable) and ``case_star(stiffness)``.
    """
    phi = np.linspace(0.01, 0.99, num)
    gA = np.asarray(stiffness_values, dtype=float)
    pB = np.asarray(phi_mean_values, dtype=float)
    g = np.linspace(0.0, stiffness_max, num)
    common = dict(ell=0.0, phi0=phi0, flux=flux, stress=stress)
    chiA = st.chi_spinodal_macroscopic(phi_mean=phi[None, :], G=gA[:, None], K=gA[:, None],
                                       **common)
    chiB = st.chi_spinodal_macroscopic(phi_mean=pB[:, None], G=g[None, :], K=g[None, :],
                                       **common)
    star = dict(common, phi_mean=phi_mean_star, chi=chi_star, G=g, K=g)
    k_star, s_max = st.most_unstable_wavenumber(star)
    case = st.instability_case(star)
    k_star = np.where(case <= 2, k_star, np.nan)
    return xr.Dataset(
        {
            "chi_spinodal_A": (("stiffness_A", "phi_mean"), chiA),
            "chi_spinodal_B": (("phi_mean_B", "stiffness"), chiB),
            "k_star": ("stiffness", k_star, {"long_name": "most unstable wavenumber"}),
            "s_max": ("stiffness", s_max),
            "case_star": ("stiffness", case),
        },
        coords={"phi_mean": phi, "stiffness_A": gA, "phi_mean_B": pB, "stiffness": g},
        attrs=dict(flux=flux, stress=stress, ell=0.0, phi0=phi0, chi_star=chi_star,
                   phi_mean_star=phi_mean_star),
    )


def _shades(cmap: str, n: int, lo: float, hi: float) -> list:
    colormap = mpl.colormaps[cmap]
    return [colormap(x) for x in np.linspace(lo, hi, max(n, 1))]


def _add_colorbar(fig, ax, cmap: str, values: np.ndarray, lo: float, hi: float, label: str):
    values = np.asarray(values, dtype=float)
    colormap = mpl.colors.ListedColormap(_shades(cmap, len(values), lo, hi))
    if len(values) > 1:
        step = np.diff(values)
        bounds = np.concatenate([[values[0] - step[0] / 2], values[:-1] + step / 2,
                                 [values[-1] + step[-1] / 2]])
    else:
        bounds = np.array([values[0] - 0.5, values[0] + 0.5])
    norm = mpl.colors.BoundaryNorm(bounds, colormap.N)
    sm = mpl.cm.ScalarMappable(norm=norm, cmap=colormap)
    cb = fig.colorbar(sm, ax=ax, ticks=values, pad=0.02, aspect=25)
    cb.set_label(label)
    cb.ax.tick_params(labelsize=6.5)
    return cb


def figure3_local_lsa(
    data: xr.Dataset | None = None, *, flux: str = "A", stress: str = "paper",
    chi_range: tuple[float, float] = (2.0, 4.0),
) -> Figure:
    r"""Figure 3: spinodals of the local model (``ell = 0``).

    (A) spinodals in :math:`(\bar\phi, \chi)` for rising :math:`G = K` (dark to light), the
    Flory-Huggins spinodal :math:`G = K = 0` dashed; (B) spinodals in :math:`(G = K, \chi)` for
    several :math:`\bar\phi` (light to dark grey, thick for 0.4) and, in red on a twin axis, the
    most unstable wavenumber :math:`k_*` at :math:`\chi = 2.5`, :math:`\bar\phi = 0.4`.

    Parameters
    ----------
    data : xarray.Dataset, optional
        Output of :func:`figure3_data`; computed for ``flux`` and ``stress`` if omitted.
    flux, stress : str
        Used only when ``data`` is omitted.
    chi_range : tuple of float
        Limits of the :math:`\chi` axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ds = figure3_data(flux, stress) if data is None else data
    with mpl.rc_context(_STYLE):
        fig = Figure(figsize=(7.0, 2.8), layout="constrained")
        axA, axB = fig.subplots(1, 2)

        gA = ds["stiffness_A"].values
        nonzero = gA[gA > 0]
        colors = _shades("Greys", len(nonzero), 0.95, 0.4)
        phi = ds["phi_mean"].values
        for g in gA:
            y = ds["chi_spinodal_A"].sel(stiffness_A=g).values
            if g == 0:
                axA.plot(phi, y, "k--", lw=1.0, label=r"$G=K=0$")
            else:
                axA.plot(phi, y, color=colors[list(nonzero).index(g)])
        axA.set_xlim(0, 1)
        axA.set_ylim(*chi_range)
        axA.set_xlabel(r"mean network fraction $\bar\phi$")
        axA.set_ylabel(r"interaction parameter $\chi$")
        axA.text(0.5, 0.92, "unstable", transform=axA.transAxes, ha="center", fontsize=7)
        axA.text(0.04, 0.06, "stable", transform=axA.transAxes, ha="left", fontsize=7)
        axA.legend(loc="lower right", frameon=False)
        if len(nonzero):
            _add_colorbar(fig, axA, "Greys", nonzero, 0.95, 0.4, r"$G = K$")
        _label_panel(axA, "A")

        pB = ds["phi_mean_B"].values
        g = ds["stiffness"].values
        colors = _shades("Greys", len(pB), 0.35, 0.95)
        star = float(ds.attrs.get("phi_mean_star", 0.4))
        for p, c in zip(pB, colors):
            thick = np.isclose(p, star)
            axB.plot(g, ds["chi_spinodal_B"].sel(phi_mean_B=p).values, color=c,
                     lw=2.4 if thick else 1.0, zorder=3 if thick else 2)
        axB.set_xlim(g[0], g[-1])
        axB.set_ylim(*chi_range)
        axB.set_xlabel(r"elastic moduli $G = K$")
        axB.set_ylabel(r"interaction parameter $\chi$")
        axB.axhline(float(ds.attrs.get("chi_star", 2.5)), color="C3", lw=0.6, ls=":")
        _add_colorbar(fig, axB, "Greys", pB, 0.35, 0.95, r"$\bar\phi$")
        twin = axB.twinx()
        twin.spines["right"].set_visible(True)
        twin.plot(g, ds["k_star"].values, color="C3", lw=2.2)
        twin.set_ylabel(r"most unstable wavenumber $k_*$", color="C3")
        twin.tick_params(axis="y", colors="C3")
        kmax = np.nanmax(ds["k_star"].values) if np.any(np.isfinite(ds["k_star"].values)) else 1
        twin.set_ylim(0, 1.1 * kmax)
        _label_panel(axB, "B")
        fig.suptitle(rf"local elasticity $\ell = 0$, $\phi_0 = {ds.attrs['phi0']:g}$; "
                     + _flux_title(ds), fontsize=8)
    return fig


# ----------------------------------------------------------------------------- figure 5
def figure5_data(
    flux: str = "A",
    stress: str = "paper",
    *,
    stiffness_values: Sequence[float] = (0.01, 0.05, 0.2),
    shade_stiffness: float = 0.05,
    ell_A: float = 2.0,
    ell_values: Sequence[float] = (1.0, 2.0, 5.0),
    stiffness_max: float = 0.3,
    chi_star: float = 2.5,
    ell_star: float = 2.0,
    phi_mean_B: float = 0.4,
    chi_range: tuple[float, float] = (2.0, 4.0),
    phi0: float = 1.0,
    num: int = 401,
) -> xr.Dataset:
    r"""Data of figure 5 (fig:NonLocalLSA): macroscopic and patterned spinodals, non-local model.

    Parameters
    ----------
    flux, stress : str
        Flux form and stress law.
    stiffness_values : sequence of float
        :math:`G = K` of the panel-A spinodals.
    shade_stiffness : float
        :math:`G = K` whose :math:`k_*` is shaded in panel A.
    ell_A : float
        Non-locality length of panel A (paper: 2).
    ell_values : sequence of float
        Non-locality lengths of the panel-B patterned spinodals (paper: 1, 2, 5).
    stiffness_max : float
        Upper end of the :math:`G = K` axis of panel B.
    chi_star, ell_star : float
        State at which :math:`k_*(G = K)` is shown in panel B (paper: 2.5 and 2).
    phi_mean_B : float
        Mean network fraction of panel B (paper: 0.4).
    chi_range : tuple of float
        :math:`\chi` range of the shaded :math:`k_*` map.
    phi0 : float
        Relaxed network fraction (paper: 1).
    num : int
        Grid points per axis.

    Returns
    -------
    xarray.Dataset
        ``chi_macro_A(stiffness_A, phi_mean)``, ``chi_patterned_A`` (NaN where it coincides
        with the macroscopic spinodal), ``k_star_map(chi, phi_mean)`` (NaN where stable),
        ``case_map``, ``chi_macro_B(stiffness)``, ``chi_patterned_B(ell, stiffness)``,
        ``k_star(stiffness)`` (NaN where stable) and ``case_star``.
    """
    phi = np.linspace(0.01, 0.99, num)
    gA = np.asarray(stiffness_values, dtype=float)
    ells = np.asarray(ell_values, dtype=float)
    g = np.linspace(0.0, stiffness_max, num)
    chi = np.linspace(chi_range[0], chi_range[1], num)
    common = dict(phi0=phi0, flux=flux, stress=stress)

    kwA = dict(common, phi_mean=phi[None, :], G=gA[:, None], K=gA[:, None], ell=ell_A)
    macroA = st.chi_spinodal_macroscopic(kwA)
    patA = np.where(st.has_patterned_spinodal(kwA), st.chi_spinodal_patterned(kwA), np.nan)
    pd = st.phase_diagram(dict(common, G=shade_stiffness, K=shade_stiffness, ell=ell_A),
                          chi=chi, phi_mean=phi)
    k_map = pd["k_star"].where(pd["case"] <= 2)

    kwB = dict(common, phi_mean=phi_mean_B, G=g[None, :], K=g[None, :], ell=ells[:, None])
    macroB = st.chi_spinodal_macroscopic(dict(kwB, ell=0.0, G=g, K=g))
    patB = np.where(st.has_patterned_spinodal(kwB), st.chi_spinodal_patterned(kwB), np.nan)
    star = dict(common, phi_mean=phi_mean_B, chi=chi_star, G=g, K=g, ell=ell_star)
    k_star, _ = st.most_unstable_wavenumber(star)
    case = st.instability_case(star)
    return xr.Dataset(
        {
            "chi_macro_A": (("stiffness_A", "phi_mean"), macroA),
            "chi_patterned_A": (("stiffness_A", "phi_mean"), patA),
            "k_star_map": (("chi", "phi_mean"), k_map.values,
                           {"long_name": "most unstable wavenumber"}),
            "case_map": (("chi", "phi_mean"), pd["case"].values),
            "chi_macro_B": ("stiffness", macroB),
            "chi_patterned_B": (("ell", "stiffness"), patB),
            "k_star": ("stiffness", np.where(case <= 2, k_star, np.nan)),
            "case_star": ("stiffness", case),
        },
        coords={"phi_mean": phi, "stiffness_A": gA, "chi": chi, "ell": ells, "stiffness": g},
        attrs=dict(flux=flux, stress=stress, phi0=phi0, ell_A=ell_A,
                   shade_stiffness=shade_stiffness, chi_star=chi_star, ell_star=ell_star,
                   phi_mean_B=phi_mean_B),
    )


def figure5_nonlocal_lsa(
    data: xr.Dataset | None = None, *, flux: str = "A", stress: str = "paper",
    chi_range: tuple[float, float] = (2.0, 4.0),
) -> Figure:
    r"""Figure 5: phase planes of the non-local model.

    (A) macroscopic (black) and patterned (blue) spinodals in :math:`(\bar\phi, \chi)` for
    several :math:`G = K` at :math:`\ell = 2` (line styles), with :math:`k_*` shaded in blue
    inside the unstable region of one of them; (B) patterned spinodals in
    :math:`(G = K, \chi)` for :math:`\ell = 1, 2, 5` at :math:`\bar\phi = 0.4` (light to dark
    blue, thick for 2), the macroscopic spinodal in black and, in red on a twin axis,
    :math:`k_*` at :math:`\chi = 2.5`, :math:`\ell = 2`.

    Parameters
    ----------
    data : xarray.Dataset, optional
        Output of :func:`figure5_data`; computed for ``flux`` and ``stress`` if omitted.
    flux, stress : str
        Used only when ``data`` is omitted.
    chi_range : tuple of float
        Limits of the :math:`\chi` axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ds = figure5_data(flux, stress) if data is None else data
    with mpl.rc_context(_STYLE):
        fig = Figure(figsize=(7.0, 2.9), layout="constrained")
        axA, axB = fig.subplots(1, 2)

        phi = ds["phi_mean"].values
        mesh = axA.pcolormesh(phi, ds["chi"].values, ds["k_star_map"].values, cmap="Blues",
                              shading="auto", rasterized=True, vmin=0)
        cb = fig.colorbar(mesh, ax=axA, pad=0.02, aspect=25)
        cb.set_label(rf"$k_*$ ($G=K={ds.attrs['shade_stiffness']:g}$)")
        cb.ax.tick_params(labelsize=6.5)
        styles = ["-", "--", ":", "-.", (0, (5, 1, 1, 1))]
        for i, g in enumerate(ds["stiffness_A"].values):
            ls = styles[i % len(styles)]
            axA.plot(phi, ds["chi_macro_A"].sel(stiffness_A=g).values, color="k", ls=ls,
                     lw=1.1, label=rf"$G=K={g:g}$")
            axA.plot(phi, ds["chi_patterned_A"].sel(stiffness_A=g).values, color="#1f5fa8",
                     ls=ls, lw=1.4)
        axA.set_xlim(phi[0], phi[-1])
        axA.set_ylim(*chi_range)
        axA.set_xlabel(r"mean network fraction $\bar\phi$")
        axA.set_ylabel(r"interaction parameter $\chi$")
        axA.legend(loc="lower right", frameon=False, handlelength=2.6)
        axA.set_title(rf"$\ell = {ds.attrs['ell_A']:g}$: macroscopic (black), patterned (blue)",
                      fontsize=8)
        _label_panel(axA, "A")

        g = ds["stiffness"].values
        ells = ds["ell"].values
        colors = _shades("Blues", len(ells), 0.4, 0.95)
        for ell, c in zip(ells, colors):
            thick = np.isclose(ell, float(ds.attrs.get("ell_star", 2.0)))
            axB.plot(g, ds["chi_patterned_B"].sel(ell=ell).values, color=c,
                     lw=2.4 if thick else 1.1, label=rf"$\ell={ell:g}$", zorder=3)
        axB.plot(g, ds["chi_macro_B"].values, color="k", lw=1.1, label="macroscopic")
        axB.axhline(float(ds.attrs.get("chi_star", 2.5)), color="C3", lw=0.6, ls=":")
        axB.set_xlim(g[0], g[-1])
        axB.set_ylim(*chi_range)
        axB.set_xlabel(r"elastic moduli $G = K$")
        axB.set_ylabel(r"interaction parameter $\chi$")
        axB.set_title(rf"$\bar\phi = {ds.attrs['phi_mean_B']:g}$", fontsize=8)
        twin = axB.twinx()
        twin.spines["right"].set_visible(True)
        twin.plot(g, ds["k_star"].values, color="C3", lw=2.2)
        twin.set_ylabel(rf"$k_*$ ($\chi={ds.attrs['chi_star']:g}$, "
                        rf"$\ell={ds.attrs['ell_star']:g}$)", color="C3")
        twin.tick_params(axis="y", colors="C3")
        kmax = np.nanmax(ds["k_star"].values) if np.any(np.isfinite(ds["k_star"].values)) else 1
        twin.set_ylim(0, 1.5 * kmax)
        handles, labels = axB.get_legend_handles_labels()
        twin.legend(handles, labels, loc="lower right", framealpha=0.9, edgecolor="none")
        _label_panel(axB, "B")
        fig.suptitle(rf"non-local elasticity, $\phi_0 = {ds.attrs['phi0']:g}$; "
                     + _flux_title(ds), fontsize=8)
    return fig
