"""Every claim check on the data of a reproduction (:func:`evaluate_claims`), with the notes on
what each scale cannot show.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from .checks_local import check_flux_forms, check_local_coarsening, check_local_stiffness
from .checks_nonlocal import (
    check_kstar_patterned,
    check_lpatt_chi,
    check_lpatt_stiffness,
    check_nonlocal_arrest,
    check_pattern_selection,
)
from .checks_numerics import check_domain_size, check_resolution
from .claim import Claim

__all__ = ["evaluate_claims"]


_SCALE_NOTES: dict[str, dict[str, str]] = {
    "demo": {
        "local_coarsening": "t_end = 1e6 on L = 1000 (paper: 1e8 on 1e4): only the early coarsening is seen.",
        "local_stiffness": "3 realisations: the ordering of the counts is indicative only.",
        "nonlocal_arrest": "t_end = 1e6: soft networks have not had time to arrest.",
        "lpatt_stiffness": "few moduli, 3 realisations, L = 500: the exponent is indicative only.",
        "lpatt_chi": "3 realisations per point: indicative only.",
        "domain_size": "3 realisations at L = 500 and 1000: only large differences would show.",
        "resolution": "3 realisations: only large differences would show.",
        "flux_forms": "one run per form; linear stability decides independently of scale.",
        "pattern_selection": "pattern data on a coarse grid (dx = 1) at few moduli: indicative only.",
    },
    "medium": {
        "local_coarsening": "t_end = 1e7 on L = 2000 (paper: 1e8 on 1e4).",
        "nonlocal_arrest": "t_end = 1e7: the softest networks may still coarsen.",
        "lpatt_stiffness": "8 realisations per point on L = 2000.",
        "domain_size": "8 realisations per point: differences below ~10% are not resolved.",
        "resolution": "8 realisations per point: differences below ~10% are not resolved.",
    },
}


def evaluate_claims(data: Mapping[str, Any], flux: Sequence[str] = ("A",),
                    scale: str = "") -> list[Claim]:
    """Every claim check on the data of a reproduction.

    Parameters
    ----------
    data : mapping
        Collated sweeps by sweep name (``fig4_counts``, ``fig8_coarsening``, ...), plus
        ``"fig4_kymographs_runs"`` (from :func:`load_runs`) and ``"pattern_<flux>"``
        (pattern-selection datasets); missing entries give claims marked ``not computed``.
    flux : sequence of str
        Flux forms to evaluate (each claim once per form, the forms' comparison once).
    scale : str
        Scale name, for the notes on the limits of the evidence.
    """
    get = data.get
    claims: list[Claim] = []
    for f in flux:
        suffix = "" if len(flux) == 1 else f" (flux {f})"
        batch = [
            check_local_coarsening(get("fig4_counts"), f),
            check_local_stiffness(get("fig4_counts"), f),
            check_nonlocal_arrest(get("fig8_coarsening"), f, local=get("fig4_counts")),
            check_lpatt_stiffness(get("fig8_coarsening"), f),
            check_lpatt_chi(get("fig8_coarsening"), f),
            check_kstar_patterned(f),
            check_domain_size(get("fig8_coarsening"), get("check_domain_size"), f),
            check_resolution(get("fig8_coarsening"), get("check_resolution"), f),
            check_pattern_selection(get(f"pattern_{f}"), get("fig8_coarsening"), f),
        ]
        for c in batch:
            if not c.key.startswith("kstar"):
                c.title += suffix
        claims += batch
    claims.insert(2, check_flux_forms(get("fig4_kymographs_runs")))
    notes = _SCALE_NOTES.get(scale, {})
    for c in claims:
        base_key = c.key.split("_A")[0].split("_B")[0] if c.key.startswith("kstar") else c.key
        c.note = c.note or notes.get(base_key, "")
    return claims
