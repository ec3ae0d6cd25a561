"""Steady periodic patterns: Newton solves, continuation, free energy and Bloch stability.

A *pattern* is a steady state of the semi-discrete model of :mod:`gelphase.discretisation` on
one period ``lambda`` of a periodic lattice of droplets: ``M y' = f(y) = 0`` with the mean
network fraction fixed at ``phi_mean``. The states built here are reflection-symmetric, so the
discrete flux vanishes everywhere: ``phi mu_x + sigma_x = 0`` (flux form A) or
``mu_x + sigma_x = 0`` (form B), to round-off. Everything is computed on the discretisation
gelphase simulates, so a long simulation on one period reaches the same state.

The package, one job per module (everything public is re-exported here):

* :mod:`~gelphase.patterns.model`: the model on one period (errors, energy consistency, local
  free energy and coexisting fractions, the discretisation of a period, resampling);
* :mod:`~gelphase.patterns.state`: :class:`PatternState`, the steady state on one period;
* :mod:`~gelphase.patterns.guesses`: start profiles (:func:`initial_guess`);
* :mod:`~gelphase.patterns.newton`: Newton on the bordered system (:func:`steady_state`);
* :mod:`~gelphase.patterns.bloch`: Bloch spectra and the stability of one pattern;
* :mod:`~gelphase.patterns.branches`: :class:`Branch`, :class:`Fold`, continuation parameters;
* :mod:`~gelphase.patterns.continuation`: pseudo-arclength continuation (:func:`continue_branch`);
* :mod:`~gelphase.patterns.remesh`: re-meshed continuation over wide period ranges
  (:func:`period_branch`);
* :mod:`~gelphase.patterns.march`: period scans by natural continuation (:func:`scan_periods`);
* :mod:`~gelphase.patterns.equilibrium`: free energy per length and the equilibrium period;
* :mod:`~gelphase.patterns.band`: the band of stable periods (:func:`stable_band`);
* :mod:`~gelphase.patterns.fits`: power-law fits;
* :mod:`~gelphase.patterns.selection`: the pattern-selection data against the stiffness
  (:func:`pattern_selection_data`);
* :mod:`~gelphase.patterns.scan`: one model over a range of periods, the computation behind
  ``gelphase pattern-scan`` (:func:`period_scan`).
"""

from __future__ import annotations

from .band import StableBand, stable_band
from .bloch import (
    BlochSpectrum,
    PatternStability,
    bloch_growth_rates,
    bloch_wavenumbers,
    pattern_stability,
)
from .branches import CONTINUATION_PARAMETERS, Branch, Fold
from .continuation import continue_branch
from .equilibrium import (
    EquilibriumPeriod,
    energy_per_length,
    equilibrium_period,
    equilibrium_period_scan,
)
from .fits import PowerLaw, fit_power_law
from .guesses import initial_guess
from .march import scan_periods
from .model import (
    PatternError,
    coexisting_fractions,
    homogeneous_energy_density,
    is_energy_consistent,
    make_discretisation,
)
from .newton import steady_state
from .remesh import period_branch
from .scan import period_scan
from .selection import PAPER_BASE, pattern_selection_data
from .state import PatternState

__all__ = [
    "PatternError",
    "PatternState",
    "Fold",
    "Branch",
    "BlochSpectrum",
    "PatternStability",
    "StableBand",
    "EquilibriumPeriod",
    "PowerLaw",
    "CONTINUATION_PARAMETERS",
    "is_energy_consistent",
    "coexisting_fractions",
    "make_discretisation",
    "homogeneous_energy_density",
    "initial_guess",
    "steady_state",
    "continue_branch",
    "period_branch",
    "scan_periods",
    "energy_per_length",
    "equilibrium_period",
    "bloch_wavenumbers",
    "bloch_growth_rates",
    "pattern_stability",
    "stable_band",
    "fit_power_law",
    "equilibrium_period_scan",
    "PAPER_BASE",
    "pattern_selection_data",
    "period_scan",
]
