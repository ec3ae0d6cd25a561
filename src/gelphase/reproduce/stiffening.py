r"""Strain stiffening (beyond the paper): how a Gent network changes the paper's story.

The paper's conclusion names more complex network rheologies, strain stiffening first, as the
route to quantitative comparison with experiments. At the parameters of its figure 8
(``phi_mean = 0.4``, ``chi = 3``, ``ell = 2``, ``G = K``) this module compares the neo-Hookean
network with Gent networks of limiting extensibility ``J_m`` (:mod:`gelphase.model.laws.gent`):

* :func:`pattern_lengths`: simulated ``L_patt`` at t_end against ``G`` for each law (the
  neo-Hookean runs of ``fig8_coarsening`` at chi = 3 and the Gent runs of ``fig10_stiffening``);
* :func:`stiffening_bands`: for each law, the band of Bloch-stable periods, the equilibrium period
  and ``2 pi / k*`` against ``G`` (:func:`gelphase.patterns.selection.pattern_selection_data`),
  cached in the output directory;
* :func:`spinodal_shift`: the patterned spinodal ``chi`` against ``G`` for each law, and the
  modulus above which ``chi = 3`` is linearly stable;
* :func:`stiffening_section`: the numbers and the plain statement of the report.

:func:`gelphase.figures.stiffening.figure10_stiffening` draws them.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from .. import stability as st
from ..parameters import Parameters
from .report import ReportSection
from .scales import Scale

__all__ = ["BASE", "law_label", "law_parameters", "pattern_lengths", "stiffening_bands",
           "spinodal_shift", "stiffening_section"]

#: the paper's parameters of figure 8 at chi = 3 (G = K varies)
BASE = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)


def law_label(Jm: float | None) -> str:
    """``"neo-Hookean"`` or ``"Gent, Jm = 10"``."""
    return "neo-Hookean" if Jm is None else f"Gent, Jm = {Jm:g}"


def law_parameters(Jm: float | None, flux: str = "A") -> Parameters:
    """The base parameters for the neo-Hookean law (None) or a Gent law with ``Jm``."""
    base = BASE.replace(flux=flux)
    return base if Jm is None else base.replace(rheology="gent", Jm=float(Jm))


def pattern_lengths(fig8: xr.Dataset, fig10: xr.Dataset | None, flux: str = "A"
                    ) -> dict[float | None, xr.Dataset]:
    """Simulated L_patt (mean, std over realisations) at t_end against G for every law.

    Keys: None for neo-Hookean (``fig8_coarsening`` at chi = 3), ``Jm`` for each Gent network.
    Linearly stable points are NaN (:func:`gelphase.figures.paper.lpatt_table`).
    """
    from ..figures.paper import lpatt_table

    out: dict[float | None, xr.Dataset] = {None: lpatt_table(fig8, flux=flux, chi=3.0)}
    if fig10 is not None:
        for Jm in np.asarray(fig10["Jm"], float):
            out[float(Jm)] = lpatt_table(fig10.sel(Jm=Jm), flux=flux)
    return out


def stiffening_bands(scale: Scale, flux: str, directory: str | os.PathLike,
                     log: Callable[[str], None] = print) -> dict[float | None, xr.Dataset]:
    """Stable band, equilibrium period and fastest wavelength against G for every law (cached).

    Each law's data are cached in ``directory/fig10_bands_<flux>_<law>.nc`` and recomputed only
    if the settings differ.
    """
    from ..patterns.selection import pattern_selection_data

    out: dict[float | None, xr.Dataset] = {}
    for Jm in (None, *scale.stiffening_Jm):
        tag = "neo_hookean" if Jm is None else f"gent_Jm{Jm:g}"
        path = Path(directory) / f"fig10_bands_{flux}_{tag}.nc"
        settings = json.dumps({"G": list(scale.stiffening_pattern_G), "dx": scale.pattern_dx,
                               "n": scale.pattern_n, "flux": flux, "Jm": Jm}, sort_keys=True)
        if path.exists():
            with xr.open_dataset(path, engine="h5netcdf") as cached:
                if cached.attrs.get("reproduce_settings") == settings:
                    out[Jm] = cached.load()
                    continue
        log(f"stable bands ({law_label(Jm)}, flux {flux}): {len(scale.stiffening_pattern_G)} "
            f"moduli at dx = {scale.pattern_dx:g}")
        data = pattern_selection_data(law_parameters(Jm, flux), G=list(scale.stiffening_pattern_G),
                                      dx=scale.pattern_dx, n=scale.pattern_n)
        data.attrs = {k: (np.asarray(v) if isinstance(v, (list, tuple)) else v)
                      for k, v in data.attrs.items() if v is not None}
        data.attrs["reproduce_settings"] = settings
        tmp = path.with_name(path.name + ".tmp")
        data.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, path)
        out[Jm] = data
    return out


def spinodal_shift(Jm_values: Sequence[float], flux: str = "A",
                   G: Sequence[float] | None = None) -> xr.Dataset:
    """Patterned and macroscopic spinodal chi against G = K for neo-Hookean and each Gent law.

    Variables ``chi_patterned`` and ``chi_macro`` (dims ``law``, ``G``) and
    ``G_stable_at_chi3``, the modulus above which ``chi = 3`` is linearly stable (dim ``law``).
    The coordinate ``Jm`` of ``law`` is NaN for neo-Hookean.
    """
    G = np.geomspace(1e-4, 1.0, 241) if G is None else np.asarray(G, float)
    laws: list[float | None] = [None, *map(float, Jm_values)]
    pat, mac, crit = [], [], []
    for Jm in laws:
        p = law_parameters(Jm, flux).to_dict()
        p.pop("G"), p.pop("K")
        pat.append(st.chi_spinodal_patterned(p, G=G, K=G))
        mac.append(st.chi_spinodal_macroscopic(p, G=G, K=G))
        crit.append(float(st.stiffness_spinodal_patterned(p, K_over_G=1.0)))
    return xr.Dataset(
        {"chi_patterned": (("law", "G"), np.array(pat)), "chi_macro": (("law", "G"), np.array(mac)),
         "G_stable_at_chi3": ("law", np.array(crit))},
        coords={"law": [law_label(j) for j in laws],
                "Jm": ("law", [math.nan if j is None else j for j in laws]), "G": G},
        attrs={"phi_mean": BASE.phi_mean, "ell": BASE.ell, "flux": flux})


def _at(ds: xr.Dataset, name: str, G: float) -> float:
    values = np.asarray(ds["G"], float)
    i = int(np.argmin(np.abs(np.log(values / G))))
    return float(ds[name].values[i]) if math.isclose(values[i], G, rel_tol=1e-9) else math.nan


def _exponent(ds: xr.Dataset) -> tuple[float, float]:
    G = np.asarray(ds["G"], float)
    L = np.asarray(ds["L_patt_mean"], float)
    use = np.isfinite(L) & (L > 0)
    if use.sum() < 2:
        return math.nan, math.nan
    if use.sum() == 2:
        return float(np.polyfit(np.log(G[use]), np.log(L[use]), 1)[0]), math.nan
    coef, cov = np.polyfit(np.log(G[use]), np.log(L[use]), 1, cov=True)
    return float(coef[0]), float(math.sqrt(cov[0, 0]))


def stiffening_section(lengths: Mapping[float | None, xr.Dataset],
                       bands: Mapping[float | None, xr.Dataset], spinodals: xr.Dataset,
                       flux: str = "A", G_ref: float = 0.01,
                       figure: str = "") -> ReportSection:
    """The report's statement of what strain stiffening changes, with its numbers."""
    nh = law_parameters(None, flux)
    Jb = nh.J_mean
    rows = []
    stiff = {}
    for Jm in lengths:
        p = law_parameters(Jm, flux).replace(G=G_ref, K=G_ref)
        a = tuple(p.law_arguments)
        stiff[Jm] = float(p.law.stiffness(Jb, a))
        L = lengths[Jm]
        expo, err = _exponent(L)
        band = bands.get(Jm)
        lo = _at(band, "band_lower", G_ref) if band is not None else math.nan
        eq = _at(band, "period_eq", G_ref) if band is not None else math.nan
        i = list(spinodals["law"].values).index(law_label(Jm))
        chi_p = float(np.interp(math.log(G_ref), np.log(spinodals["G"].values),
                                spinodals["chi_patterned"].values[i]))
        G_crit = float(spinodals["G_stable_at_chi3"].values[i])
        swollen = "-" if Jm is None else f"{p.phi0 / math.sqrt(1.0 + Jm):.3f}"
        rows.append([
            law_label(Jm), f"{stiff[Jm] / stiff.get(None, stiff[Jm]):.2f}",
            f"{_at(L, 'L_patt_mean', G_ref):.3g} ± {_at(L, 'L_patt_std', G_ref):.2g}",
            "-" if not math.isfinite(expo) else (f"{expo:.2f}" + (f" ± {err:.2f}"
                                                                   if math.isfinite(err) else "")),
            f"{lo:.3g}", f"{eq:.3g}", f"{chi_p:.3f}", f"{G_crit:.3g}", swollen,
        ])
    gent = sorted(j for j in lengths if j is not None)
    L_nh = _at(lengths[None], "L_patt_mean", G_ref)
    expo = {j: _exponent(lengths[j])[0] for j in lengths}
    fast = {j: _at(bands[j], "fastest_wavelength", G_ref) if j in bands else math.nan
            for j in lengths}
    near = {j: _at(lengths[j], "L_patt_mean", G_ref) / _at(bands[j], "band_lower", G_ref)
            if j in bands else math.nan for j in lengths}
    parts = []
    if gent:
        j0 = gent[0]
        L_g = _at(lengths[j0], "L_patt_mean", G_ref)
        parts.append(
            f"At G = K = {G_ref:g} the Gent network with Jm = {j0:g} is {stiff[j0] / stiff[None]:.2f} "
            f"times stiffer than the neo-Hookean one at the homogeneous swelling J = {Jb:g} "
            f"(I1 - 3 = {Jb * Jb - 1:g}; W'' diverges as I1 - 3 approaches Jm), and its swollen "
            f"phase cannot swell beyond J = sqrt(1 + Jm), i.e. phi >= "
            f"{1 / math.sqrt(1 + j0):.3f}, where a neo-Hookean network at chi = 3 reaches "
            f"phi ~ 0.07. Its simulated pattern length is {L_g:.3g} against {L_nh:.3g} for the "
            f"neo-Hookean network; the exponent of L_patt(G) changes from {expo[None]:.2f} "
            f"(neo-Hookean) to " + ", ".join(f"{expo[j]:.2f} (Jm = {j:g})" for j in gent) + ".")
    parts.append(
        "What changes and why. (i) Linearly, stiffening raises the incremental stiffness W''(J) "
        "of the swollen homogeneous state: the patterned spinodal moves to larger chi and the "
        "modulus above which chi = 3 is linearly stable falls (table), while the fastest-growing "
        "wavelength 2 pi / k* stays at " + ", ".join(
            f"{fast[j]:.3g}" for j in lengths) + " (the laws in the table's order), set by the "
        "interfacial width and ell. (ii) Non-linearly, the limiting extensibility caps the "
        "swelling of the solvent-rich phase: the phase contrast falls and each droplet holds "
        "less solvent, so the band of stable periods and the equilibrium period move. This "
        "wall does not depend on G, so where it binds (small Jm, soft networks) it, not the "
        "modulus, sets the pattern: L_patt becomes nearly independent of G.")
    ratios = [near[j] for j in lengths if math.isfinite(near[j])]
    eq_ratio = {j: _at(lengths[j], "L_patt_mean", G_ref) / _at(bands[j], "period_eq", G_ref)
                if j in bands else math.nan for j in lengths}
    trapped = bool(ratios) and all(0.7 <= r <= 1.5 for r in ratios)
    parts.append(
        "(iii) " + ("What does not change: for every law the simulations stop near the lower "
                    "edge of the Bloch-stable band" if trapped else
                    "The simulations do not all stop near the lower edge of the Bloch-stable "
                    "band") +
        f" (L_patt / lower edge at G = K = {G_ref:g}: "
        + ", ".join(f"{near[j]:.2f}" for j in lengths) + "; L_patt / lambda_eq: "
        + ", ".join(f"{eq_ratio[j]:.2f}" for j in lengths) + ")"
        + (", so the paper's trapping picture carries over to strain-stiffening networks. "
           if trapped else ". ")
        + "lambda_eq is that of the energy-consistent variational treatment, whose stiffening "
        "acts on the smoothed swelling J~, while the simulations and the band use the paper's "
        "treatment, whose stiffening acts on the local J; for the Gent law the two are "
        "different models, so lambda_eq is the less direct comparison. Rows with nan: the "
        "quantity is not defined at that modulus (stable homogeneous state) or not computed at "
        "this scale.")
    header = ["law", f"W''(J) / W''_NH at G = {G_ref:g}", f"L_patt at G = {G_ref:g}",
              "L_patt exponent", f"stable band lower edge at G = {G_ref:g}",
              f"lambda_eq at G = {G_ref:g}", f"patterned spinodal chi at G = {G_ref:g}",
              "G above which chi = 3 is stable", "phi limit of the swollen phase"]
    return ReportSection("Beyond the paper: strain-stiffening (Gent) networks", parts, header,
                         rows, figure=figure)
