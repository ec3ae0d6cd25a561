"""The semi-discrete residual written a second time, with numpy array operations.

An independent implementation of the stencil of :mod:`gelphase.discretisation` (shifts by
``np.roll`` instead of index loops, the law's and flux form's functions applied to whole arrays),
kept to check the compiled kernels (py-pde's ``check_implementation`` idea): the tests compare
:func:`reference_rhs` with :meth:`Discretisation.rhs` for every registered law and flux form.
It is slow; nothing else uses it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["reference_rhs", "reference_jacobian"]


def _shift(u: NDArray, d: int) -> NDArray:
    """``u_{i+d}`` on the periodic grid."""
    return np.roll(u, -d)


def reference_rhs(disc, y: NDArray) -> NDArray:
    """f(y) of ``disc`` (a :class:`~gelphase.discretisation.Discretisation`) in numpy."""
    p = disc.params
    law, flux, t = disc.law, disc.flux_form, disc.treatment
    a = tuple(disc.law_arguments)
    n, b, dx = disc.grid.N, disc.n_fields, disc.grid.dx
    y = np.asarray(y, dtype=float)
    phi = y[0::b]
    J = p.phi0 / phi
    lap = (_shift(phi, 1) - 2.0 * phi + _shift(phi, -1)) / dx**2
    mu = np.log1p(-phi) - np.log(phi) - p.chi * (1.0 - 2.0 * phi) + lap
    k = np.arange(n) * b
    half = 0.5 * (phi + _shift(phi, 1))  # phi at i + 1/2
    c = flux.mu_weight(half)
    if t is None and flux.pressure_form:
        # phi mu_x + sigma_x = phi (mu - p)_x with p = (W - J W') / phi0
        pressure = (law.energy(J, np.log(J), a) - J * law.stress(J, a)) / p.phi0
        drive = _shift(mu - pressure, 1) - (mu - pressure)
        q = c * drive
    else:
        sigma = law.stress(J, a) if t is None else t.stress(y, k, a) * np.ones(n)
        q = c * (_shift(mu, 1) - mu) + (_shift(sigma, 1) - sigma)
    F = -flux.mobility(half) * q / dx  # flux through i + 1/2
    out = np.empty_like(y)
    out[0::b] = (F - _shift(F, -1)) / dx
    if t is None:
        return out
    Jh = 0.5 * (J + _shift(J, 1))  # J at i + 1/2
    for f in range(1, b):
        u = y[f::b]
        d2X = J * (Jh * (_shift(u, 1) - u) - _shift(Jh, -1) * (u - _shift(u, -1))) / dx**2
        out[f::b] = t.source(f, J, y, k, a) - u + p.ell**2 * d2X
    return out


def reference_jacobian(disc, y: NDArray, h: float = 1e-6) -> NDArray:
    """Dense Jacobian of :func:`reference_rhs` by central differences (small grids only)."""
    y = np.asarray(y, dtype=float)
    jac = np.empty((y.size, y.size))
    for j in range(y.size):
        step = h * max(1.0, abs(y[j]))
        e = np.zeros(y.size)
        e[j] = step
        jac[:, j] = (reference_rhs(disc, y + e) - reference_rhs(disc, y - e)) / (2 * step)
    return jac
