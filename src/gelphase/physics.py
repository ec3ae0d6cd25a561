"""Continuous constitutive formulas of the model (paper, section 2).

Every function works element-wise on numpy arrays (or floats). Equation labels refer to
the paper: Paulin, Qiang & Zwicker (2025), "Dynamics of phase separation in non-local
elastic networks". All quantities are non-dimensional (see :mod:`gelphase.parameters`).

The elastic formulas here are the neo-Hookean law's (the paper's), kept as conveniences with
explicit ``G, K`` arguments; every law, this one included, is defined in ``model/laws/`` and the
functions below evaluate :class:`~gelphase.model.laws.neo_hookean.NeoHookean`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model.fluxes.form_a import FluxA
from .model.laws.neo_hookean import NeoHookean

__all__ = [
    "flory_huggins_density",
    "flory_huggins_derivative",
    "chemical_potential",
    "swelling",
    "strain_energy",
    "local_stress",
    "strain_energy_curvature",
    "elastic_pressure",
    "smoothed_stress_source",
    "star_stress",
    "mobility",
]


def flory_huggins_density(phi: ArrayLike, chi: float) -> NDArray:
    """Bulk Flory-Huggins free energy density (paper, eq. for f_0 without gradient term).

    ``f(phi) = phi log phi + (1 - phi) log(1 - phi) + chi phi (1 - phi)``
    """
    phi = np.asarray(phi, dtype=float)
    return phi * np.log(phi) + (1.0 - phi) * np.log1p(-phi) + chi * phi * (1.0 - phi)


def flory_huggins_derivative(phi: ArrayLike, chi: float) -> NDArray:
    """``f'(phi) = log phi - log(1 - phi) + chi (1 - 2 phi)``."""
    phi = np.asarray(phi, dtype=float)
    return np.log(phi) - np.log1p(-phi) + chi * (1.0 - 2.0 * phi)


def chemical_potential(phi: ArrayLike, phi_xx: ArrayLike, chi: float) -> NDArray:
    """Exchange chemical potential mu = -delta F / delta phi (paper, eq. chempot).

    ``mu = log(1 - phi) - log(phi) - chi (1 - 2 phi) + phi_xx``
    """
    return -flory_huggins_derivative(phi, chi) + np.asarray(phi_xx, dtype=float)


def swelling(phi: ArrayLike, phi0: float = 1.0) -> NDArray:
    """Local swelling (deformation) J = phi0 / phi (paper, section 2.1)."""
    return phi0 / np.asarray(phi, dtype=float)


def strain_energy(J: ArrayLike, G: float, K: float) -> NDArray:
    """Compressible neo-Hookean strain energy per reference volume (paper, eq. for W_el).

    ``W(J) = G/2 (J^2 - 1 - 2 log J) + K/2 (J - 1)^2``
    """
    J = np.asarray(J, dtype=float)
    return NeoHookean.energy(J, np.log(J), (G, K))


def local_stress(J: ArrayLike, G: float, K: float) -> NDArray:
    """Local neo-Hookean Cauchy stress sigma = W'(J) (paper, section 2.4, xi = 0 limit).

    ``sigma = G (J - 1/J) + K (J - 1)``
    """
    J = np.asarray(J, dtype=float)
    return NeoHookean.stress(J, (G, K))


def strain_energy_curvature(J: ArrayLike, G: float, K: float) -> NDArray:
    """``W''(J) = G (1 + 1/J^2) + K``, the incremental stiffness of the local law."""
    J = np.asarray(J, dtype=float)
    return NeoHookean.stiffness(J, (G, K))


def elastic_pressure(J: ArrayLike, G: float, K: float, phi0: float = 1.0) -> NDArray:
    """Elastic contribution to the exchange potential, p = d[W(J) phi/phi0]/d phi.

    ``p = (W(J) - J W'(J)) / phi0``. It satisfies ``sigma_x = -phi p_x`` for the local law,
    so that ``phi mu_x + sigma_x = phi (mu - p)_x`` (used by the energy-consistent
    discretisation of flux form A with local elasticity).
    """
    J = np.asarray(J, dtype=float)
    return (strain_energy(J, G, K) - J * local_stress(J, G, K)) / phi0


def smoothed_stress_source(J: ArrayLike, G: float, K: float) -> NDArray:
    """Right-hand side of the sigma' equation (paper, eq. sigPrimeEq): ``G J + K (J - 1)``."""
    J = np.asarray(J, dtype=float)
    return G * J + K * (J - 1.0)


def star_stress(J_smoothed: ArrayLike, G: float) -> NDArray:
    """sigma* = G / J~ with J~ = g * J the kernel-smoothed swelling (paper, eq. sigStarEq)."""
    return G / np.asarray(J_smoothed, dtype=float)


def mobility(phi: ArrayLike) -> NDArray:
    """Solvent mobility Lambda(phi) / Lambda = (1 - phi) phi (paper, section 2.5)."""
    phi = np.asarray(phi, dtype=float)
    return FluxA.mobility(phi)
