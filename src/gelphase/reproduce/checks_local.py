"""Claim checks of local elasticity (figure 4, ell = 0): coarsening does not stop, stiffness
and the droplet count, and which flux form lets the stiff network phase separate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from ..parameters import Parameters
from .claim import INCONCLUSIVE, NOT_SUPPORTED, PARTLY, SUPPORTED, Claim, _g, _missing
from .statistics import (_complete, _sel, _time_index, droplet_onset_time, final_values, onset_time,
                         strict_arrest)

__all__ = ["check_local_coarsening", "check_local_stiffness", "check_flux_forms"]


def check_local_coarsening(counts: xr.Dataset | None, flux: str = "A") -> Claim:
    """Local elasticity cannot stop coarsening: the droplet count still falls at t_end.

    Decides on the ensemble-mean droplet count over the last decade before t_end (relative
    drop), and on the fraction of runs arrested (unchanged count over that decade).
    """
    key, title = "local_coarsening", "Local elasticity cannot stop coarsening"
    paper = ("Section 4, figure 4B: with ell = 0 the droplets keep coarsening (towards a single "
             "domain); the count is still falling at the end of the simulations.")
    if counts is None:
        return _missing(key, title, paper)
    ds = _sel(counts, flux=flux)
    times = np.asarray(ds["time"], float)
    i1 = _time_index(times, times[-1] / 10)
    n = _complete(ds, "droplet_count")
    rows, drops, arrested_frac = [], [], []
    for G in np.asarray(ds["G"], float):
        d = n.sel(G=G)
        c0 = float(d.isel(time=i1).mean(skipna=True))
        c1 = float(d.isel(time=-1).mean(skipna=True))
        arr = strict_arrest(times, np.asarray(d.transpose("realisation", "time"), float))
        valid = np.isfinite(np.asarray(d.isel(time=-1), float))
        frac = float(np.isfinite(arr[valid]).mean()) if valid.any() else math.nan
        if not (np.isfinite(c0) and c0 > 0):
            continue
        drop = (c0 - c1) / c0
        drops.append(drop)
        arrested_frac.append(frac)
        rows.append(f"G = K = {_g(G)}: {c0:.1f} -> {c1:.1f} droplets from t = {times[i1]:.3g} "
                    f"to {times[-1]:.3g} ({100 * drop:.0f}% fewer), {100 * frac:.0f}% of runs "
                    "unchanged over that decade")
    if not drops:
        return Claim(key, title, paper, "no droplets formed", INCONCLUSIVE)
    falling = [d > 0.02 and f < 0.5 for d, f in zip(drops, arrested_frac)]
    verdict = SUPPORTED if all(falling) else (PARTLY if any(falling) else NOT_SUPPORTED)
    finding = ("The mean droplet count is " + ("still falling" if all(falling) else
               "not falling everywhere") + " over the last decade: " + "; ".join(rows) + ".")
    return Claim(key, title, paper, finding, verdict, value=float(min(drops)),
                 figure=f"fig4_local_coarsening_{flux}", quantity="count drop", unit="%",
                 meaning="fall of the mean droplet count over the last decade before t_end, "
                         "smallest over G = K")


def check_local_stiffness(counts: xr.Dataset | None, flux: str = "A") -> Claim:
    """A stiffer local network gives fewer droplets and a later onset of phase separation.

    Decides on the mean droplet count at t_end (must fall with G = K) and on the median onset
    time, the first output with a droplet (:func:`droplet_onset_time`, must rise with G = K);
    the onset by the free energy (:func:`onset_time`) is reported beside it.
    """
    key, title = "local_stiffness", "A stiffer network gives fewer droplets and a later onset"
    paper = ("Section 4, figure 4B: fewer droplets for stiffer networks, the onset of phase "
             "separation slightly delayed, the coarsening rate insensitive to stiffness.")
    if counts is None:
        return _missing(key, title, paper)
    ds = _sel(counts, flux=flux)
    G = np.asarray(ds["G"], float)
    order = np.argsort(G)
    mean, se, _ = final_values(ds, "droplet_count")
    m = np.asarray(mean, float)[order]
    times = np.asarray(ds["time"], float)
    F = _complete(ds, "free_energy").transpose("G", "realisation", "time")
    N = _complete(ds, "droplet_count").transpose("G", "realisation", "time")

    def median(onsets):
        with np.errstate(invalid="ignore"):
            return np.array([np.nanmedian(np.where(np.isfinite(o), o, np.nan))
                             if np.isfinite(o).any() else math.inf for o in onsets])[order]

    onset = median(droplet_onset_time(times, np.asarray(N, float)))
    onset_F = median(onset_time(times, np.asarray(F, float)))
    fewer = bool(np.all(np.diff(m) < 0))
    later = bool(np.all(np.diff(onset) >= 0) and onset[-1] > onset[0])
    verdict = SUPPORTED if fewer and later else (PARTLY if fewer or later else NOT_SUPPORTED)
    rows = [f"G = K = {_g(g)}: {mm:.1f} +- {float(s):.1f} droplets at t_end, first droplet at "
            f"t ~ {o:.3g} (F half-way at t ~ {oF:.3g})"
            for g, mm, s, o, oF in zip(G[order], m, np.asarray(se, float)[order], onset, onset_F)]
    finding = ("; ".join(rows) + ". Droplet count " + ("falls" if fewer else "does not fall")
               + " monotonically with stiffness; onset " + ("is later" if later else
               "is not later") + " for stiffer networks (onset: median time of the first "
               "droplet, a phase-separated domain).")
    ratio = m[-1] / m[0] if m[0] > 0 else math.nan
    return Claim(key, title, paper, finding, verdict, value=float(ratio),
                 figure=f"fig4_local_coarsening_{flux}", quantity="N_stiff / N_soft",
                 meaning=f"mean droplet count at t_end for G = K = {_g(G[order][-1])} over that "
                         f"for G = K = {_g(G[order][0])} (< 1: fewer droplets when stiffer)")


def check_flux_forms(kymographs: Sequence[tuple[Mapping[str, Any], xr.Dataset]] | None,
                     G: float = 0.035) -> Claim:
    """The stiff local network of figure 4A (G = K = 0.035) phase separates — under which flux form?

    Decides on linear stability (largest growth rate) and on the simulated amplitude of phi
    (max - min) at t_end, for flux forms A and B.
    """
    from .. import stability as st

    key, title = "flux_forms", f"The stiff network (G = K = {G:g}, ell = 0) phase separates"
    paper = ("Figure 4A (bottom): the stiff network phase separates. The paper's dispersion "
             "relation is that of flux form B; the flux it writes (eq. jDef) is form A.")
    rows, amp = [], {}
    for flux in ("A", "B"):
        p = Parameters(phi_mean=0.4, chi=2.5, G=G, K=G, ell=0.0, flux=flux)
        s = float(st.most_unstable_wavenumber(p)[1])
        text = f"form {flux}: s_max = {s:.2e} ({'unstable' if s > 0 else 'linearly stable'})"
        for coords, run in kymographs or ():
            if coords.get("flux") == flux and np.isclose(float(coords.get("G", -1)), G):
                phi = np.asarray(run["phi"].isel(time=-1), float)
                amp[flux] = float(np.nanmax(phi) - np.nanmin(phi))
                text += (f", simulated amplitude max phi - min phi = {amp[flux]:.3g} at "
                         f"t = {float(run['time'][-1]):.3g}, {int(run['droplet_count'][-1])} droplets")
        rows.append(text)
    if set(amp) != {"A", "B"}:
        verdict, value = INCONCLUSIVE, math.nan
        rows.append("(simulations not available)")
    else:
        sep = {f: a > 0.1 for f, a in amp.items()}
        verdict = SUPPORTED if sep["A"] else (PARTLY if sep["B"] else NOT_SUPPORTED)
        value = amp["A"]
    finding = ("; ".join(rows) + ". The flux forms disagree: the stiff case separates only where "
               "the model is linearly unstable. Figure 4 shows both forms.")
    if verdict == PARTLY:
        finding += (" The claim holds for form B (the paper's dispersion relation), not for form A "
                    "(the flux the paper writes).")
    return Claim(key, title, paper, finding, verdict, value=value, figure="fig4_local_coarsening_A",
                 quantity="amplitude A",
                 meaning=f"max phi - min phi at t_end of the run with G = K = {G:g}, flux form A "
                         "(> 0.1: phase separated)")
