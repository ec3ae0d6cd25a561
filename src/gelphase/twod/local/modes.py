r"""The linearisation of the local scheme about the homogeneous state, one grid mode at a time.

At the homogeneous state (``u = 0``, uniform ``p``) every operator of the scheme is invariant
under translations by whole grid steps, so its Newton matrix maps the grid mode
:math:`e^{2\pi i(m_1i/N_1 + m_2j/N_2)}` of each unknown to the same mode: a 3 x 3 matrix per mode
(rows ``r_J, r_u1, r_u2``, columns ``u1, u2, p``), obtained here from complex-step Jacobian-vector
products of the residual (not from a symbol written by hand). It is affine in the BDF coefficient
``c`` (only ``r_J`` contains ``c``), and the growth rate ``s`` of the mode of the linearised DAE
is the root ``c = 1/s`` of ``det N(c) = 0``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["mode_matrix", "growth_rate", "mode_wavevector"]


def mode_wavevector(disc, m1: int, m2: int) -> tuple[float, float]:
    """The reference wavevector ``(K1, K2)`` of the grid mode ``(m1, m2)``."""
    g = disc.grid
    return 2.0 * np.pi * m1 / g.L1, 2.0 * np.pi * m2 / g.L2


def mode_matrix(disc, m1: int, m2: int, c: float) -> NDArray:
    """The Newton matrix of ``disc.residual`` at the homogeneous state on the grid mode
    ``(m1, m2)`` (complex 3 x 3)."""
    n1, n2 = disc.shape
    i, j = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
    phase = 2.0 * np.pi * (m1 * i / n1 + m2 * j / n2)
    E = np.exp(1j * phase)
    w0 = np.zeros((3, n1, n2))
    b = np.full((n1, n2), disc.J_mean)
    N = np.zeros((3, 3), dtype=complex)
    for f in range(3):
        vc = np.zeros((3, n1, n2))
        vs = np.zeros((3, n1, n2))
        vc[f] = np.cos(phase)
        vs[f] = np.sin(phase)
        out = disc.jvp(w0, vc, b, c) + 1j * disc.jvp(w0, vs, b, c)
        N[:, f] = np.sum(out * np.conj(E), axis=(1, 2)) / (n1 * n2)
    return N


def growth_rate(disc, m1: int, m2: int) -> float:
    """The growth rate of the grid mode ``(m1, m2)`` of the linearised semi-discrete DAE."""
    d0 = np.linalg.det(mode_matrix(disc, m1, m2, 0.0))
    d1 = np.linalg.det(mode_matrix(disc, m1, m2, 1.0))
    c_star = -d0 / (d1 - d0)
    return float((1.0 / c_star).real)
