r"""The triangulated periodic reference grid: P1 operators on nodes and P0 fields on triangles.

Every cell :math:`[ih_1, (i+1)h_1]\times[jh_2, (j+1)h_2]` of the
:class:`~gelphase.twod.grid.ReferenceGrid` is split along its diagonal from :math:`(i, j)` to
:math:`(i+1, j+1)` into a *lower* triangle :math:`L_{ij} = \{(i, j), (i+1, j), (i+1, j+1)\}` and
an *upper* triangle :math:`U_{ij} = \{(i, j), (i+1, j+1), (i, j+1)\}` (node indices; one
orientation for the whole mesh). Every triangle has area :math:`|T| = h_1h_2/2`, every node
belongs to six triangles and its lumped area is :math:`A_i = \sum_{T\ni i}|T|/3 = h_1h_2`.

Triangle (P0) fields are arrays of shape ``(2, N1, N2)`` (index 0: lower, 1: upper, then the cell
``(i, j)``); nodal fields have shape ``(N1, N2)``. All operators are index shifts and sums, so
they act on complex arrays exactly as on real ones (the complex-step derivatives of the scheme);
only :meth:`TriangleMesh.smooth` uses FFTs and transforms real and imaginary parts separately.

Operators (``*_adjoint`` is the transpose with respect to the plain sums over nodes or triangles):

* :meth:`~TriangleMesh.gradient` the P1 gradient of a nodal field on each triangle;
* :meth:`~TriangleMesh.vertex_mean` the mean of a nodal field over the three vertices of each
  triangle; the nodal mean of a triangle field :math:`(3A_i)^{-1}\sum_{T\ni i}|T|a_T` is half its
  adjoint (:meth:`~TriangleMesh.nodal_mean`);
* :meth:`~TriangleMesh.laplacian` the P1 stiffness over the lumped mass,
  :math:`\Delta_h = -A_i^{-1}\,\nabla_h^T|T|\nabla_h`, which on this mesh is the five-point
  Laplacian (each edge is shared by two triangles that each see it once);
* :meth:`~TriangleMesh.smooth` :math:`g_h = (1 - \ell^2\Delta_h)^{-1}` by FFT (symmetric, positive,
  mean preserving, :math:`g_h1 = 1`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..grid import ReferenceGrid

__all__ = ["TriangleMesh", "shift"]


def shift(a: NDArray, d1: int, d2: int) -> NDArray:
    """``out[..., i, j] = a[..., i + d1, j + d2]`` (periodic; a new array).

    The same as ``np.roll(a, (-d1, -d2), axis=(-2, -1))``, by four block copies: 1.4-2.5 times
    faster on the scheme's arrays, where these shifts are a large part of a residual."""
    a = np.asarray(a)
    n1, n2 = a.shape[-2:]
    d1 %= n1
    d2 %= n2
    out = np.empty_like(a)
    e1, e2 = n1 - d1, n2 - d2
    out[..., :e1, :e2] = a[..., d1:, d2:]
    out[..., :e1, e2:] = a[..., d1:, :d2]
    out[..., e1:, :e2] = a[..., :d1, d2:]
    out[..., e1:, e2:] = a[..., :d1, :d2]
    return out


