"""gelphase in two dimensions: the model on a periodic Lagrangian reference cell (plane strain).

This package holds the two-dimensional model derived in ``docs/model2d.md``: a network that
deforms as ``x = Fbar X + u(X, t)`` on a periodic reference cell with a prescribed mean
deformation gradient ``Fbar``, the Flory-Huggins and gradient energy of the mixture in the current
frame, the variational non-local network energy of a law plug-in (neo-Hookean, Gent), and the
poroelastic dynamics from Onsager's principle (Darcy friction, incompressible mixture, mechanical
equilibrium at every instant), which reduces exactly to the 1D model with flux form A.

Modules
-------
``model``
    the base states (``"isotropic"``: ``Fbar = sqrt(J) I``; ``"confined"``: ``Fbar = diag(J, 1)``,
    the 1D setting), reference axes and the parameter rules of the 2D model (flux form ``"A"``,
    stress ``"variational"``, a law with a 2D form).
``stability``
    growth rates of the homogeneous states for any reference wavevector, instability cases,
    most unstable wavenumbers, bands and spinodals.

``grid``, ``discretisation``, ``krylov``, ``integrator``
    the reference grid, the pseudo-spectral semi-discrete model and its Newton-Krylov NDF
    integrator.
``local``
    a local (P1 finite-element) semi-discrete model on the triangulated reference grid whose
    Newton matrix is sparse (``docs/model2d.md`` section 11), run with GMRES preconditioned by
    sparse LU factorisations of that matrix (``simulate(..., scheme="local")``).
``schemes``
    the registry of the 2D discretisations (``"spectral"``, ``"local"``) and the interface
    each provides.
``simulation``, ``observers``, ``output``
    2D runs (:func:`simulate`, :class:`Simulation2D`): initial state, observers, streaming
    netCDF output, checkpoints and resume (``docs/twod.md``).
``analysis``
    observables of 2D fields: domains on the periodic grid, percolation, Euler characteristic,
    lab-frame structure factor and anisotropy, the morphology classifier and :func:`analyse`
    of a run over time.
"""

from .model import BASE_STATES, mean_deformation, principal_stretches, resolve_parameters
from .stability import growth_rate, growth_rate_wavevector, summary

from .simulation import Simulation2D, simulate  # noqa: E402
from .analysis import (  # noqa: E402
    CONNECTIVITIES, DROPLET_FILL, MORPHOLOGIES, PHASES, STRIPE_ANISOTROPY, Anisotropy, Domain,
    Morphology, PeriodicLabels, PhaseTopology, analyse, anisotropy, classify, default_threshold,
    domain_areas, domain_count, domain_radii, euler_characteristic, find_domains, grid_spacings,
    label_periodic, mean_stretches, peak_wavelength, peak_wavenumber, phase_mask, phase_topology,
    radial_structure_factor, structure_factor,
)

__all__ = [
    "simulate", "Simulation2D",
    "BASE_STATES", "mean_deformation", "principal_stretches", "resolve_parameters",
    "growth_rate", "growth_rate_wavevector", "summary",
    "CONNECTIVITIES", "DROPLET_FILL", "MORPHOLOGIES", "PHASES", "STRIPE_ANISOTROPY",
    "Anisotropy", "Domain", "Morphology", "PeriodicLabels", "PhaseTopology",
    "analyse", "anisotropy", "classify", "default_threshold", "domain_areas", "domain_count",
    "domain_radii", "euler_characteristic", "find_domains", "grid_spacings", "label_periodic",
    "mean_stretches", "peak_wavelength", "peak_wavenumber", "phase_mask", "phase_topology",
    "radial_structure_factor", "structure_factor",
]
