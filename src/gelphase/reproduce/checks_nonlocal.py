"""Claim checks of non-local elasticity (figures 5, 8 and 9, ell > 0): arrest of coarsening,
L_patt against stiffness and chi, k* on the patterned spinodal, and pattern selection.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from ..parameters import Parameters
from .claim import INCONCLUSIVE, NOT_SUPPORTED, PARTLY, SUPPORTED, Claim, _g, _missing
from .points import linearly_unstable
from .statistics import _complete, _fit_power, _sel, final_values, strict_arrest

__all__ = ["check_nonlocal_arrest", "check_lpatt_stiffness", "check_lpatt_chi",
           "check_kstar_patterned", "check_pattern_selection"]


def check_nonlocal_arrest(coarsening: xr.Dataset | None, flux: str = "A", chi: float = 3.0,
                          local: xr.Dataset | None = None) -> Claim:
    """Non-local elasticity (ell = 2) arrests coarsening.

    Decides on the fraction of runs whose droplet count did not change over the last decade, per
    G = K (the softest network excepted, which the paper itself finds still coarsening), and on
    the median arrest time.
    """
    key, title = "nonlocal_arrest", "Non-local elasticity arrests coarsening"
    paper = ("Section 5, figures 7, 8A: coarsening is arrested in a steady patterned state; a "
             "stiffer network arrests earlier; extremely soft networks do not reach a steady state "
             "within the simulated time.")
    if coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    times = np.asarray(ds["time"], float)
    n = _complete(ds, "droplet_count").transpose("G", "realisation", "time")
    G = np.asarray(ds["G"], float)
    arr = strict_arrest(times, np.asarray(n, float))
    valid = np.isfinite(np.asarray(n, float)[..., -1]) & (np.asarray(n, float)[..., -1] > 0)
    frac = np.array([np.isfinite(a[v]).mean() if v.any() else math.nan for a, v in zip(arr, valid)])
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.array([np.nanmedian(a[v]) if np.isfinite(a[v]).any() else math.nan
                        for a, v in zip(arr, valid)])
    order = np.argsort(G)
    rows = [f"G = K = {_g(G[i])}: {100 * frac[i]:.0f}% arrested" + (
        f" (median arrest time {med[i]:.3g})" if np.isfinite(med[i]) else "") for i in order
        if np.isfinite(frac[i])]
    considered = [i for i in order[1:] if np.isfinite(frac[i])] or [i for i in order if np.isfinite(frac[i])]
    if not considered:
        return Claim(key, title, paper, "no droplets formed", INCONCLUSIVE)
    share = float(np.mean([frac[i] >= 0.8 for i in considered]))
    finite_med = [(G[i], med[i]) for i in order if np.isfinite(med[i])]
    earlier = (len(finite_med) >= 2 and finite_med[-1][1] <= finite_med[0][1])
    verdict = SUPPORTED if share >= 0.75 else (PARTLY if share > 0 else NOT_SUPPORTED)
    finding = (f"ell = 2, chi = {chi:g}: " + "; ".join(rows) + f". {100 * share:.0f}% of the "
               "moduli above the softest have >= 80% of runs arrested (count unchanged over the "
               "last decade). A stiffer network " + ("arrests earlier" if earlier else
               "does not arrest earlier") + ".")
    if local is not None:
        ld = _sel(local, flux=flux)
        lt = np.asarray(ld["time"], float)
        la = strict_arrest(lt, np.asarray(_complete(ld, "droplet_count").transpose(..., "time"), float))
        finding += (f" For comparison, ell = 0: {100 * np.isfinite(la).mean():.0f}% of runs "
                    "arrested by the same criterion.")
    # the deciding number: the median arrest time at the paper's G = K = 0.01 (nearest modulus)
    i_ref = int(np.argmin(np.abs(np.log(G / 0.01))))
    value = float(med[i_ref])
    return Claim(key, title, paper, finding, verdict, value=value,
                 figure=f"fig8_nonlocal_coarsening_{flux}", quantity="t_arrest",
                 meaning=f"median arrest time (count unchanged over the last decade) at "
                         f"G = K = {_g(G[i_ref])}, chi = {chi:g}, in units of the model time")


def _lpatt_table(ds: xr.Dataset, flux: str = "A") -> tuple[NDArray, NDArray, NDArray]:
    """G, mean L_patt at t_end and its standard error (over realisations)."""
    mean, se, _ = final_values(ds, "pattern_length")
    mean, se = np.asarray(mean, float), np.asarray(se, float)
    keep = linearly_unstable(ds, flux)
    return np.asarray(ds["G"], float), np.where(keep, mean, np.nan), np.where(keep, se, np.nan)


def check_lpatt_stiffness(coarsening: xr.Dataset | None, flux: str = "A", chi: float = 3.0) -> Claim:
    """L_patt falls with stiffness, more weakly than the equilibrium G**(-1/2).

    Decides on the exponent of a power-law fit of the mean L_patt at t_end against G = K.
    """
    key, title = "lpatt_stiffness", "L_patt falls with stiffness, more weakly than G^(-1/2)"
    paper = ("Section 5, figure 8B: L_patt decreases with G = K, more weakly than the square-root "
             "law of equilibrium theories (Qiang 2024, Mannattil 2024).")
    if coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    G, m, se = _lpatt_table(ds, flux)
    a, da = _fit_power(G, m)
    if not np.isfinite(a):
        return Claim(key, title, paper, "fewer than two moduli with droplets", INCONCLUSIVE)
    err = da if np.isfinite(da) else 0.0
    falls = a + 2 * err < 0
    weaker = a > -0.5
    verdict = SUPPORTED if falls and weaker else (PARTLY if falls else NOT_SUPPORTED)
    rows = ", ".join(f"{_g(g)}: {v:.1f}" for g, v in zip(G, m) if np.isfinite(v))
    finding = (f"chi = {chi:g}: mean L_patt at t_end (G = K: L_patt) {rows}. Fitted "
               f"L_patt ~ G^a with a = {a:.2f}" + (f" +- {da:.2f}" if np.isfinite(da) else "")
               + f": L_patt {'falls' if falls else 'does not fall significantly'} with stiffness, "
               + ("more weakly than" if weaker else "at least as steeply as")
               + " the equilibrium exponent -1/2.")
    return Claim(key, title, paper, finding, verdict, value=a,
                 figure=f"fig8_nonlocal_coarsening_{flux}", quantity="a",
                 meaning=f"exponent of the fit L_patt ~ G^a at t_end, chi = {chi:g} "
                         "(equilibrium theory: -1/2)")


def check_lpatt_chi(coarsening: xr.Dataset | None, flux: str = "A") -> Claim:
    """Smaller chi gives a larger L_patt (at fixed G = K).

    Decides on the share of moduli at which the mean L_patt at t_end falls with chi.
    """
    key, title = "lpatt_chi", "Smaller chi gives a larger L_patt"
    paper = "Section 5, figure 8B: the same behaviour for every chi, smaller chi giving larger L_patt."
    if coarsening is None or "chi" not in coarsening.dims:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux)
    mean, _, _ = final_values(ds, "pattern_length")
    mean = mean.transpose("G", "chi")
    chis = np.asarray(ds["chi"], float)
    order = np.argsort(chis)
    ok, tested, rows = 0, 0, []
    masks = {float(c): linearly_unstable(ds.sel(chi=c), flux, float(c)) for c in chis}
    for i, G in enumerate(np.asarray(ds["G"], float)):
        v = np.array([float(mean.sel(G=G, chi=c)) if masks[float(c)][i] else np.nan
                      for c in chis[order]])
        fin = np.isfinite(v)
        if fin.sum() < 2:
            continue
        tested += 1
        good = bool(np.all(np.diff(v[fin]) < 0))
        ok += good
        rows.append(f"G = K = {_g(G)}: " + ", ".join(
            f"chi {c:g}: {x:.1f}" for c, x in zip(chis[order][fin], v[fin])))
    if not tested:
        return Claim(key, title, paper, "fewer than two chi with droplets at any G", INCONCLUSIVE)
    share = ok / tested
    verdict = SUPPORTED if share >= 0.75 else (PARTLY if share >= 0.5 else NOT_SUPPORTED)
    finding = (f"L_patt falls with chi at {ok} of {tested} moduli ({100 * share:.0f}%): "
               + "; ".join(rows) + ". Where no droplets form (chi below the patterned spinodal), "
               "the point is left out.")
    return Claim(key, title, paper, finding, verdict, value=share,
                 figure=f"fig8_nonlocal_coarsening_{flux}", quantity="moduli ordered in chi",
                 unit="%", meaning="share of the moduli G = K at which the mean L_patt at t_end "
                                   "falls with chi")


def check_kstar_patterned(flux: str = "A", ell: float = 2.0, phi_mean: float = 0.4,
                          G: Sequence[float] | None = None) -> Claim:
    """k* is finite on the patterned spinodal (and tends to 0 on the macroscopic one).

    Evaluates the most unstable wavenumber just inside the patterned spinodal of the model as
    simulated (linear stability of the given flux form).
    """
    from .. import stability as st

    key, title = f"kstar_patterned_{flux}", f"k* is finite on the patterned spinodal (flux {flux})"
    paper = ("Section 5, figure 5B: k* remains finite at the boundary of the patterned region "
             "(and vanishes on the macroscopic spinodal).")
    G = np.geomspace(1e-3, 0.3, 12) if G is None else np.asarray(G, float)
    base = Parameters(phi_mean=phi_mean, chi=3.0, ell=ell, flux=flux)
    ks_patt, ks_macro, Gs = [], [], []
    for g in G:
        p = base.replace(G=float(g), K=float(g))
        if not bool(st.has_patterned_spinodal(p)):
            continue
        chi_p = float(st.chi_spinodal_patterned(p))
        chi_m = float(st.chi_spinodal_macroscopic(p.replace(ell=0.0)))
        ks_patt.append(float(st.most_unstable_wavenumber(p.replace(chi=chi_p + 1e-9))[0]))
        ks_macro.append(float(st.most_unstable_wavenumber(p.replace(ell=0.0, chi=chi_m + 1e-9))[0]))
        Gs.append(float(g))
    if not Gs:
        return Claim(key, title, paper, "no patterned spinodal in the range of G = K examined",
                     INCONCLUSIVE)
    kmin = min(ks_patt)
    verdict = SUPPORTED if kmin > 1e-2 and max(ks_macro) < 1e-2 else NOT_SUPPORTED
    finding = (f"ell = {ell:g}, phi_mean = {phi_mean:g}: on the patterned spinodal k* ranges from "
               f"{kmin:.3f} to {max(ks_patt):.3f} for G = K from {_g(Gs[0])} to {_g(Gs[-1])} "
               f"(finite; 2 pi/k* from {2 * math.pi / max(ks_patt):.1f} to {2 * math.pi / kmin:.1f}), "
               f"whereas on the macroscopic spinodal (ell = 0) k* < {max(ks_macro):.1e} "
               "(-> 0). Exact linear stability: no scale dependence.")
    return Claim(key, title, paper, finding, verdict, value=kmin, figure=f"fig5_nonlocal_lsa_{flux}",
                 quantity="k*_min",
                 meaning="smallest most unstable wavenumber on the patterned spinodal (in units "
                         "of 1/sqrt(kappa); finite: > 0.01)")


def check_pattern_selection(pattern: xr.Dataset | None, coarsening: xr.Dataset | None,
                            flux: str = "A", chi: float = 3.0) -> Claim:
    """Are the arrested runs trapped in non-equilibrium patterned states?

    Compares the simulated mean L_patt at t_end with the equilibrium period lambda_eq and the
    band of linearly stable periods at each G = K computed by both.
    """
    key, title = "pattern_selection", "Runs are trapped in non-equilibrium patterned states"
    paper = ("Section 5: L_patt depends on G more weakly than equilibrium theory; the paper "
             "hypothesises that the simulations are trapped in non-equilibrium patterned states "
             "(finite size, periodic boundaries).")
    if pattern is None or coarsening is None:
        return _missing(key, title, paper)
    ds = _sel(coarsening, flux=flux, chi=chi)
    G, m, se = _lpatt_table(ds, flux)
    rows, inside, below = [], [], []
    for g, lp in zip(G, m):
        match = np.isclose(np.asarray(pattern["G"], float), g, rtol=1e-6)
        if not match.any() or not np.isfinite(lp):
            continue
        row = pattern.isel(G=int(np.argmax(match)))
        eq = float(row["period_eq"])
        lo, hi = float(row["band_lower"]), float(row["band_upper"])
        hi_open = bool(row["band_upper_open"])
        in_band = np.isfinite(lo) and lp >= lo and (lp <= hi or hi_open or not np.isfinite(hi))
        inside.append(bool(in_band))
        below.append(bool(lp < 0.8 * eq) if np.isfinite(eq) or math.isinf(eq) else False)
        rows.append(f"G = K = {_g(g)}: L_patt = {lp:.1f}, lambda_eq = "
                    + (f"{eq:.1f}" if np.isfinite(eq) else "none (inf)")
                    + f", stable band [{lo:.1f}, {hi:.1f}{'+' if hi_open else ''}], "
                    f"2 pi/k* = {float(row['fastest_wavelength']):.1f}")
    if not rows:
        return Claim(key, title, paper, "no common modulus of simulations and pattern data",
                     INCONCLUSIVE)
    n_in, n_below = sum(inside), sum(below)
    a_eq = float(pattern.attrs.get("period_eq_exponent", math.nan))
    a_sim, _ = _fit_power(G, m)
    if n_in >= 0.75 * len(rows) and n_below >= 0.75 * len(rows):
        verdict = SUPPORTED
        plain = ("The simulations arrest at periods that are linearly stable but shorter than the "
                 "equilibrium period: they are trapped in metastable (non-equilibrium) patterns, "
                 "as the paper hypothesises. Which period is reached is set by the early dynamics "
                 "(close to the spinodal length 2 pi/k*) and the stable band, not by lambda_eq.")
    elif n_below < 0.25 * len(rows):
        verdict = NOT_SUPPORTED
        plain = ("The simulated L_patt is close to (or above) lambda_eq: the runs reach "
                 "near-equilibrium patterns, so trapping is not needed to explain them.")
    else:
        verdict = INCONCLUSIVE
        plain = "The simulated periods are partly inside, partly outside the stable band."
    finding = ("; ".join(rows) + f". L_patt lies in the stable band at {n_in} of {len(rows)} "
               f"moduli and below 0.8 lambda_eq at {n_below}. Exponents: lambda_eq ~ G^{a_eq:.2f}, "
               f"simulated L_patt ~ G^{a_sim:.2f}. " + plain)
    return Claim(key, title, paper, finding, verdict, value=n_in / len(rows),
                 quantity="L_patt in the stable band", unit="%",
                 meaning="share of the moduli G = K at which the simulated mean L_patt lies in "
                         "the band of linearly stable periods",
                 figure=f"fig9_pattern_selection_{flux}")