class TriangleMesh:
    """The uniformly oriented P1 triangulation of a periodic :class:`~gelphase.twod.grid.ReferenceGrid`."""

    def __init__(self, grid: ReferenceGrid):
        self.grid = grid
        self.shape = grid.shape
        self.h1, self.h2 = grid.spacing
        #: lumped nodal area A_i
        self.node_area = grid.cell_area
        #: area of every triangle
        self.triangle_area = 0.5 * grid.cell_area
        n1, n2 = self.shape
        s1 = np.sin(np.pi * np.fft.fftfreq(n1, 1.0 / n1) / n1)[:, None]
        s2 = np.sin(np.pi * np.fft.rfftfreq(n2, 1.0 / n2) / n2)[None, :]
        #: symbol of -Delta_h on the rfft2 grid
        self.laplacian_symbol = 4.0 * s1 * s1 / (self.h1 * self.h1) + 4.0 * s2 * s2 / (self.h2 * self.h2)
        self.ell = float(grid.ell)
        self._smooth_symbol = 1.0 / (1.0 + self.ell * self.ell * self.laplacian_symbol)

    # ------------------------------------------------------------------ P1 gradient
    def gradient(self, v: NDArray) -> tuple[NDArray, NDArray]:
        """``(d1, d2)``, each of shape ``(2, N1, N2)``: the gradient of the P1 interpolant of the
        nodal field ``v`` on every triangle."""
        v10, v11, v01 = shift(v, 1, 0), shift(v, 1, 1), shift(v, 0, 1)
        d1 = np.stack(((v10 - v) / self.h1, (v11 - v01) / self.h1))
        d2 = np.stack(((v11 - v10) / self.h2, (v01 - v) / self.h2))
        return d1, d2

    def gradient_adjoint(self, g1: NDArray, g2: NDArray) -> NDArray:
        r"""The nodal field :math:`w = \nabla_h^T(g_1, g_2)`:
        :math:`\sum_i w_iv_i = \sum_T g_T\cdot(\nabla_hv)_T` for every ``v``."""
        L1, U1 = g1[0], g1[1]
        L2, U2 = g2[0], g2[1]
        w = (shift(L1, -1, 0) - L1) / self.h1
        w = w + (shift(L2, -1, -1) - shift(L2, -1, 0)) / self.h2
        w = w + (shift(U1, -1, -1) - shift(U1, 0, -1)) / self.h1
        w = w + (shift(U2, 0, -1) - U2) / self.h2
        return w

    # ------------------------------------------------------------------ nodes <-> triangles
    def vertex_mean(self, v: NDArray) -> NDArray:
        """Mean of the nodal field ``v`` over the three vertices of every triangle."""
        v11 = shift(v, 1, 1)
        return np.stack((v + shift(v, 1, 0) + v11, v + v11 + shift(v, 0, 1))) / 3.0

    def vertex_mean_adjoint(self, a: NDArray) -> NDArray:
        """The transpose of :meth:`vertex_mean` (a triangle field to a nodal field)."""
        L, U = a[0], a[1]
        return (L + shift(L, -1, 0) + shift(L, -1, -1) + U + shift(U, -1, -1) + shift(U, 0, -1)) / 3.0

    def nodal_mean(self, a: NDArray) -> NDArray:
        r""":math:`(3A_i)^{-1}\sum_{T\ni i}|T|a_T` (the mean over the six triangles of a node)."""
        return 0.5 * self.vertex_mean_adjoint(a)

    def nodal_mean_adjoint(self, w: NDArray) -> NDArray:
        """The transpose of :meth:`nodal_mean`."""
        return 0.5 * self.vertex_mean(w)

    # ------------------------------------------------------------------ Laplacian and kernel
    def laplacian(self, v: NDArray) -> NDArray:
        r"""The five-point Laplacian :math:`\Delta_h v` (= minus the P1 stiffness over the lumped
        mass)."""
        h1s, h2s = self.h1 * self.h1, self.h2 * self.h2
        return ((shift(v, 1, 0) - 2.0 * v + shift(v, -1, 0)) / h1s
                + (shift(v, 0, 1) - 2.0 * v + shift(v, 0, -1)) / h2s)

    def helmholtz(self, v: NDArray) -> NDArray:
        r""":math:`(1 - \ell^2\Delta_h)v` (local: a five-point stencil)."""
        if self.ell == 0.0:
            return v
        return v - self.ell * self.ell * self.laplacian(v)

    def smooth(self, v: NDArray) -> NDArray:
        r""":math:`g_hv = (1 - \ell^2\Delta_h)^{-1}v` (FFT; real and imaginary parts separately)."""
        if self.ell == 0.0:
            return v
        if np.iscomplexobj(v):
            return self.smooth(v.real) + 1j * self.smooth(v.imag)
        return np.fft.irfft2(self._smooth_symbol * np.fft.rfft2(v), s=self.shape)
