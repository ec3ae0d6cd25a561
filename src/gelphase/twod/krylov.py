"""Preconditioned GMRES for the Newton systems of the 2D solver.

Left-preconditioned, restarted GMRES (Saad & Schultz 1986) with modified Gram-Schmidt and Givens
rotations, in a scaled norm: it solves ``A x = b`` by minimising ``|W P^{-1}(b - A x)|_2`` over
the Krylov space of ``W P^{-1} A W^{-1}``, where ``P^{-1}`` is the Fourier-space inverse of the
homogeneous-state Newton matrix and ``W`` a diagonal of unknown weights (displacement and
pressure scales), so that the stopping test ``|res| <= rtol |W P^{-1} b|`` weighs the unknowns
fairly. Deterministic: the same inputs give the same iterates bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["KrylovResult", "gmres"]


@dataclass
class KrylovResult:
    """Solution, iterations (operator applications) and whether the tolerance was met."""

    x: NDArray
    iterations: int
    converged: bool
    residual: float  # final relative residual


def gmres(
    apply_A: Callable[[NDArray], NDArray],
    b: NDArray,
    precondition: Callable[[NDArray], NDArray],
    weights: NDArray,
    *,
    rtol: float = 1e-6,
    restart: int = 80,
    maxiter: int = 200,
) -> KrylovResult:
    """Solve ``A x = b`` (arrays of any shape) to ``rtol`` in the scaled preconditioned norm."""
    shape = b.shape
    inv_w = 1.0 / weights

    def op(y: NDArray) -> NDArray:
        return (weights * precondition(apply_A((inv_w * y.reshape(shape))))).ravel()

    rhs = (weights * precondition(b)).ravel()
    beta0 = float(np.linalg.norm(rhs))
    x = np.zeros(rhs.size)
    if beta0 == 0.0 or not np.isfinite(beta0):
        return KrylovResult((inv_w * x.reshape(shape)), 0, beta0 == 0.0, 0.0)
    target = rtol * beta0
    iterations = 0
    r = rhs.copy()
    beta = beta0
    while True:
        m = restart
        V = np.empty((m + 1, rhs.size))
        Hm = np.zeros((m + 1, m))
        cs = np.zeros(m)
        sn = np.zeros(m)
        g = np.zeros(m + 1)
        g[0] = beta
        V[0] = r / beta
        j_done = 0
        for j in range(m):
            w = op(V[j])
            iterations += 1
            for i in range(j + 1):
                Hm[i, j] = np.dot(w, V[i])
                w -= Hm[i, j] * V[i]
            Hm[j + 1, j] = np.linalg.norm(w)
            if Hm[j + 1, j] > 0.0:
                V[j + 1] = w / Hm[j + 1, j]
            for i in range(j):
                t = cs[i] * Hm[i, j] + sn[i] * Hm[i + 1, j]
                Hm[i + 1, j] = -sn[i] * Hm[i, j] + cs[i] * Hm[i + 1, j]
                Hm[i, j] = t
            denom = np.hypot(Hm[j, j], Hm[j + 1, j])
            if denom == 0.0:
                cs[j], sn[j] = 1.0, 0.0
            else:
                cs[j], sn[j] = Hm[j, j] / denom, Hm[j + 1, j] / denom
            Hm[j, j] = denom
            Hm[j + 1, j] = 0.0
            g[j + 1] = -sn[j] * g[j]
            g[j] = cs[j] * g[j]
            j_done = j + 1
            if abs(g[j + 1]) <= target or iterations >= maxiter or Hm[j, j] == 0.0:
                break
        k = j_done
        coef = np.linalg.solve(np.triu(Hm[:k, :k]), g[:k]) if k else np.zeros(0)
        x += V[:k].T @ coef
        if abs(g[k]) <= target:  # the Arnoldi residual estimate is exact in exact arithmetic
            beta = abs(float(g[k]))
            break
        r = rhs - op(x)
        iterations += 1
        beta = float(np.linalg.norm(r))
        if beta <= target or iterations >= maxiter or not np.isfinite(beta):
            break
    return KrylovResult(inv_w * x.reshape(shape), iterations, bool(beta <= target), beta / beta0)
