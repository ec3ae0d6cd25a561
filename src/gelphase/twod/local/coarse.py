r"""A cheaper preconditioner for the local scheme: the smoothed fields on a grid twice as coarse.

The extended Newton matrix (:mod:`gelphase.twod.local.sparse`) has nine unknowns per node: the
displacement and pressure ``x = (u1, u2, p)`` and six auxiliary fields ``a`` (the smoothed
displacement and swelling, ``ut1, ut2, zeta``, and the smoothings of the adjoint fields,
``lam1, lam2, mu``), each with its Helmholtz equation :math:`(1 - \ell^2\Delta_h)a_f = s_f`.
In block form

.. math::

    \begin{pmatrix} M_{xx} & M_{xa} \\ M_{ax} & M_{aa} \end{pmatrix}, \qquad
    M_{aa} = \begin{pmatrix} H & 0 \\ -B & H \end{pmatrix},\quad H = 1 - \ell^2\Delta_h ,

(``ut, zeta`` depend on ``x`` only; ``lam, mu`` on ``x`` and, through ``B``, on ``ut, zeta``), and
eliminating ``a`` gives the dense Newton matrix of the residual,
:math:`M_{xx} - M_{xa}M_{aa}^{-1}M_{ax}`. Nested dissection of the extended matrix spends most of
its work on separators that carry all nine fields. The smoothed fields, however, are smooth on
the scale :math:`\ell`, and the kernel :math:`g = H^{-1}`, with symbol
:math:`1/(1 + \ell^2|k|_h^2)`, is small on the wavenumbers that a grid twice as coarse cannot
represent. So :math:`M_{aa}^{-1}` is replaced by a two-level approximation,

.. math::

    M_{aa}^{-1} \approx P\,(RM_{aa}P)^{-1}R + \sigma^{-1}\text{-scaled local part}, \qquad
    \sigma = \langle g\rangle_\text{high},

with ``P`` the periodic bilinear interpolation from the coarse grid (every second node on each
axis) and ``R = P^T/4`` full weighting. The first term is the Galerkin coarse-grid inverse (exact
on smooth fields); the second is the kernel's mean :math:`\sigma` over the fine-grid wavenumbers
that alias on the coarse grid (a constant in place of ``H^{-1}``: ``M_aa`` with ``H`` replaced
by :math:`\sigma^{-1}I`, inverted exactly since it is block triangular). The preconditioner
factorises

.. math::

    K = \begin{pmatrix} M_{xx} - M_{xa}\tilde M_{aa}^{-1}M_{ax} & M_{xa}P \\
        RM_{ax} & RM_{aa}P \end{pmatrix}, \qquad
    \tilde M_{aa} = \begin{pmatrix} \sigma^{-1} & 0 \\ -B & \sigma^{-1} \end{pmatrix},

of size :math:`3N + 6N/4` instead of :math:`9N`, and applies its solve to ``(r, 0)``, keeping the
``x`` part. Eliminating the coarse unknowns from ``K`` gives exactly the Schur complement with
the approximation above, so ``K`` preconditions the residual's Newton matrix, not the extended
one. At ``ell = 0`` (``H = I``, :math:`\sigma = 1`) the first block alone is the exact Newton
matrix of the residual, and ``K`` is that block (size :math:`3N`, no coarse unknowns).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .scheme import N_EXTENDED

__all__ = ["CoarseSmoothing", "COARSENING", "high_wavenumber_kernel"]

#: the coarse grid takes every second node along each axis
COARSENING = 2
#: the auxiliary fields, in the extended system's order: three smoothed fields (sources in
#: ``u1, u2, p`` only), then three adjoint smoothings (sources also in the first three)
_N_AUX = N_EXTENDED - 3


def _prolongation(n: int, factor: int) -> sp.csr_matrix:
    """Periodic linear interpolation from ``n // factor`` coarse points to ``n`` points (1D)."""
    m = n // factor
    i = np.arange(n)
    q, r = np.divmod(i, factor)
    t = r / factor
    rows = np.concatenate((i, i[t > 0]))
    cols = np.concatenate((q % m, (q[t > 0] + 1) % m))
    vals = np.concatenate((1.0 - t, t[t > 0]))
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, m))


