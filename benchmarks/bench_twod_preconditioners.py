"""Preconditioner experiments for the 2D Newton systems in a separated state.

Runs the benchmark case of ``bench_twod.py`` (phi_mean 0.4, chi 3, G = K = 0.05, ell 2,
isotropic, dx 0.5) on N x N to t = 300 and solves one Newton system there (random right-hand
side, GMRES to 1e-6, no restart) at c = 0, h and 10 h with

1. the default preconditioner (Fourier inverse at the effective homogeneous state) and with its
   two effective coefficients (mixing stiffness, Darcy mobility) scaled by 0.1 ... 3;
2. a frozen-coefficient blend: the Fourier inverses of homogeneous states at 2, 3 or 5 values
   of phi between the field's extremes, blended with hat weights of the local phi (applied to
   the residual, "right", or to the correction, "left");
3. an exact coarse-space correction: the Galerkin matrix of the Newton matrix on the Fourier
   modes with |k_i| < n_c / 2 (every field), solved densely, combined with the Fourier
   preconditioner as ``P^-1 (r - A Q y) + Q y``, ``y = (Q^T A Q)^-1 Q^T r``;
4. (``--spectrum``) the eigenvalues of the preconditioned Newton matrix (dense; N <= 32).

Usage::

    python benchmarks/bench_twod_preconditioners.py [--n 32] [--spectrum]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_twod import PARAMS, _setup  # noqa: E402

from gelphase.twod.discretisation import Discretisation2D  # noqa: E402
from gelphase.twod.integrator import KrylovNDF, _weights, initial_state  # noqa: E402
from gelphase.twod.krylov import gmres  # noqa: E402


def separated_state(n, t_end=300.0):
    disc, J = _setup(n)
    z0 = initial_state(disc, J)
    integ = KrylovNDF(disc, 0.0, z0, rtol=1e-5, atol=1e-7)
    integ.advance(t_end)
    z = integ.z.reshape(disc.shape + (4,))
    w = np.moveaxis(z[..., 1:], -1, 0).copy()
    return disc, w, z[..., 0].copy(), integ.h


def _count(disc, w, b, c, rhs, precondition):
    res = gmres(lambda v: disc.jvp(w, v, b, c), rhs, precondition, _weights(disc),
                rtol=1e-6, maxiter=800, restart=800)
    return res.iterations if res.converged else "-"


def _blend(disc, phi, nodes, mode):
    xs = np.linspace(phi.min(), phi.max(), nodes)
    parts = [Discretisation2D(dict(PARAMS, phi_mean=float(x)), disc.grid, disc.base) for x in xs]
    weights = [np.clip(1 - np.abs(phi - x) / (xs[1] - xs[0]), 0, 1) for x in xs]

    def apply(r, c):
        if mode == "left":
            return sum(wj * d.precondition(r, c) for wj, d in zip(weights, parts))
        return sum(d.precondition(wj * r, c) for wj, d in zip(weights, parts))
    return apply


def _coarse_basis(n, nc):
    X = np.arange(n)[:, None]
    Y = np.arange(n)[None, :]
    modes = []
    for k1 in range(-(nc // 2) + 1, nc // 2):
        for k2 in range(0, nc // 2):
            if k2 == 0 and k1 <= 0:
                continue
            ph = 2 * np.pi * (k1 * X + k2 * Y) / n
            modes += [f / np.linalg.norm(f) for f in (np.cos(ph), np.sin(ph))]
    m = len(modes)
    Q = np.zeros((3 * m, 3, n, n))
    for field in range(3):
        Q[field * m:(field + 1) * m, field] = modes
    return Q.reshape(3 * m, -1).T


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--spectrum", action="store_true")
    args = ap.parse_args()
    n = args.n
    t0 = time.perf_counter()
    disc, w, b, h = separated_state(n)
    s = disc.fields(w[0], w[1])
    print(f"{n} x {n} at t = 300 ({time.perf_counter() - t0:.0f} s): phi from {s.phi.min():.3f} "
          f"to {s.phi.max():.3f}, step h = {h:.3g}")
    rng = np.random.default_rng(0)
    cs = (0.0, h, 10 * h)
    rhs = {c: disc.residual(w, b, c) + 1e-3 * disc.project(rng.standard_normal((3, n, n))) for c in cs}
    disc.adapt_preconditioner(s)
    f0, m0 = disc.preconditioner_coefficients
    print(f"\n1. GMRES iterations, effective coefficients scaled (default: x1, x1); "
          f"columns c = {', '.join(f'{c:.3g}' for c in cs)}")
    for a, bb in ((1, 1), (0.1, 1), (0.3, 1), (3, 1), (1, 0.3), (1, 3), (0.3, 0.3)):
        disc.preconditioner_coefficients = (f0 * a, m0 * bb)
        row = [_count(disc, w, b, c, rhs[c], lambda x, c=c: disc.precondition(x, c)) for c in cs]
        print(f"  mixing x{a:<4} mobility x{bb:<4}: {row}")
    disc.preconditioner_coefficients = (f0, m0)
    print("\n2. frozen-coefficient blend of homogeneous-state inverses")
    for mode in ("right", "left"):
        for nodes in (2, 3, 5):
            blend = _blend(disc, s.phi, nodes, mode)
            row = [_count(disc, w, b, c, rhs[c], lambda x, c=c: blend(x, c)) for c in cs]
            print(f"  {mode:>5}, {nodes} nodes: {row}")
    print("\n3. exact coarse-space correction on the low Fourier modes")
    for nc in (8, 16):
        Q = _coarse_basis(n, nc)
        row = []
        for c in cs:
            AQ = np.stack([disc.jvp(w, Q[:, i].reshape(3, n, n), b, c).ravel() for i in range(Q.shape[1])], axis=1)
            inv = np.linalg.inv(Q.T @ AQ)

            def two_level(r, c=c, AQ=AQ, inv=inv, Q=Q):
                y = inv @ (Q.T @ r.ravel())
                return disc.precondition((r.ravel() - AQ @ y).reshape(3, n, n), c) + (Q @ y).reshape(3, n, n)
            row.append(_count(disc, w, b, c, rhs[c], two_level))
        print(f"  n_c = {nc:>2} ({Q.shape[1]} coarse unknowns): {row}")
    if args.spectrum:
        print("\n4. eigenvalues of the preconditioned Newton matrix (weighted), |lambda| quantiles")
        W = _weights(disc)
        size = 3 * n * n
        for c in cs:
            M = np.empty((size, size))
            for i in range(size):
                e = np.zeros(size)
                e[i] = 1.0
                M[:, i] = (W * disc.precondition(disc.jvp(w, e.reshape(3, n, n) / W, b, c), c)).ravel()
            ev = np.linalg.eigvals(M)
            a = np.abs(ev[np.abs(ev) > 1e-8])
            q = np.quantile(a, [0.01, 0.05, 0.5, 0.95, 0.99])
            print(f"  c = {c:.3g}: min {a.min():.3g}, 1/5/50/95/99 % {np.round(q, 3).tolist()}, max {a.max():.3g}")


if __name__ == "__main__":
    main()
