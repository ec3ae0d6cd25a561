"""Local approximations of the 2D Newton matrix as preconditioners, and the grid scale of a
separated state.

The Fourier-space preconditioner of the 2D solver is exact at homogeneous states only; in
separated states GMRES needs ~100 iterations per Newton correction and more at larger steps
(``bench_twod_preconditioners.py``). The candidate remedy is a solve with the variable
coefficients at the grid scale, i.e. a local (sparse) approximation of the Newton matrix,
factorised directly. This script tests, on the benchmark case's separated state (32 x 32 at
t = 300, as in ``bench_twod_preconditioners.py``), whether any local approximation of the
pseudo-spectral Newton matrix preconditions it, *before* building one in sparse form: every
approximation is assembled densely (32 x 32 x 3 = 3,072 unknowns) and factorised by LAPACK, so
that a failure cannot be blamed on a sparse solver. GMRES to 1e-6 (no restart, 800 iterations
at most) on one random right-hand side, at c = 0, h and 10 h:

1. **truncation**: the exact Newton matrix with every entry coupling points farther apart than
   ``r`` grid spacings (along either axis, periodically) set to zero;
2. **finite-difference twins**: the same discrete model (``Discretisation2D``, unchanged) on a
   grid whose derivatives are finite differences instead of Fourier multipliers - central
   differences (``i sin(kh)/h``), or forward differences in gradients with backward ones in
   divergences (the compact pairing, ``-D_-^T = D_+``, whose Laplacian is the five-point one);
   the kernel ``g`` with the five-point Laplacian. Also with the homogeneous-state symbol
   corrected, ``P^-1 = N_hom^-1 T_hom T^-1`` ("right") or ``T^-1 T_hom N_hom^-1`` ("left");
3. **restricted additive Schwarz** with the exact diagonal blocks of the Newton matrix on
   overlapping square subdomains (``sub`` points plus ``overlap`` on each side).

``--resolution`` also runs the case on 32 x 32 at dx = 0.5 and on 64 x 64 at dx = 0.25 (the
same reference cell) to t = 250 and prints the GMRES iterations per Newton correction between
t = 150 and 250, the largest ratio of the swelling J at neighbouring grid points and the
Fourier spectrum of J by shell (how far the separated state is from being resolved).

    python benchmarks/bench_twod_local.py [--resolution]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_twod import PARAMS, _setup  # noqa: E402
from bench_twod_preconditioners import separated_state  # noqa: E402

from gelphase.twod.discretisation import Discretisation2D  # noqa: E402
from gelphase.twod.grid import ReferenceGrid  # noqa: E402
from gelphase.twod.integrator import KrylovNDF, _weights, initial_state  # noqa: E402
from gelphase.twod.krylov import gmres  # noqa: E402

MAXITER = 800


class DifferenceGrid(ReferenceGrid):
    """A reference grid whose operators are finite differences (as Fourier multipliers):
    ``kind = "central"`` or ``"compact"`` (forward gradients, backward divergences)."""

    def with_differences(self, kind: str) -> DifferenceGrid:
        h1, h2 = self.spacing
        for name in ("real", "complex"):
            ops = self._ops[name]
            K1, K2 = ops["K1"], ops["K2"]
            if kind == "central":
                plus = (1j * np.sin(K1 * h1) / h1, 1j * np.sin(K2 * h2) / h2)
                minus = plus
            else:
                plus = ((np.exp(1j * K1 * h1) - 1) / h1, (np.exp(1j * K2 * h2) - 1) / h2)
                minus = ((1 - np.exp(-1j * K1 * h1)) / h1, (1 - np.exp(-1j * K2 * h2)) / h2)
            lap = (2 / h1) ** 2 * np.sin(K1 * h1 / 2) ** 2 + (2 / h2) ** 2 * np.sin(K2 * h2 / 2) ** 2
            ops["plus"], ops["minus"] = plus, minus
            ops["E_fd"] = 1.0 / (1.0 + self.ell ** 2 * lap)
        return self

    def _apply(self, mult, a):
        return np.fft.irfft2(mult * np.fft.rfft2(a), s=self.shape)

    def gradient(self, a):
        if np.iscomplexobj(a):
            (r1, r2), (i1, i2) = self.gradient(a.real), self.gradient(a.imag)
            return r1 + 1j * i1, r2 + 1j * i2
        p1, p2 = self._ops["real"]["plus"]
        return self._apply(p1, a), self._apply(p2, a)

    def divergence(self, v1, v2):
        if np.iscomplexobj(v1) or np.iscomplexobj(v2):
            v1, v2 = np.asarray(v1, dtype=complex), np.asarray(v2, dtype=complex)
            return self.divergence(v1.real, v2.real) + 1j * self.divergence(v1.imag, v2.imag)
        m1, m2 = self._ops["real"]["minus"]
        return self._apply(m1, v1) + self._apply(m2, v2)

    def smooth(self, a):
        if np.iscomplexobj(a):
            return self.smooth(a.real) + 1j * self.smooth(a.imag)
        return self._apply(self._ops["real"]["E_fd"], a)

    def derivatives_and_smoothed(self, a):
        d1, d2 = self.gradient(a)
        return d1, d2, self.smooth(d1), self.smooth(d2)


def difference_twin(disc: Discretisation2D, kind: str) -> Discretisation2D:
    g = disc.grid
    grid = DifferenceGrid(g.L1, g.L2, g.N1, g.N2, g.ell).with_differences(kind)
    twin = Discretisation2D(PARAMS, grid, disc.base, couple_modulus=disc.couple_modulus)
    twin._blind = disc._blind.copy()  # the same Galerkin projection as the spectral scheme
    return twin


def dense_matrix(disc: Discretisation2D, w, b, c) -> np.ndarray:
    n1, n2 = disc.shape
    size = 3 * n1 * n2
    A = np.empty((size, size))
    for j in range(size):
        e = np.zeros(size)
        e[j] = 1.0
        A[:, j] = disc.jvp(w, e.reshape(3, n1, n2), b, c).ravel()
    return A


def _lu_inverse(disc, T):
    """``x -> Pi T^-1 Pi x`` (``Pi``: the scheme's projection and zero means, the gauge)."""
    n1, n2 = disc.shape
    lu = scipy.linalg.lu_factor(T + 1e-10 * np.abs(T).max() * np.eye(T.shape[0]))

    def gauge(y):
        y = disc.project(y.reshape(3, n1, n2))
        return y - y.mean(axis=(1, 2), keepdims=True)
    return lambda x: gauge(scipy.linalg.lu_solve(lu, gauge(x).ravel()))


def _count(disc, w, b, c, rhs, precondition) -> str:
    res = gmres(lambda v: disc.jvp(w, v, b, c), rhs, precondition, _weights(disc), rtol=1e-6,
                maxiter=MAXITER, restart=MAXITER)
    return str(res.iterations) if res.converged else f"- ({res.residual:.0e})"


def _schwarz(disc, A, sub, overlap):
    n = disc.shape[0]
    size = A.shape[0]
    blocks = []
    for a0 in range(0, n, sub):
        for b0 in range(0, n, sub):
            i1 = np.arange(a0 - overlap, a0 + sub + overlap) % n
            i2 = np.arange(b0 - overlap, b0 + sub + overlap) % n
            points = (i1[:, None] * n + i2[None, :]).ravel()
            own = np.zeros((i1.size, i2.size), bool)
            own[overlap:overlap + sub, overlap:overlap + sub] = True
            idx = np.concatenate([f * n * n + points for f in range(3)])
            Ai = A[np.ix_(idx, idx)]
            lu = scipy.linalg.lu_factor(Ai + 1e-12 * np.abs(Ai).max() * np.eye(idx.size))
            blocks.append((idx, np.tile(own.ravel(), 3), lu))

    def apply(x):
        x = x.ravel()
        y = np.zeros(size)
        for idx, own, lu in blocks:
            yi = scipy.linalg.lu_solve(lu, x[idx])
            y[idx[own]] += yi[own]
        y = disc.project(y.reshape(3, n, n))
        return y - y.mean(axis=(1, 2), keepdims=True)
    return apply


def local_approximations() -> None:
    n = 32
    t0 = time.perf_counter()
    disc, w, b, h = separated_state(n)
    s = disc.fields(w[0], w[1])
    print(f"{n} x {n} at t = 300 ({time.perf_counter() - t0:.0f} s): phi from {s.phi.min():.3f} "
          f"to {s.phi.max():.3f}, step h = {h:.3g}")
    disc.adapt_preconditioner(s)
    mean_state = Discretisation2D(PARAMS, disc.grid, disc.base, couple_modulus=disc.couple_modulus)
    zero = np.zeros_like(w)
    b0 = disc.project(disc.fields(zero[0], zero[1]).J)
    rng = np.random.default_rng(5)
    rhs = disc.project(rng.standard_normal((3, n, n)))
    twins = {kind: difference_twin(disc, kind) for kind in ("central", "compact")}
    print(f"GMRES iterations to 1e-6 ('-': not converged in {MAXITER}, final relative residual)")
    for c in (0.0, h, 10 * h):
        print(f"\nc = {c:.3g}")
        print(f"  Fourier inverse at the effective state (default): "
              f"{_count(disc, w, b, c, rhs, lambda x: disc.precondition(x, c))}")
        A = dense_matrix(disc, w, b, c)
        i = np.arange(n)
        dist = np.minimum(np.abs(i[:, None] - i[None, :]), n - np.abs(i[:, None] - i[None, :]))
        for r in (4, 8, 16):
            near = ((dist[:, None, :, None] <= r) & (dist[None, :, None, :] <= r)).reshape(n * n, n * n)
            T = np.where(np.tile(near, (3, 3)), A, 0.0)
            label = "exact (no truncation)" if r == 16 else f"truncated at r = {r}"
            print(f"  {label}: {_count(disc, w, b, c, rhs, _lu_inverse(disc, T))}")
        for kind, twin in twins.items():
            Tinv = _lu_inverse(disc, dense_matrix(twin, w, b, c))
            right = lambda x, Tinv=Tinv, twin=twin: mean_state.precondition(twin.jvp(zero, Tinv(x), b0, c), c)  # noqa: E731
            left = lambda x, Tinv=Tinv, twin=twin: Tinv(twin.jvp(zero, mean_state.precondition(x, c), b0, c))  # noqa: E731
            print(f"  {kind} difference twin: {_count(disc, w, b, c, rhs, Tinv)}; symbol-corrected "
                  f"right {_count(disc, w, b, c, rhs, right)}, left {_count(disc, w, b, c, rhs, left)}")
        for sub, overlap in ((8, 2), (8, 4), (16, 4)):
            print(f"  restricted additive Schwarz, {sub} x {sub} subdomains, overlap {overlap}: "
                  f"{_count(disc, w, b, c, rhs, _schwarz(disc, A, sub, overlap))}")


def resolution() -> None:
    print("\nresolution: the same reference cell (16 x 16) at two spacings, to t = 250")
    for n, dx in ((32, 0.5), (64, 0.25)):
        disc, J = _setup(n, dx=dx)
        integ = KrylovNDF(disc, 0.0, initial_state(disc, J), rtol=1e-5, atol=1e-7)
        integ.advance(150.0)
        newton0, krylov0 = integ.stats.newton_iterations, integ.stats.krylov_iterations
        integ.advance(250.0)
        st = integ.stats
        z = integ.z.reshape(disc.shape + (4,))
        s = disc.fields(z[..., 1], z[..., 2])
        ratio = max(float(np.max(np.maximum(s.J, np.roll(s.J, 1, a)) / np.minimum(s.J, np.roll(s.J, 1, a))))
                    for a in (0, 1))
        J_hat = np.abs(np.fft.fft2(s.J)) / s.J.size
        m = np.abs(np.fft.fftfreq(n, 1.0 / n))
        shell = np.maximum(m[:, None], m[None, :]).astype(int)
        shells = [float(J_hat[shell == j].max()) for j in (n // 8, n // 4, 3 * n // 8, n // 2 - 1)]
        print(f"  {n} x {n}, dx = {dx}: GMRES per Newton correction from t = 150 to 250: "
              f"{(st.krylov_iterations - krylov0) / (st.newton_iterations - newton0):.0f}; phi from "
              f"{s.phi.min():.3f} to {s.phi.max():.3f}; largest J ratio of neighbours {ratio:.2f}; "
              f"largest |J_hat| at shells N/8, N/4, 3N/8, N/2 - 1: "
              + ", ".join(f"{x:.1e}" for x in shells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", action="store_true", help="also run the resolution comparison")
    args = ap.parse_args()
    local_approximations()
    if args.resolution:
        resolution()


if __name__ == "__main__":
    main()
