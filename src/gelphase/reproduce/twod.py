r"""The 2D part of a reproduction (beyond the paper): the report's section on figure 11.

The sweep ``fig11_twod`` (:func:`gelphase.reproduce.sweeps.sweep_specs`) runs spinodal
decomposition from noise in square isotropic 2D cells at chi = 3 over ``ell``, ``phi_mean`` and
``G = K``; ``gelphase collate`` analyses every run with :func:`gelphase.twod.analysis.analyse`
(domains with periodic wrap, lab-frame structure factor, morphology, arrest). This module turns
the collated data into the report's statement:

* :func:`twod_table`: per point, the most frequent morphology at t_end (and how many
  realisations share it), the domain counts of both phases, the pattern length ``2 pi / k_peak`` (lab frame),
  the arrested fraction, and the 2D linear prediction (growth rate and ``2 pi / k*``,
  :mod:`gelphase.twod.stability` with the runs' couple modulus);
* :func:`twod_section`: the table and the plain statement of what 2D shows that 1D cannot,
  which points arrested and, given a collated 1D sweep at the same parameters, their length
  against the 1D ``L_patt``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from ..twod import stability as st2
from ..twod.analysis import MORPHOLOGIES, cell_sized
from ..twod.grid import RESOLVED_GRID_SCALE_FRACTION
from .report import ReportSection

__all__ = ["twod_table", "twod_section"]


def _points(ds: xr.Dataset) -> list[dict[str, Any]]:
    dims = [d for d in ("ell", "phi_mean", "G") if d in ds.dims]
    out = []
    for idx in np.ndindex(*(ds.sizes[d] for d in dims)):
        out.append({d: float(ds[d].values[i]) for d, i in zip(dims, idx)} | {"_index": dict(zip(dims, idx))})
    return out


def _linear(point: dict[str, Any], ds: xr.Dataset) -> tuple[float, float]:
    """Largest growth rate and 2 pi / k* (lab frame) of the homogeneous isotropic state."""
    params = {"phi_mean": point.get("phi_mean", 0.4), "chi": 3.0, "G": point.get("G", 0.01),
              "K": point.get("G", 0.01), "ell": point.get("ell", 2.0), "stress": "variational"}
    eta = float(ds.attrs.get("couple_modulus", 1.0))
    k_lab, s_max = st2.most_unstable_wavenumber(params, base=str(ds.attrs.get("base", "isotropic")),
                                               direction=1, frame="lab", couple_modulus=eta)
    k_lab, s_max = float(np.squeeze(k_lab)), float(np.squeeze(s_max))
    lam = 2 * math.pi / k_lab if s_max > 0 and k_lab > 0 else math.nan
    return s_max, lam


def twod_table(collated: xr.Dataset) -> list[dict[str, Any]]:
    """One row per sweep point: coordinates, morphology, counts, lengths, arrest, linear theory."""
    rows = []
    last = collated.isel(time=-1)
    for point in _points(collated):
        at = last.isel(point["_index"])
        code = int(at["morphology_mode"].values) if "morphology_mode" in at else -1
        kind = MORPHOLOGIES[code] if 0 <= code < len(MORPHOLOGIES) else "no data"
        s_max, lam = _linear(point, collated)
        rows.append({
            **{k: v for k, v in point.items() if k != "_index"},
            "morphology": kind,
            "fraction": float(at["morphology_fraction"].values) if "morphology_fraction" in at else math.nan,
            "domains": float(at["domain_count_mean"].values),
            "network_domains": float(at["network_domain_count_mean"].values)
            if "network_domain_count_mean" in at else math.nan,
            "length": float(at["peak_wavelength_mean"].values),
            "length_std": float(at["peak_wavelength_std"].values),
            "arrested": float(at["arrested_mean"].values) if "arrested_mean" in at else math.nan,
            "s_max": s_max, "fastest_wavelength": lam,
            "grid_scale": float(at["grid_scale_fraction_mean"].values)
            if "grid_scale_fraction_mean" in at else math.nan,
        })
    return rows


def _by_phi(separated: list[dict[str, Any]]) -> str:
    """Which morphologies the separated points of each phi_mean took, in words."""
    if not separated:
        return "No point had separated by t_end."
    seen: dict[float, set[str]] = {}
    for r in separated:
        seen.setdefault(r.get("phi_mean", math.nan), set()).add(r["morphology"])
    parts = [f"{' and '.join(sorted(k))} at phi_mean = {phi:g}" for phi, k in sorted(seen.items())]
    return "Here: " + "; ".join(parts) + "."


def _failures(collated: xr.Dataset) -> str:
    """How many runs failed, and where (a point without complete runs has no data)."""
    if "status" not in collated:
        return ""
    status = np.asarray(collated["status"].values)
    failed = int(np.sum(status == 2))
    if failed == 0:
        return f"All {status.size} runs reached t_end."
    where = []
    dims = [d for d in ("ell", "phi_mean", "G") if d in collated["status"].dims]
    for point in _points(collated):
        n = int(np.sum(np.asarray(collated["status"].isel(point["_index"]).values) == 2))
        if n:
            where.append(", ".join(f"{d} = {point[d]:g}" for d in dims) + f" ({n})")
    return (f"{failed} of {status.size} runs stopped before t_end and are left out of the "
            f"statistics: {'; '.join(where)}. Each run's file says when and why (its attribute "
            "`error`).")


def _resolution(separated: list[dict[str, Any]]) -> str:
    """Whether the reference grid resolves the separated patterns (their grid-scale share)."""
    shares = [r["grid_scale"] for r in separated if math.isfinite(r["grid_scale"])]
    if not shares:
        return ""
    worst = max(shares)
    text = (f"Resolution: the share of the swelling's variation at the grid scale (the outer third "
            f"of the wavenumbers) is {min(shares):.2g} to {worst:.2g} at t_end over the separated "
            "points. ")
    if worst <= RESOLVED_GRID_SCALE_FRACTION:
        return text + "The reference grid resolves these patterns."
    return text + (
        f"Above {RESOLVED_GRID_SCALE_FRACTION:g} the reference grid does not resolve the pattern: "
        "the solvent-rich phase is swollen J-fold, so it fills a large part of the lab cell but a "
        "thin part of the reference cell, one or two grid points wide (docs/twod.md, "
        "'Resolution'). Interface positions, lengths and domain counts of such runs are those of "
        "the grid, not converged values.")


def _one_d_length(one_d: xr.Dataset | None, row: dict[str, Any]) -> float:
    """The 1D pattern length ``L_patt`` at the last time of a collated 1D sweep at the row's
    phi_mean, ell and G and chi = 3 (NaN where the 1D sweep has no such point)."""
    if one_d is None or "pattern_length_mean" not in one_d:
        return math.nan
    from ..figures.morphology import _one_d_at

    point = {"chi": 3.0} | {k: row[k] for k in ("phi_mean", "ell") if k in row}
    try:
        at = _one_d_at(one_d, point)
    except ValueError:
        return math.nan
    if at is None or "G" not in at.dims:
        return math.nan
    near = np.isclose(at["G"].values.astype(float), float(row.get("G", math.nan)), rtol=1e-9, atol=0.0)
    if not near.any():
        return math.nan
    values = at["pattern_length_mean"].isel(G=int(np.flatnonzero(near)[0]))
    values = values.isel(time=-1) if "time" in values.dims else values
    return float(values.values)


def _arrest(separated: list[dict[str, Any]], one_d: xr.Dataset | None) -> str:
    """How many separated points arrested (every realisation's domain count unchanged to
    t_end), per ell; how many of them only because one domain of each phase was left (the cell's
    size); and the length of the others against the 1D L_patt at the same parameters."""
    if not separated:
        return ""
    arrested = [r for r in separated if r["arrested"] == 1.0]
    if not arrested:
        return ("Arrest: no separated point has arrested by t_end (a domain count changed within "
                "the last decade before t_end), so the morphologies are those of a separated, "
                "coarsening state.")
    held = [r for r in arrested if not cell_sized(r["domains"], r["network_domains"])]
    ells = sorted({r.get("ell", math.nan) for r in separated}, reverse=True)

    def per_ell(rows: list[dict[str, Any]], of: bool) -> str:
        parts = []
        for ell in ells:
            n = sum(r.get("ell", math.nan) == ell for r in rows)
            total = sum(r.get("ell", math.nan) == ell for r in separated)
            parts.append(f"ell = {ell:g}: {n}" + (f" of {total}" if of else ""))
        return "; ".join(parts)

    text = (f"Arrest: {len(arrested)} of {len(separated)} separated points arrested (the domain "
            f"counts of both phases of every realisation unchanged over the last decade before "
            f"t_end, as for figure 8): {per_ell(arrested, True)}.")
    if len(held) < len(arrested):
        text += (f" {len(arrested) - len(held)} of them had coarsened to one domain of each phase, "
                 "the size of the cell: their arrest is the cell's, not the network's. "
                 + (f"{len(held)} arrested with several domains: {per_ell(held, False)}." if held
                    else "None arrested with several domains."))
    ratios = [(r, r["length"] / _one_d_length(one_d, r)) for r in held]
    ratios = [(r, x) for r, x in ratios if math.isfinite(x)]
    if ratios:
        values = [x for _, x in ratios]
        where = sorted({", ".join(f"{k} = {r[k]:g}" for k in ("phi_mean", "ell") if k in r)
                        for r, _ in ratios})
        text += (f" The length of those arrested with several domains is {min(values):.2f} to "
                 f"{max(values):.2f} times the 1D L_patt at the same parameters ({len(values)} "
                 f"point{'s' if len(values) > 1 else ''} at {'; '.join(where)}).")
    return text


def _fmt(x: float, spec: str = ".3g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def twod_section(collated: xr.Dataset, one_d: xr.Dataset | None = None,
                 figure: str = "") -> ReportSection:
    """The report's section on the 2D runs: table and plain statement."""
    rows = twod_table(collated)
    t_end = float(collated["time"].values[-1])
    L = collated.attrs.get("L1", float("nan"))
    N = collated.attrs.get("N1", "?")
    for r in rows:
        if r["morphology"] in ("uniform", "no data"):
            r["length"] = r["length_std"] = r["arrested"] = math.nan
    table = [[_fmt(r.get("ell", math.nan), "g"), _fmt(r.get("phi_mean", math.nan), "g"),
              _fmt(r.get("G", math.nan), "g"), r["morphology"]
              + ("" if not math.isfinite(r["fraction"]) or r["fraction"] == 1 else f" ({r['fraction']:.0%})"),
              f"{_fmt(r['domains'], '.2g')} / {_fmt(r['network_domains'], '.2g')}",
              "-" if not math.isfinite(r["length"]) else f"{r['length']:.3g} ± {_fmt(r['length_std'], '.2g')}",
              _fmt(r["fastest_wavelength"]), _fmt(r["s_max"], ".2g"), _fmt(r["arrested"], ".0%"),
              _fmt(r["grid_scale"], ".2g")]
             for r in rows]
    kinds: dict[str, int] = {}
    for r in rows:
        kinds[r["morphology"]] = kinds.get(r["morphology"], 0) + 1
    summary = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items(), key=lambda kv: -kv[1]))
    separated = [r for r in rows if r["morphology"] not in ("uniform", "no data")]
    unstable = [r for r in rows if r["s_max"] > 0]
    grown = sum(r["morphology"] not in ("uniform", "no data") for r in unstable)
    stable_separated = sum(r["morphology"] not in ("uniform", "no data") for r in rows
                           if not r["s_max"] > 0)
    ratios = [r["length"] / r["fastest_wavelength"] for r in separated
              if math.isfinite(r["length"]) and math.isfinite(r["fastest_wavelength"])]
    paragraphs = [
        f"2D runs in a square, freely swollen (isotropic) periodic cell of {L:g} x {L:g} reference "
        f"units ({N} x {N} grid points), chi = 3, from noise to t = {t_end:g}, analysed at t_end "
        f"(gelphase.twod.analysis: domains of each phase with periodic wrap, percolation, the "
        f"lab-frame structure factor). Morphologies over the {len(rows)} points: {summary}.",
        "What 2D shows that 1D cannot. In 1D every separated state is a sequence of layers; in "
        "2D the same model chooses a topology: isolated domains of one phase in a percolating "
        "matrix of the other ('droplets': solvent-rich domains in the network; 'inverse "
        "droplets': network-rich domains in the solvent), both phases percolating "
        "('bicontinuous'), or stripes. " + _by_phi(separated),
        f"Linear stability in 2D: the homogeneous state is unstable at {len(unstable)} of "
        f"{len(rows)} points; {grown} of them had separated by t_end (the others grow too "
        f"slowly to separate from noise 1e-3 within t_end), and {stable_separated} of the "
        f"linearly stable points separated. "
        + (f"The 2D pattern length at t_end is {min(ratios):.2f} to {max(ratios):.2f} times the "
           f"fastest-growing wavelength 2 pi / k* of the 2D analysis." if ratios else ""),
        _arrest(separated, one_d),
        _failures(collated),
        _resolution(separated),
        "Limits: the cells hold a few pattern wavelengths only, and a length that reaches the "
        "cell's size is set by the cell.",
    ]
    return ReportSection(
        title="Two dimensions: morphology and pattern length (beyond the paper)",
        paragraphs=paragraphs,
        header=["ell", "phi_mean", "G = K", "morphology at t_end", "domains (solvent / network)",
                "L_patt 2D (lab)",
                "2 pi / k* (2D)", "s_max (2D)", "arrested", "grid-scale share"],
        rows=table, figure=figure)