def high_wavenumber_kernel(mesh, factor: int = COARSENING) -> float:
    """The mean of the discrete kernel's symbol :math:`1/(1 + \\ell^2|k|_h^2)` over the
    wavenumbers of the fine grid that the coarse grid does not hold (index at least
    ``N_a / (2 factor)`` along either axis)."""
    n1, n2 = mesh.shape
    m1 = np.abs(np.fft.fftfreq(n1, 1.0 / n1))[:, None]
    m2 = np.abs(np.fft.rfftfreq(n2, 1.0 / n2))[None, :]
    high = (m1 >= n1 / (2 * factor)) | (m2 >= n2 / (2 * factor))
    # rfft2 half plane: columns other than 0 and n2/2 stand for two modes each
    weight = np.full(m2.shape, 2.0)
    weight[0, 0] = 1.0
    if n2 % 2 == 0:
        weight[0, -1] = 1.0
    w = np.broadcast_to(weight, mesh._smooth_symbol.shape) * high
    return float(np.sum(w * mesh._smooth_symbol) / np.sum(w))


class CoarseSmoothing:
    """The reduced matrix ``K`` of the module docstring, in one fixed sparsity pattern.

    Parameters
    ----------
    disc : LocalDiscretisation2D
        The scheme (its grid needs an even number of points along each axis).
    pattern : NewtonPattern
        The pattern of its gauged extended Newton matrix.
    """

    def __init__(self, disc, pattern):
        n1, n2 = disc.shape
        f = COARSENING
        #: no coarse unknowns at ell = 0, where the reduction is exact
        self.coarse = disc.mesh.ell > 0.0
        if self.coarse and (n1 % f or n2 % f):
            raise ValueError(f"the coarse-smoothing preconditioner needs grid sizes divisible by {f}, "
                             f"not {n1} x {n2}")
        self._check_structure(pattern.stencils)
        self.shape = (n1, n2)
        N = n1 * n2
        self._N = N
        if self.coarse:
            P1 = sp.kron(_prolongation(n1, f), _prolongation(n2, f), format="csr")
            self._P = sp.block_diag([P1] * _N_AUX, format="csr")
            self._R = (self._P.T / (f * f)).tocsr()
        self.sigma = high_wavenumber_kernel(disc.mesh, f) if self.coarse else 1.0
        self.size = 3 * N + (_N_AUX * (N // (f * f)) if self.coarse else 0)
        # the pattern of K: that of a matrix with every entry of the pattern nonzero (random
        # values, so that no product cancels)
        rng = np.random.default_rng(20261217)
        probe = self._reduce(pattern.matrix(rng.uniform(1.0, 2.0, pattern.nnz))).tocoo()
        keys = np.unique(probe.row.astype(np.int64) * self.size + probe.col)
        self._keys = keys
        self.indices = (keys % self.size).astype(np.int32)
        self.indptr = np.searchsorted(keys // self.size, np.arange(self.size + 1)).astype(np.int32)
        self.nnz = int(keys.size)

    @staticmethod
    def _check_structure(stencils) -> None:
        """The block structure the reduction assumes, from the measured stencils: the smoothed
        fields' equations do not involve the adjoint smoothings, and each auxiliary equation
        involves no other auxiliary field of its group."""
        for e in range(3, N_EXTENDED):
            for g in range(3, N_EXTENDED):
                if (e, g) not in stencils or e == g:
                    continue
                if e < 6 or g >= 6:
                    raise RuntimeError(f"CoarseSmoothing: equation {e} couples auxiliary field {g}; "
                                       "the reduction assumes it does not")

    def _reduce(self, M: sp.csr_matrix) -> sp.csr_matrix:
        N = self._N
        x, a = slice(0, 3 * N), slice(3 * N, N_EXTENDED * N)
        Mxx, Mxa, Max, Maa = M[x, x], M[x, a], M[a, x].tocsr(), M[a, a]
        B = Maa[3 * N:, :3 * N]  # adjoint smoothings' rows, smoothed fields' columns
        Z_top = Max[:3 * N] * self.sigma
        Z_bottom = (Max[3 * N:] - B @ Z_top) * self.sigma
        S = Mxx - Mxa @ sp.vstack((Z_top, Z_bottom), format="csr")
        if not self.coarse:
            return S.tocsr()
        return sp.bmat([[S, Mxa @ self._P], [self._R @ Max, self._R @ Maa @ self._P]], format="csr")

    def reduce(self, M: sp.csr_matrix) -> sp.csr_matrix:
        """``K`` of the gauged extended Newton matrix ``M``, in this object's pattern (entries that
        vanish included, so that PARDISO keeps its analysis)."""
        K = self._reduce(M).tocoo()
        keys = K.row.astype(np.int64) * self.size + K.col
        pos = np.searchsorted(self._keys, keys)
        pos = np.minimum(pos, self.nnz - 1)
        if not np.array_equal(self._keys[pos], keys):
            raise RuntimeError("CoarseSmoothing: an entry of the reduced matrix is outside its pattern")
        data = np.zeros(self.nnz)
        data[pos] = K.data
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))
