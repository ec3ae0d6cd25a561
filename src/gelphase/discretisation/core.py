"""The :class:`Discretisation`: the semi-discrete model ``M y' = f(y)`` for given parameters on a
periodic grid (the stencil is documented in :mod:`gelphase.discretisation`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from .. import physics
from ..grid import PeriodicGrid
from ..parameters import Parameters
from .kernels import Kernels, compiled_kernels

__all__ = ["Discretisation", "BLOCK_HALF_BANDWIDTH"]

BLOCK_HALF_BANDWIDTH = 2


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
    @property
    def law(self):
        """The network law (class) of the parameters."""
        return self.params.law

    @property
    def treatment(self):
        """The non-local treatment of the stress (None for local elasticity, ell = 0)."""
        return self.params.treatment

    @property
    def flux_form(self):
        """The flux form (class) of the parameters."""
        return self.params.flux_form

    @cached_property
    def kernels(self) -> Kernels:
        """The compiled residual and Jacobian of this law, treatment and flux form."""
        return compiled_kernels(self.law, self.treatment, self.flux_form)

    @cached_property
    def law_arguments(self) -> NDArray[np.float64]:
        """The law's numerical arguments ``a = (G, K, *own parameters)``."""
        return self.params.law_arguments

    @cached_property
    def fields(self) -> tuple[str, ...]:
        """Names of the unknowns per grid point; the first, ``phi``, is differential."""
        t = self.treatment
        return ("phi",) if t is None else ("phi", *t.fields)

    @property
    def n_fields(self) -> int:
        """Unknowns per grid point: 1 for local elasticity, 1 + the treatment's smoothed fields."""
        return len(self.fields)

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
        return (self.n_fields, self.grid.N, self.grid.dx, p.chi, p.ell, p.phi0, self.law_arguments)

    # ------------------------------------------------------------- evaluation
    def rhs(self, y: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray:
        """Right-hand side f(y): phi_t on phi rows, algebraic residuals on the others."""
        y = np.ascontiguousarray(y, dtype=float)
        if out is None:
            out = np.empty_like(y)
        self.kernels.rhs(y, out, *self._args())
        return out

    def jacobian(self, y: NDArray[np.float64], out: NDArray[np.float64] | None = None) -> NDArray:
        """Analytic Jacobian df/dy as cyclic block-banded array of shape (N, 5, b, b)."""
        y = np.ascontiguousarray(y, dtype=float)
        b = self.n_fields
        if out is None:
            out = np.empty((self.grid.N, 2 * BLOCK_HALF_BANDWIDTH + 1, b, b))
        self.kernels.jacobian(y, out, *self._args())
        return out

    def jacobian_sparse(self, y: NDArray[np.float64]) -> sp.csr_matrix:
        """The Jacobian as a scipy sparse matrix (for checks and generic solvers)."""
        from ..linalg import to_sparse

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
        t = self.treatment
        if t is None:
            return phi.copy()
        p = self.params
        n, b = self.grid.N, self.n_fields
        J = p.phi0 / phi
        lu = spla.splu(self.helmholtz_matrix(phi))
        y = np.empty(self.size)
        y[0::b] = phi
        k = np.arange(n) * b
        a = tuple(self.law_arguments)
        for f in range(1, b):  # each source depends on J and on the fields before it
            y[f::b] = lu.solve(np.broadcast_to(t.source(f, J, y, k, a), (n,)).astype(float))
        return y

    def phi_dot(self, phi: NDArray) -> NDArray[np.float64]:
        """phi_t for a given network fraction profile (Helmholtz solves done inside)."""
        y = self.consistent_state(phi)
        return self.rhs(y)[:: self.n_fields].copy()

    def stress(self, y: NDArray) -> NDArray[np.float64]:
        """Cauchy stress sigma at the grid points for the state y."""
        p = self.params
        b = self.n_fields
        y = np.asarray(y, dtype=float)
        a = tuple(self.law_arguments)
        t = self.treatment
        if t is None:
            return np.asarray(self.law.stress(p.phi0 / y[::b], a), dtype=float)
        k = np.arange(self.grid.N) * b
        return np.asarray(t.stress(y, k, a), dtype=float) * np.ones(self.grid.N)

    def check_state(self, y: NDArray) -> str | None:
        """None if the state is admissible, else a message (phi outside (0, 1), or a swelling
        outside the law's admissible set, e.g. beyond the Gent limit J^2 - 1 < Jm)."""
        b = self.n_fields
        phi = y[::b]
        lo, hi = float(phi.min()), float(phi.max())
        if not (lo > 0.0 and hi < 1.0):
            return f"phi left (0, 1): min {lo:.3g}, max {hi:.3g}"
        a = tuple(self.law_arguments)
        t = self.treatment
        if t is None or t.limited == "J":
            J, what, symbol = self.params.phi0 / phi, "swelling", "J"
        else:
            J, what, symbol = y[self.fields.index(t.limited)::b], "smoothed swelling", "J~"
        ok = self.law.admissible(J, a)
        if not np.all(ok):
            i = int(np.argmin(ok))
            return (f"the {what} left the admissible set of the {self.law.name} law "
                    f"({self.law.admissible_rule}): {symbol} = {J[i]:.6g} at "
                    f"x = {self.grid.x[i]:g}")
        return None

    def smoothed_swelling(self, phi: NDArray) -> NDArray[np.float64]:
        """J~ = g * J on the grid (the discrete Helmholtz inverse applied to J)."""
        J = self.params.phi0 / np.asarray(phi, dtype=float)
        if self.params.ell == 0.0:
            return J
        return spla.splu(self.helmholtz_matrix(phi)).solve(J)

    def free_energy(self, phi: NDArray) -> float:
        """Total free energy of a discrete state (paper, eq. PsiTot).

        ``F = sum_i [f(phi_i) + (phi_{i+1} - phi_i)^2 / (2 dx^2)] dx + sum_i f_el,i dX_i`` with
        ``dX_i = phi_i / phi0 dx``; ``f_el = W(J)`` of the law for ell = 0 and its non-local
        density ``e(J, J~)`` for ell > 0 (for neo-Hookean eq. PsiNL,
        ``G/2 (J J~ - 1 - 2 log J~) + K/2 (J - 1)(J~ - 1)``).
        """
        p = self.params
        phi = np.asarray(phi, dtype=float)
        dx = self.grid.dx
        grad = (np.roll(phi, -1) - phi) / dx
        mixing = np.sum(physics.flory_huggins_density(phi, p.chi) + 0.5 * grad**2) * dx
        J = p.phi0 / phi
        a = tuple(self.law_arguments)
        if p.ell == 0.0:
            elastic_density = self.law.energy(J, np.log(J), a)
        else:
            elastic_density = self.law.nonlocal_energy(J, self.smoothed_swelling(phi), a)
        return float(mixing + np.sum(elastic_density * phi / p.phi0) * dx)

    def total_mass(self, phi: NDArray) -> float:
        """Network volume ``sum_i phi_i dx`` (conserved by the dynamics)."""
        return float(np.sum(phi) * self.grid.dx)
