"""Reproduce the paper's figures 2-8, a pattern-selection figure (9) and a report of its claims.

Paulin, Qiang & Zwicker (2025), "Dynamics of phase separation in non-local elastic networks".

Each simulated figure is backed by one or more *sweeps* (:mod:`gelphase.ensembles`), stored
under ``DIR/data/<scale>/<sweep>``; finished runs are never recomputed, so a second call only
re-draws the figures and re-writes the report. Figures 2, 3 and 5 (linear stability) are
computed directly (:mod:`gelphase.figures.stability`); figure 9 from
:func:`gelphase.patterns.selection.pattern_selection_data` (cached as
``DIR/fig9_pattern_selection_<flux>.nc``) together with the simulated L_patt.

The claim checks (``check_*``) take collated datasets (dims ``flux``, axis dims,
``realisation``, ``time``) and return :class:`Claim` objects; :func:`write_report` turns them
into ``report.md`` and ``report.html``.

The package, one job per module (everything public is re-exported here):

* :mod:`~gelphase.reproduce.scales`: :class:`Scale` and :data:`SCALES`;
* :mod:`~gelphase.reproduce.sweeps`: the sweeps each figure needs (:func:`sweep_specs`,
  :func:`sweeps_for`);
* :mod:`~gelphase.reproduce.cost`: the cost model (:func:`run_cost`, :func:`estimate_cost`);
* :mod:`~gelphase.reproduce.running`: running, collating and loading sweeps;
* :mod:`~gelphase.reproduce.statistics`: statistics of collated sweeps for the checks;
* :mod:`~gelphase.reproduce.points`: the full parameters at each point of a collated sweep and
  which points are linearly unstable (:func:`linearly_unstable`);
* :mod:`~gelphase.reproduce.claim`: :class:`Claim` and the verdict words;
* :mod:`~gelphase.reproduce.checks_local`, :mod:`~gelphase.reproduce.checks_nonlocal`,
  :mod:`~gelphase.reproduce.checks_numerics`: the claim checks;
* :mod:`~gelphase.reproduce.claims`: :func:`evaluate_claims`;
* :mod:`~gelphase.reproduce.report`: :func:`write_report`;
* :mod:`~gelphase.reproduce.slice`: the report section of a slice of figure 8 (scale
  ``paper-slice``), :func:`~gelphase.reproduce.slice.slice_section`;
* :mod:`~gelphase.reproduce.driver`: :func:`reproduce`.
"""

from __future__ import annotations

from .checks_local import check_flux_forms, check_local_coarsening, check_local_stiffness
from .checks_nonlocal import (
    check_kstar_patterned,
    check_lpatt_chi,
    check_lpatt_stiffness,
    check_nonlocal_arrest,
    check_pattern_selection,
)
from .checks_numerics import check_domain_size, check_resolution
from .claim import INCONCLUSIVE, NOT_COMPUTED, NOT_SUPPORTED, PARTLY, SUPPORTED, Claim
from .claims import evaluate_claims
from .cost import (
    B1_SECONDS,
    G_EXPONENT,
    P1_SECONDS,
    T_EXPONENT,
    CostEstimate,
    estimate_cost,
    format_estimate,
    run_cost,
)
from .driver import reproduce
from .points import linearly_unstable, point_parameters
from .report import write_report
from .running import load_collated, load_runs, run_sweeps
from .scales import SCALES, Scale
from .statistics import droplet_onset_time, final_values, onset_time, strict_arrest
from .sweeps import ALL_FIGURES, FIGURE_SWEEPS, ROOT_SEED, sweep_specs, sweeps_for

__all__ = [
    "Scale",
    "SCALES",
    "ALL_FIGURES",
    "Claim",
    "sweep_specs",
    "sweeps_for",
    "estimate_cost",
    "format_estimate",
    "run_sweeps",
    "load_collated",
    "load_runs",
    "final_values",
    "check_local_coarsening",
    "check_local_stiffness",
    "check_nonlocal_arrest",
    "check_lpatt_stiffness",
    "check_lpatt_chi",
    "check_kstar_patterned",
    "check_domain_size",
    "check_resolution",
    "check_flux_forms",
    "check_pattern_selection",
    "evaluate_claims",
    "write_report",
    "reproduce",
    # further public names
    "ROOT_SEED",
    "FIGURE_SWEEPS",
    "SUPPORTED",
    "PARTLY",
    "NOT_SUPPORTED",
    "INCONCLUSIVE",
    "NOT_COMPUTED",
    "B1_SECONDS",
    "T_EXPONENT",
    "P1_SECONDS",
    "G_EXPONENT",
    "CostEstimate",
    "run_cost",
    "strict_arrest",
    "onset_time",
    "droplet_onset_time",
    "linearly_unstable",
    "point_parameters",
]
