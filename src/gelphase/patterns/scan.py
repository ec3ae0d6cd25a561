"""One model over a range of periods: :func:`period_scan`, behind ``gelphase pattern-scan``.

The one-droplet pattern at each period of a table with its energy and Bloch stability, the stable
band of periods, the folds of the branch through the range (pseudo-arclength continuation) and,
for energy-consistent models with an interior minimum of the energy per length in the range, the
equilibrium period.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..parameters import Parameters
from .band import stable_band
from .equilibrium import equilibrium_period
from .model import PatternError, is_energy_consistent
from .remesh import period_branch

__all__ = ["period_scan"]


def period_scan(params: Parameters, periods: ArrayLike, *, dx: float = 0.5, n_q: int = 8,
                tol: float = 1e-9, branch: bool = True) -> dict[str, Any]:
    """The one-droplet pattern of ``params`` at each of ``periods``, and what the range holds.

    Returns
    -------
    dict
        ``band`` (:class:`~gelphase.patterns.band.StableBand` over ``periods``), ``table`` (one
        row per period: ``period``, ``found`` and, if found, ``n_points``, ``dx``,
        ``energy_density``, ``amplitude``, ``phi_min``, ``phi_max``, ``residual``,
        ``max_growth``, ``stable``), ``folds`` (distinct fold periods of the branch, if
        ``branch``), ``equilibrium`` (an :class:`~gelphase.patterns.equilibrium.EquilibriumPeriod`
        or None) and ``branch_end_reason`` (None without ``branch``).
    """
    lam = np.asarray(periods, dtype=float)
    band = stable_band(params, lam, dx=dx, n_q=n_q, tol=tol, refine=6)
    samples = {float(p): (s, g, ok) for p, s, g, ok in
               zip(band.periods, band.states, band.max_growth, band.stable)}
    table = []
    for p in lam:
        state, growth, ok = samples[float(p)]
        row: dict[str, Any] = {"period": float(p), "found": state is not None}
        if state is not None:
            row.update(n_points=state.n_points, dx=state.dx, energy_density=state.energy_density,
                       amplitude=state.amplitude, phi_min=state.phi_min, phi_max=state.phi_max,
                       residual=state.residual, max_growth=float(growth), stable=bool(ok))
        table.append(row)
    result: dict[str, Any] = {"band": band, "table": table, "folds": [], "equilibrium": None,
                              "branch_end_reason": None}
    if branch:
        try:
            br = period_branch(params, (float(lam.min()), float(lam.max())), dx=dx)
            folds: list[float] = []
            for f in br.folds:  # a branch may pass the same fold twice (e.g. on a closed loop)
                if all(abs(f.value - v) > 1e-6 * abs(v) for v in folds):
                    folds.append(float(f.value))
            result["folds"] = folds
            result["branch_end_reason"] = br.end_reason
        except PatternError as exc:
            result["branch_end_reason"] = str(exc)
    if is_energy_consistent(params):
        found = [(r["energy_density"], r["period"]) for r in table if r["found"]]
        if len(found) >= 3:
            k = int(np.argmin([e for e, _ in found]))
            if 0 < k < len(found) - 1:
                start = samples[found[k][1]][0]
                eq = equilibrium_period(params, dx=dx, start=start,
                                           bounds=(float(lam.min()), float(lam.max())))
                result["equilibrium"] = eq if eq.found else None
    return result
