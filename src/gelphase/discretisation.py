r"""Semi-discrete form of the full non-linear model on a uniform periodic grid.

The model (paper, eqs. NetworkEvolution, jDef, chempot, sigPrimeEq, sigStarEq) is written as
a semi-explicit index-1 differential-algebraic system

.. math::

    M \dot y = f(y), \qquad M = \mathrm{diag}(1, 0, \dots, 0) \text{ per grid point},

whose unknowns per grid point are the network fraction ``phi`` (differential) and, for
non-local elasticity (ell > 0), kernel-smoothed fields (algebraic):

``s1``
    smoothed ``G J + K (J - 1)``, i.e. sigma' of eq. sigPrimeEq;
``Jt``
    smoothed swelling J~ = g * J (eq. sigStarEq reads ``(1 - ell^2 d_X^2) J~ = J`` once
    multiplied by G; sigma* = G / J~). Present only for G > 0;
``v``
    smoothed ``1 / J~`` (variational stress law only), so that sigma* = G g * (1/J~).

Discretisation (second order, conservative):

* ``mu_i = log(1 - phi_i) - log(phi_i) - chi (1 - 2 phi_i) + (phi_{i+1} - 2 phi_i + phi_{i-1})/dx^2``;
* the flux ``F = phi j_s`` lives on half points,
  ``F_{i+1/2} = -M_{i+1/2} [c_{i+1/2} (mu_{i+1} - mu_i) + (sigma_{i+1} - sigma_i)] / dx`` with
  ``phi_{i+1/2} = (phi_i + phi_{i+1})/2``, ``M = phi (1 - phi)``, ``c = phi_{i+1/2}`` for flux
  form A and ``c = 1`` for form B; ``phi_t,i = (F_{i+1/2} - F_{i-1/2}) / dx``;
* for local elasticity with flux form A the elastic driving ``sigma_x`` is written as
  ``-phi p_x`` with the elastic pressure ``p = (W - J W') / phi0`` (an identity of the
  continuous model), which makes the semi-discrete system an exact gradient flow of the
  discrete free energy :meth:`Discretisation.free_energy`;
* the reference-frame Helmholtz operators ``(1 - ell^2 d_X^2)``, ``d_X = J d_x``, are
  ``u_i - ell^2 J_i [J_{i+1/2} (u_{i+1} - u_i) - J_{i-1/2} (u_i - u_{i-1})] / dx^2`` with
  ``J_{i+1/2} = (J_i + J_{i+1}) / 2``.

Unknowns are interleaved: field ``f`` at point ``i`` has index ``i * n_fields + f``. The
Jacobian ``df/dy`` is cyclic block-banded with block half-bandwidth 2 and is returned as an
array ``blocks[i, d + 2, r, q] = d f_{i, r} / d y_{(i + d) mod N, q}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from . import physics
from .grid import PeriodicGrid
from .parameters import Parameters

__all__ = ["Discretisation", "BLOCK_HALF_BANDWIDTH"]

BLOCK_HALF_BANDWIDTH = 2

# stress modes of the kernels
_LOCAL, _SMOOTH_G0, _PAPER, _VARIATIONAL = 0, 1, 2, 3


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True, inline="always")
def _wrap(i: int, n: int) -> int:
    if i < 0:
        return i + n
    if i >= n:
        return i - n
    return i


@numba.njit(cache=True)
def _potentials(y, b, n, dx, chi, G, K, phi0, flux_a, mode, mu, sig, J):
    """Chemical potential mu, the elastic driving field sig and the swelling J at every point."""
    inv_dx2 = 1.0 / (dx * dx)
    for i in range(n):
        ip = i + 1 if i + 1 < n else 0
        im = i - 1 if i > 0 else n - 1
        ph = y[i * b]
        lph = np.log(ph)
        mu[i] = np.log(1.0 - ph) - lph - chi * (1.0 - 2.0 * ph) + (y[ip * b] - 2.0 * ph + y[im * b]) * inv_dx2
        Ji = phi0 / ph
        J[i] = Ji
        if mode == _LOCAL:
            if flux_a:  # elastic pressure p = (W - J W') / phi0, log J = log phi0 - log phi
                W = 0.5 * G * (Ji * Ji - 1.0 - 2.0 * (np.log(phi0) - lph)) + 0.5 * K * (Ji - 1.0) ** 2
                Wp = G * (Ji - 1.0 / Ji) + K * (Ji - 1.0)
                sig[i] = (W - Ji * Wp) / phi0
            else:
                sig[i] = G * (Ji - 1.0 / Ji) + K * (Ji - 1.0)
        elif mode == _SMOOTH_G0:
            sig[i] = y[i * b + 1]
        elif mode == _PAPER:
            sig[i] = y[i * b + 1] - G / y[i * b + 2]
        else:
            sig[i] = y[i * b + 1] - G * y[i * b + 3]


@numba.njit(cache=True)
def _rhs_kernel(y, out, b, n, dx, chi, G, K, ell, phi0, flux_a, mode):
    """f(y): phi_t = (F_{i+1/2} - F_{i-1/2}) / dx on phi rows, Helmholtz residuals on the others."""
    inv_dx = 1.0 / dx
    inv_dx2 = inv_dx * inv_dx
    mu = np.empty(n)
    sig = np.empty(n)
    J = np.empty(n)
    _potentials(y, b, n, dx, chi, G, K, phi0, flux_a, mode, mu, sig, J)
    # flux through the half point i+1/2; the one through i-1/2 is carried from the step before
    prev = 0.0
    for i in range(-1, n):
        j = i if i >= 0 else n - 1
        jp = j + 1 if j + 1 < n else 0
        ph = 0.5 * (y[j * b] + y[jp * b])
        dmu = mu[jp] - mu[j]
        ds = sig[jp] - sig[j]
        if mode == _LOCAL and flux_a:
            q = ph * (dmu - ds)
        elif flux_a:
            q = ph * dmu + ds
        else:
            q = dmu + ds
        f = -ph * (1.0 - ph) * q * inv_dx
        if i >= 0:
            out[i * b] = (f - prev) * inv_dx
        prev = f
    if mode == _LOCAL:
        return
    a = ell * ell * inv_dx2
    for i in range(n):
        ip = i + 1 if i + 1 < n else 0
        im = i - 1 if i > 0 else n - 1
        Ji = J[i]
        jhp = 0.5 * (Ji + J[ip])
        jhm = 0.5 * (J[im] + Ji)
        aJ = a * Ji
        for f in range(1, b):
            if f == 1:
                src = G * Ji + K * (Ji - 1.0)
            elif f == 2:
                src = Ji
            else:
                src = 1.0 / y[i * b + 2]
            u = y[i * b + f]
            out[i * b + f] = src - u + aJ * (jhp * (y[ip * b + f] - u) - jhm * (u - y[im * b + f]))


@numba.njit(cache=True)
def _jacobian_kernel(y, blocks, b, n, dx, chi, G, K, ell, phi0, flux_a, mode):
    """Analytic Jacobian df/dy in cyclic block-banded storage (see module docstring)."""
    blocks[:] = 0.0
    mu = np.empty(n)
    sig = np.empty(n)
    J = np.empty(n)
    _potentials(y, b, n, dx, chi, G, K, phi0, flux_a, mode, mu, sig, J)
    inv_dx = 1.0 / dx
    inv_dx2 = inv_dx * inv_dx
    # d mu_i / d phi_i and d(driving)_i / d phi_i for the local law
    dmu0 = np.empty(n)
    dsig = np.empty(n)
    for i in range(n):
        ph = y[i * b]
        dmu0[i] = -1.0 / (1.0 - ph) - 1.0 / ph + 2.0 * chi - 2.0 * inv_dx2
        if mode == _LOCAL:
            Ji = J[i]
            W2 = G * (1.0 + 1.0 / (Ji * Ji)) + K
            if flux_a:
                dsig[i] = Ji * W2 / (ph * ph)  # dp/dphi
            else:
                dsig[i] = -W2 * Ji / ph  # dsigma/dphi
        else:
            dsig[i] = 0.0
    dphi = np.empty(4)  # d F_{j+1/2} / d phi_{j-1 .. j+2}
    daux = np.empty((2, 4))  # d F_{j+1/2} / d aux_{j, j+1}
    for j in range(n):
        jp = _wrap(j + 1, n)
        ph = 0.5 * (y[j * b] + y[jp * b])
        mob = ph * (1.0 - ph)
        dmob = 0.5 * (1.0 - 2.0 * ph)
        dmu = mu[jp] - mu[j]
        ds = sig[jp] - sig[j]
        # d(dmu)/d phi_{j-1..j+2}
        g0 = -inv_dx2
        g1 = inv_dx2 - dmu0[j]
        g2 = dmu0[jp] - inv_dx2
        g3 = inv_dx2
        if mode == _LOCAL and flux_a:
            q = ph * (dmu - ds)
            dq0 = ph * g0
            dq1 = 0.5 * (dmu - ds) + ph * (g1 + dsig[j])
            dq2 = 0.5 * (dmu - ds) + ph * (g2 - dsig[jp])
            dq3 = ph * g3
        elif flux_a:
            q = ph * dmu + ds
            dq0 = ph * g0
            dq1 = 0.5 * dmu + ph * g1 - dsig[j]
            dq2 = 0.5 * dmu + ph * g2 + dsig[jp]
            dq3 = ph * g3
        else:
            q = dmu + ds
            dq0 = g0
            dq1 = g1 - dsig[j]
            dq2 = g2 + dsig[jp]
            dq3 = g3
        c = -inv_dx
        dphi[0] = c * mob * dq0
        dphi[1] = c * (dmob * q + mob * dq1)
        dphi[2] = c * (dmob * q + mob * dq2)
        dphi[3] = c * mob * dq3
        for f in range(1, b):
            if f == 1:
                dsf_j = 1.0
                dsf_jp = 1.0
            elif f == 2:
                if mode == _PAPER:
                    dsf_j = G / (y[j * b + 2] ** 2)
                    dsf_jp = G / (y[jp * b + 2] ** 2)
                else:
                    dsf_j = 0.0
                    dsf_jp = 0.0
            else:
                dsf_j = -G
                dsf_jp = -G
            daux[0, f] = c * mob * (-dsf_j)
            daux[1, f] = c * mob * dsf_jp
        # scatter: row j gets +F_j/dx (offsets -1..2), row j+1 gets -F_j/dx (offsets -2..1)
        for o in range(4):
            blocks[j, o + 1, 0, 0] += dphi[o] * inv_dx
            blocks[jp, o, 0, 0] -= dphi[o] * inv_dx
        for f in range(1, b):
            blocks[j, 2, 0, f] += daux[0, f] * inv_dx
            blocks[j, 3, 0, f] += daux[1, f] * inv_dx
            blocks[jp, 1, 0, f] -= daux[0, f] * inv_dx
            blocks[jp, 2, 0, f] -= daux[1, f] * inv_dx
    if mode == _LOCAL:
        return
    a = ell * ell / (dx * dx)
    for i in range(n):
        ip = _wrap(i + 1, n)
        im = _wrap(i - 1, n)
        Ji = J[i]
        Jp = J[ip]
        Jm = J[im]
        dJ = -Ji / y[i * b]
        dJp = -Jp / y[ip * b]
        dJm = -Jm / y[im * b]
        jhp = 0.5 * (Ji + Jp)
        jhm = 0.5 * (Jm + Ji)
        for f in range(1, b):
            if f == 1:
                dsrc = G + K
            elif f == 2:
                dsrc = 1.0
            else:
                dsrc = 0.0
                blocks[i, 2, 3, 2] += -1.0 / (y[i * b + 2] ** 2)
            u = y[i * b + f]
            up = y[ip * b + f]
            um = y[im * b + f]
            t = jhp * (up - u) - jhm * (u - um)
            blocks[i, 3, f, f] += a * Ji * jhp
            blocks[i, 1, f, f] += a * Ji * jhm
            blocks[i, 2, f, f] += -1.0 - a * Ji * (jhp + jhm)
            g_J = dsrc + a * t + a * Ji * 0.5 * ((up - u) - (u - um))
            g_Jp = a * Ji * 0.5 * (up - u)
            g_Jm = -a * Ji * 0.5 * (u - um)
            blocks[i, 2, f, 0] += g_J * dJ
            blocks[i, 3, f, 0] += g_Jp * dJp
            blocks[i, 1, f, 0] += g_Jm * dJm


# --------------------------------------------------------------------------- public class
@dataclass(frozen=True)
class Discretisation:
    """The semi-discrete model ``M y' = f(y)`` for given parameters on a periodic grid.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    grid : PeriodicGrid
        The lab-frame grid.

    Examples
    --------
    >>> from gelphase import Parameters
    >>> from gelphase.grid import PeriodicGrid
    >>> disc = Discretisation(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2),
    ...                       PeriodicGrid(L=100, dx=0.5))
    >>> disc.fields
    ('phi', 's1', 'Jt')
    """

    params: Parameters
    grid: PeriodicGrid

    # ------------------------------------------------------------- structure
    @cached_property
    def mode(self) -> int:
        p = self.params
        if p.ell == 0.0:
            return _LOCAL
        if p.G == 0.0:
            return _SMOOTH_G0
        return _PAPER if p.stress == "paper" else _VARIATIONAL

    @cached_property
    def fields(self) -> tuple[str, ...]:
        """Names of the unknowns per grid point; the first, ``phi``, is differential."""
        return ("phi", "s1", "Jt", "v")[: self.n_fields]

    @property
    def n_fields(self) -> int:
        """Unknowns per grid point (1 local, 2 for G = 0, 3 paper stress, 4 variational)."""
        return {_LOCAL: 1, _SMOOTH_G0: 2, _PAPER: 3, _VARIATIONAL: 4}[self.mode]

    @property
    def n_points(self) -> int:
        return self.grid.N

    @property
    def size(self) -> int:
        """Total number of unknowns ``N * n_fields``."""
        return self.grid.N * self.n_fields

    @cached_property
    def mass_diagonal(self) -> NDArray[np.float64]:
        """Diagonal of the mass matrix M (1 for phi, 0 for the algebraic fields)."""
        m = np.zeros(self.size)
        m[:: self.n_fields] = 1.0
        return m

    @cached_property
    def differential(self) -> NDArray[np.bool_]:
        """Boolean mask of the differential unknowns (phi)."""
        return self.mass_diagonal == 1.0

    def _args(self):
        p = self.params
        return (
            self.n_fields,
            self.grid.N,
            self.grid.dx,
            p.chi,
            p.G,
            p.K,
            p.ell,
            p.phi0,
            p.flux == "A",
            self.mode,
        )

    # ------------------------------------------------------------- evaluation
    def rhs(self, y: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray:
        """Right-hand side f(y): phi_t on phi rows, algebraic residuals on the others."""
        y = np.ascontiguousarray(y, dtype=float)
        if out is None:
            out = np.empty_like(y)
        _rhs_kernel(y, out, *self._args())
        return out

    def jacobian(self, y: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray:
        """Analytic Jacobian df/dy as cyclic block-banded array of shape (N, 5, b, b)."""
        y = np.ascontiguousarray(y, dtype=float)
        b = self.n_fields
        if out is None:
            out = np.empty((self.grid.N, 2 * BLOCK_HALF_BANDWIDTH + 1, b, b))
        _jacobian_kernel(y, out, *self._args())
        return out

    def jacobian_sparse(self, y: NDArray[np.float64]) -> sp.csr_matrix:
        """The Jacobian as a scipy sparse matrix (for checks and generic solvers)."""
        from .linalg import to_sparse

        return to_sparse(self.jacobian(y))

    # ------------------------------------------------------------- state helpers
    def pack(self, phi: NDArray, *aux: NDArray) -> NDArray[np.float64]:
        """Interleave phi and the auxiliary fields into one state vector."""
        y = np.empty(self.size)
        b = self.n_fields
        y[0::b] = phi
        for f, field in enumerate(aux, start=1):
            y[f::b] = field
        return y

    def unpack(self, y: NDArray) -> dict[str, NDArray]:
        """Split a state vector into its named fields (views)."""
        b = self.n_fields
        return {name: y[f::b] for f, name in enumerate(self.fields)}

    def helmholtz_matrix(self, phi: NDArray) -> sp.csc_matrix:
        """The discrete operator ``(1 - ell^2 d_X^2)`` at the state phi (sparse, cyclic)."""
        n, dx, p = self.grid.N, self.grid.dx, self.params
        J = p.phi0 / np.asarray(phi, dtype=float)
        jhp = 0.5 * (J + np.roll(J, -1))
        jhm = np.roll(jhp, 1)
        a = p.ell**2 / dx**2
        diag = 1.0 + a * J * (jhp + jhm)
        up = -a * J * jhp
        lo = -a * J * jhm
        i = np.arange(n)
        rows = np.concatenate([i, i, i])
        cols = np.concatenate([i, (i + 1) % n, (i - 1) % n])
        return sp.csc_matrix((np.concatenate([diag, up, lo]), (rows, cols)), shape=(n, n))

    def consistent_state(self, phi: NDArray) -> NDArray[np.float64]:
        """State vector with the algebraic fields solved consistently for the given phi."""
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (self.grid.N,):
            raise ValueError(f"phi has shape {phi.shape}, expected ({self.grid.N},)")
        if self.mode == _LOCAL:
            return phi.copy()
        p = self.params
        J = p.phi0 / phi
        lu = spla.splu(self.helmholtz_matrix(phi))
        aux = [lu.solve(physics.smoothed_stress_source(J, p.G, p.K))]
        if self.n_fields >= 3:
            Jt = lu.solve(J)
            aux.append(Jt)
            if self.n_fields == 4:
                aux.append(lu.solve(1.0 / Jt))
        return self.pack(phi, *aux)

    def phi_dot(self, phi: NDArray) -> NDArray[np.float64]:
        """phi_t for a given network fraction profile (Helmholtz solves done inside)."""
        y = self.consistent_state(phi)
        return self.rhs(y)[:: self.n_fields].copy()

    def stress(self, y: NDArray) -> NDArray[np.float64]:
        """Cauchy stress sigma at the grid points for the state y."""
        p = self.params
        b = self.n_fields
        phi = y[::b]
        if self.mode == _LOCAL:
            return physics.local_stress(p.phi0 / phi, p.G, p.K)
        if self.mode == _SMOOTH_G0:
            return y[1::b].copy()
        if self.mode == _PAPER:
            return y[1::b] - p.G / y[2::b]
        return y[1::b] - p.G * y[3::b]

    def smoothed_swelling(self, phi: NDArray) -> NDArray[np.float64]:
        """J~ = g * J on the grid (the discrete Helmholtz inverse applied to J)."""
        J = self.params.phi0 / np.asarray(phi, dtype=float)
        if self.params.ell == 0.0:
            return J
        return spla.splu(self.helmholtz_matrix(phi)).solve(J)

    def free_energy(self, phi: NDArray) -> float:
        """Total free energy of a discrete state (paper, eq. PsiTot).

        ``F = sum_i [f(phi_i) + (phi_{i+1} - phi_i)^2 / (2 dx^2)] dx + sum_i f_el,i dX_i`` with
        ``dX_i = phi_i / phi0 dx``; ``f_el = W(J)`` for ell = 0 and the non-local density of
        eq. PsiNL, ``G/2 (J J~ - 1 - 2 log J~) + K/2 (J - 1)(J~ - 1)``, for ell > 0.
        """
        p = self.params
        phi = np.asarray(phi, dtype=float)
        dx = self.grid.dx
        grad = (np.roll(phi, -1) - phi) / dx
        mixing = np.sum(physics.flory_huggins_density(phi, p.chi) + 0.5 * grad**2) * dx
        J = p.phi0 / phi
        if p.ell == 0.0:
            elastic_density = physics.strain_energy(J, p.G, p.K)
        else:
            Jt = self.smoothed_swelling(phi)
            elastic_density = 0.5 * p.G * (J * Jt - 1.0 - 2.0 * np.log(Jt)) + 0.5 * p.K * (
                J - 1.0
            ) * (Jt - 1.0)
        return float(mixing + np.sum(elastic_density * phi / p.phi0) * dx)

    def total_mass(self, phi: NDArray) -> float:
        """Network volume ``sum_i phi_i dx`` (conserved by the dynamics)."""
        return float(np.sum(phi) * self.grid.dx)
