"""The model on one period, as the pattern solvers see it.

Owns what every other module of :mod:`gelphase.patterns` shares: :class:`PatternError`, the
default Newton tolerance, the test for models whose dynamics is a gradient flow
(:func:`is_energy_consistent`), the local free energy density and its coexisting fractions
(:func:`coexisting_fractions`), the discretisation of one period (:func:`make_discretisation`),
trigonometric resampling of periodic profiles and the term-size scale of relative residuals.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..discretisation import Discretisation
from ..grid import PeriodicGrid
from ..parameters import ParameterError, Parameters

__all__ = [
    "PatternError",
    "is_energy_consistent",
    "coexisting_fractions",
    "make_discretisation",
    "homogeneous_energy_density",
]

_DEFAULT_TOL = 1e-11


class PatternError(RuntimeError):
    """A steady pattern could not be computed (Newton failed, or the state left 0 < phi < 1)."""


def is_energy_consistent(params: Parameters) -> bool:
    """True if the simulated dynamics is a gradient flow of the free energy.

    That is a gradient-flow flux form (A) with local elasticity (``ell = 0``), with ``G = 0``
    (only the bulk part, whose non-local form is exactly variational) or with the variational
    stress law (:attr:`Parameters.is_gradient_flow`).
    """
    return params.is_gradient_flow


def _local_energy_density(phi: NDArray, params: Parameters) -> NDArray:
    """Free energy per lab volume of a homogeneous state with local elasticity (the law's W)."""
    from .. import physics

    J = params.phi0 / phi
    a = tuple(params.law_arguments)
    return physics.flory_huggins_density(phi, params.chi) + params.law.energy(J, np.log(J), a) / J


def coexisting_fractions(params: Parameters, *, elastic: bool = True) -> tuple[float, float] | None:
    """Coexisting network fractions (common tangent) of the local free energy density.

    Parameters
    ----------
    params : Parameters
        Model parameters (``phi_mean`` is not used).
    elastic : bool
        Include the local strain energy ``W(J)/J`` per lab volume (as for ``ell = 0``); without
        it the plain Flory-Huggins binodal is returned.

    Returns
    -------
    (float, float) or None
        ``(phi_low, phi_high)``, or None if the density has no common tangent (a single phase).
    """
    from scipy.optimize import brentq

    def f(phi):
        return (
            _local_energy_density(phi, params)
            if elastic
            else _local_energy_density(phi, params.replace(G=0.0, K=0.0))
        )

    def df(phi, h=1e-7):
        return (f(phi + h) - f(phi - h)) / (2.0 * h)

    # tangent construction by convex hull on a fine grid (inside the law's admissible set: the
    # density diverges at a strain-stiffening limit), then polish
    grid = np.linspace(1e-4, 1.0 - 1e-4, 4001)
    grid = grid[np.asarray(params.law.admissible(params.phi0 / grid, tuple(params.law_arguments)))]
    values = f(grid)
    hull = [0]
    for i in range(1, grid.size):
        while len(hull) >= 2:
            i0, i1 = hull[-2], hull[-1]
            cross = (grid[i1] - grid[i0]) * (values[i] - values[i0]) - (values[i1] - values[i0]) * (
                grid[i] - grid[i0]
            )
            if cross <= 0.0:
                hull.pop()
            else:
                break
        hull.append(i)
    gaps = np.diff(grid[hull])
    j = int(np.argmax(gaps))
    if gaps[j] < 10 * (grid[1] - grid[0]):
        return None
    a, b = float(grid[hull[j]]), float(grid[hull[j + 1]])
    # polish: equal slopes and the tangent condition
    for _ in range(30):
        slope = (f(b) - f(a)) / (b - a)
        try:
            a_new = brentq(lambda p: df(p) - slope, max(a - 0.05, float(grid[0]) + 1e-7),
                           min(a + 0.05, 0.5 * (a + b)))
            b_new = brentq(lambda p: df(p) - slope, max(0.5 * (a + b), b - 0.05), min(b + 0.05, 1 - 1e-6))
        except ValueError:
            break
        done = abs(a_new - a) + abs(b_new - b) < 1e-12
        a, b = a_new, b_new
        if done:
            break
    return a, b


def _points_of(params: Parameters, y: NDArray) -> int:
    return y.size // _n_fields(params)


def _n_fields(params: Parameters) -> int:
    treatment = params.treatment
    return 1 if treatment is None else 1 + len(treatment.fields)


def make_discretisation(params: Parameters, period: float, n_points: int) -> Discretisation:
    """Discretisation of one period with ``n_points`` points (``dx = period / n_points``)."""
    if not (period > 0 and math.isfinite(period)):
        raise ParameterError(f"period = {period!r} is out of range: the period must be > 0")
    return Discretisation(params, PeriodicGrid(float(period), float(period) / int(n_points)))


def homogeneous_energy_density(params: Parameters) -> float:
    """Free energy per unit length of the homogeneous state ``phi = phi_mean``."""
    return float(_local_energy_density(np.array(params.phi_mean), params))


def _resample_periodic(phi: NDArray, n: int, shift: float = 0.0) -> NDArray:
    """Trigonometric interpolation of a periodic sample onto ``n`` equispaced points.

    ``shift`` (a fraction of the period) moves the profile: the result samples
    ``phi(x - shift * lambda)``.
    """
    phi = np.asarray(phi, dtype=float)
    m = phi.size
    if m == n and shift == 0.0:
        return phi.copy()
    c = np.fft.rfft(phi) / m
    if shift != 0.0:
        c = c * np.exp(-2j * np.pi * np.arange(c.size) * shift)
    out = np.zeros(n // 2 + 1, dtype=complex)
    k = min(c.size, out.size)
    out[:k] = c[:k]
    if m % 2 == 0 and k == c.size and n > m:
        out[k - 1] *= 0.5  # split the Nyquist mode of the coarse sample
    if n % 2 == 0 and k == out.size and n < m:
        out[-1] = out[-1].real * 2.0 if m > n else out[-1]
    res = np.fft.irfft(out * n, n)
    # linear fallback keeps the range (Gibbs oscillations could leave (0, 1))
    if res.min() <= 0.0 or res.max() >= 1.0:
        xs = np.arange(m + 1) / m
        res = np.interp((np.arange(n) / n - shift) % 1.0, xs, np.append(phi, phi[0]))
    return res


def _row_scale(J: sp.spmatrix, z: NDArray, r: NDArray) -> NDArray:
    """Magnitude of the terms summed in each row (``|J| |z|``), for relative residuals."""
    return abs(J) @ np.abs(z) + np.abs(r) + 1e-300
