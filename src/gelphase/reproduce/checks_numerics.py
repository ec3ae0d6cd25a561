"""Claim checks of the numerics: L_patt against the domain size (L vs 2L) and the grid
(dx = 0.5 vs 0.25).
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from .claim import INCONCLUSIVE, NOT_SUPPORTED, PARTLY, SUPPORTED, Claim, _g, _missing
from .statistics import _sel, final_values

__all__ = ["check_domain_size", "check_resolution"]


def _compare(a: xr.Dataset, b: xr.Dataset, name: str, label_a: str, label_b: str,
             flux: str, chi: float = 3.0) -> tuple[list[str], list[bool], list[float]]:
    a, b = _sel(a, flux=flux, chi=chi), _sel(b, flux=flux, chi=chi)
    ma, sa, _ = final_values(a, name)
    mb, sb, _ = final_values(b, name)
    rows, ok, rel = [], [], []
    for G in np.asarray(b["G"], float):
        try:
            x, ex = float(ma.sel(G=G, method="nearest")), float(sa.sel(G=G, method="nearest"))
            if not np.isclose(float(ma.sel(G=G, method="nearest")["G"]), G):
                continue
        except KeyError:
            continue
        y, ey = float(mb.sel(G=G)), float(sb.sel(G=G))
        if not (np.isfinite(x) and np.isfinite(y)) or x == 0:
            continue
        r = (y - x) / x
        tol = max(2 * math.hypot(ex, ey), 0.05 * abs(x))
        rows.append(f"G = K = {_g(G)}: {x:.1f} +- {ex:.1f} ({label_a}) vs {y:.1f} +- {ey:.1f} "
                    f"({label_b}), {100 * r:+.0f}%")
        ok.append(abs(y - x) <= tol)
        rel.append(r)
    return rows, ok, rel


def check_domain_size(base: xr.Dataset | None, doubled: xr.Dataset | None, flux: str = "A",
                      chi: float = 3.0) -> Claim:
    """L_patt does not depend on the domain size (L against 2L).

    Consistent when the mean L_patt at t_end differs by less than twice the combined standard
    error (or 5%).
    """
    key, title = "domain_size", "L_patt does not depend on the domain size"
    paper = ("Section 5: 'the value of L_patt is robust to variations in the size of the "
             "simulation domain' (no numbers given).")
    if base is None or doubled is None:
        return _missing(key, title, paper)
    L1 = float(json.loads(base.attrs["sweep"])["grid"]["L"])
    L2 = float(json.loads(doubled.attrs["sweep"])["grid"]["L"])
    rows, ok, rel = _compare(_sel(base, chi=chi), doubled, "pattern_length", f"L = {L1:g}",
                             f"L = {L2:g}", flux)
    if not rows:
        return Claim(key, title, paper, "no common modulus with droplets", INCONCLUSIVE)
    verdict = SUPPORTED if all(ok) else (PARTLY if any(ok) else NOT_SUPPORTED)
    finding = ("Mean L_patt at t_end: " + "; ".join(rows) + ". "
               + ("Consistent within twice the standard error (or 5%)." if all(ok) else
                  "Not consistent within twice the standard error (or 5%) everywhere."))
    return Claim(key, title, paper, finding, verdict, value=float(max(np.abs(rel))),
                 quantity="largest change L -> 2L", unit="%",
                 meaning=f"largest relative difference of the mean L_patt at t_end between "
                         f"L = {L1:g} and L = {L2:g}")


def check_resolution(base: xr.Dataset | None, fine: xr.Dataset | None, flux: str = "A",
                     chi: float = 3.0) -> Claim:
    """Does the paper's grid (dx = 0.5) resolve the statistics it reports? (dx = 0.5 vs 0.25)

    Not a claim of the paper. Consistent when the droplet count and L_patt at t_end differ by
    less than twice the combined standard error (or 5%).
    """
    key, title = "resolution", "The paper's grid dx = 0.5 resolves its statistics"
    paper = "Not stated in the paper (it uses dx = 0.5 throughout without a convergence study)."
    if base is None or fine is None:
        return _missing(key, title, paper)
    dx1 = float(json.loads(base.attrs["sweep"])["grid"]["dx"])
    dx2 = float(json.loads(fine.attrs["sweep"])["grid"]["dx"])
    rows, ok, rel = [], [], []
    for name, label in (("droplet_count", "droplet count"), ("pattern_length", "L_patt")):
        r, o, e = _compare(_sel(base, chi=chi), fine, name, f"dx = {dx1:g}", f"dx = {dx2:g}", flux)
        rows += [f"{label}, {row}" for row in r]
        ok += o
        rel += e
    if not rows:
        return Claim(key, title, paper, "no common modulus with droplets", INCONCLUSIVE)
    verdict = SUPPORTED if all(ok) else (PARTLY if any(ok) else NOT_SUPPORTED)
    finding = ("At t_end: " + "; ".join(rows) + ". "
               + ("Differences within twice the standard error (or 5%): the grid resolves these "
                  "statistics." if all(ok) else "Some differences exceed twice the standard error "
                  "(and 5%): the statistics depend on the grid."))
    return Claim(key, title, paper, finding, verdict, value=float(max(np.abs(rel))),
                 quantity="largest change dx -> dx/2", unit="%",
                 meaning=f"largest relative difference of the droplet count or L_patt at t_end "
                         f"between dx = {dx1:g} and dx = {dx2:g}")
