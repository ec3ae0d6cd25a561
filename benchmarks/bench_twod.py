"""2D solver benchmarks: cost per step against grid size, and the linear solvers compared.

Part 1 times the pieces of a Newton-Krylov step (residual, Jacobian-vector product, Fourier
preconditioner) on N x N grids and prints each as a multiple of one ``rfft2`` + ``irfft2``
pair of the same grid, measured in the same process (machine noise cancels in the ratio).

Part 2 integrates the benchmark case (phi_mean 0.4, chi 3, G = K = 0.05, ell 2, isotropic cell,
noise 1e-3) from t = 0 to ``--t-end`` on N x N grids with the Fourier preconditioner re-linearised
per step (``adaptive``, the default) and fixed at the mean state (``mean``), and prints steps,
Newton and GMRES iterations and wall time, with the ratio of the two.

Part 3 solves one Newton system on ``--direct-size`` (default 24) with GMRES and with a dense
direct solve of the assembled Jacobian (a pseudo-spectral Jacobian is dense, so no sparse
direct solver applies) and reports both times and the size of the dense matrix.

Part 4 runs the case to a separated state (``--separated-time``, default 300) and counts GMRES
iterations of one Newton system there for both preconditioners and three step coefficients.

Part 5 runs the same case with complex-step and with difference-quotient Jacobian-vector
products in the steps and compares counts, wall time and the final fields.

    python benchmarks/bench_twod.py [--sizes 32 64 128] [--t-end 60] [--parts 1 2 3 4 5]
                                    [--direct-size 24] [--separated-size 32]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg

from gelphase.twod.discretisation import Discretisation2D
from gelphase.twod.grid import ReferenceGrid
from gelphase.twod.integrator import KrylovNDF, _weights, consistent_state, initial_state
from gelphase.twod.krylov import gmres

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)


def _best(f, repeat=7, number=5):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def _setup(n, dx=0.5, seed=0):
    grid = ReferenceGrid(n * dx, n * dx, n, n, ell=PARAMS["ell"])
    disc = Discretisation2D(PARAMS, grid, "isotropic")
    rng = np.random.default_rng(seed)
    phi = PARAMS["phi_mean"] + 1e-3 * rng.standard_normal(grid.shape)
    J = disc.phi0 / phi
    J += disc.J_mean - J.mean()
    return disc, J


def part1(sizes):
    print("part 1: cost per call, in units of one rfft2 + irfft2 pair of the same grid")
    print(f"{'N':>5} {'fft pair [ms]':>14} {'residual':>9} {'jvp':>7} {'precond':>8}")
    for n in sizes:
        disc, J = _setup(n)
        rng = np.random.default_rng(1)
        w = 1e-2 * rng.standard_normal((3, n, n))
        v = rng.standard_normal((3, n, n))
        b = disc.project(J)
        a = rng.standard_normal((n, n))
        base = _best(lambda: np.fft.irfft2(np.fft.rfft2(a), s=(n, n)))
        res = _best(lambda: disc.residual(w, b, 0.5))
        jvp = _best(lambda: disc.jvp(w, v, b, 0.5))
        pre = _best(lambda: disc.precondition(v, 0.5))
        print(f"{n:>5} {base * 1e3:>14.3f} {res / base:>9.1f} {jvp / base:>7.1f} {pre / base:>8.1f}")


def _integrate(n, t_end, adaptive):
    disc, J = _setup(n)
    z0 = initial_state(disc, J)
    integ = KrylovNDF(disc, 0.0, z0, rtol=1e-5, atol=1e-7, adaptive_preconditioner=adaptive)
    t0 = time.perf_counter()
    z = integ.advance(t_end)
    wall = time.perf_counter() - t0
    phi = disc.phi0 / disc.fields(z[..., 1], z[..., 2]).J
    return integ.stats, wall, float(np.ptp(phi))


def part2(sizes, t_end):
    print(f"\npart 2: noise to t = {t_end:g} (isotropic cell, dx = 0.5)")
    print(f"{'N':>5} {'precond':>9} {'steps':>6} {'newton':>7} {'gmres':>7} {'gmres/newton':>13} "
          f"{'wall [s]':>9} {'ms/step':>8} {'ptp phi':>8}")
    for n in sizes:
        walls = {}
        for adaptive in (True, False):
            stats, wall, spread = _integrate(n, t_end, adaptive)
            name = "adaptive" if adaptive else "mean"
            walls[name] = wall
            print(f"{n:>5} {name:>9} {stats.steps:>6} {stats.newton_iterations:>7} "
                  f"{stats.krylov_iterations:>7} {stats.krylov_iterations / stats.newton_iterations:>13.1f} "
                  f"{wall:>9.2f} {wall / stats.steps * 1e3:>8.1f} {spread:>8.4f}")
        print(f"{n:>5} mean / adaptive wall time: {walls['mean'] / walls['adaptive']:.2f}")


def part3(n):
    print(f"\npart 3: one Newton system on {n} x {n} (c = 1, a separating state): GMRES against dense LU")
    disc, J = _setup(n)
    rng = np.random.default_rng(2)
    J = disc.J_mean * (1 + 0.1 * rng.standard_normal(disc.shape))
    J += disc.J_mean - J.mean()
    w = consistent_state(disc, J)
    b = disc.project(J)
    r = disc.residual(w, b, 1.0)
    weights = _weights(disc)
    t0 = time.perf_counter()
    res = gmres(lambda v: disc.jvp(w, v, b, 1.0), -r, lambda x: disc.precondition(x, 1.0),
                weights, rtol=1e-8, maxiter=500)
    t_gmres = time.perf_counter() - t0
    size = r.size
    t0 = time.perf_counter()
    A = np.empty((size, size))
    for i in range(size):
        e = np.zeros(size)
        e[i] = 1.0
        A[:, i] = disc.jvp(w, e.reshape(r.shape), b, 1.0).ravel()
    t_assemble = time.perf_counter() - t0
    # the gauge modes (means, Nyquist lines) are fixed by the least-squares solution
    t0 = time.perf_counter()
    # complete orthogonal factorisation with column pivoting (LAPACK gelsy): the dense direct
    # solve that also handles the gauge modes
    x = scipy.linalg.lstsq(A, -r.ravel(), cond=1e-12, lapack_driver="gelsy",
                           overwrite_a=True, check_finite=False)[0]
    t_lu = time.perf_counter() - t0
    del A
    diff = np.max(np.abs(disc.jvp(w, res.x, b, 1.0) + r))
    diff_direct = np.max(np.abs(disc.jvp(w, x.reshape(r.shape), b, 1.0) + r))
    print(f"  GMRES: {res.iterations} iterations, {t_gmres:.3f} s, residual {diff:.1e}")
    print(f"  dense: assembly {t_assemble:.2f} s + solve {t_lu:.2f} s, residual {diff_direct:.1e}; "
          f"dense / GMRES time: {(t_assemble + t_lu) / t_gmres:.0f}")
    print(f"  dense matrix {size ** 2 * 8 / 1e9:.2f} GB, solve rate {4 / 3 * size ** 3 / t_lu / 1e9:.1f} GFlop/s "
          f"(4/3 n^3 flops)")


def part4(n, t_sep):
    print(f"\npart 4: GMRES iterations in a separated state ({n} x {n}, the case run to t = {t_sep:g})")
    disc, J = _setup(n)
    z0 = initial_state(disc, J)
    integ = KrylovNDF(disc, 0.0, z0, rtol=1e-5, atol=1e-7)
    integ.advance(t_sep)
    z = integ.z.reshape(disc.shape + (4,))
    w = np.moveaxis(z[..., 1:], -1, 0).copy()
    b = z[..., 0].copy()
    s = disc.fields(w[0], w[1])
    print(f"  phi from {s.phi.min():.3f} to {s.phi.max():.3f}; step size h = {integ.h:.3g}")
    weights = _weights(disc)
    rng = np.random.default_rng(0)
    mean_state = disc.preconditioner_coefficients
    print(f"{'c':>10} {'effective-state':>16} {'mean-state':>11}")
    for c in (0.0, integ.h, 10 * integ.h):
        rhs = disc.residual(w, b, c) + 1e-3 * disc.project(rng.standard_normal((3, n, n)))
        counts = []
        for adaptive in (True, False):
            if adaptive:
                disc.adapt_preconditioner(s)
            else:
                pb = disc.phi_mean
                disc.preconditioner_coefficients = (1 / pb + 1 / (1 - pb) - 2 * disc.chi, 1 - pb)
            res = gmres(lambda v: disc.jvp(w, v, b, c), rhs, lambda x: disc.precondition(x, c),
                        weights, rtol=1e-6, maxiter=800, restart=800)
            counts.append(res.iterations if res.converged else -1)
        print(f"{c:>10.3g} {counts[0]:>16} {counts[1]:>11}")
    disc.preconditioner_coefficients = mean_state


def part5(n, t_end):
    print(f"\npart 5: Jacobian-vector products in the steps, noise to t = {t_end:g} on {n} x {n}")
    print(f"{'product':>13} {'steps':>6} {'newton':>7} {'gmres':>7} {'wall [s]':>9} {'ms/gmres':>9}")
    out = {}
    for product in ("complex-step", "difference"):
        disc, J = _setup(n)
        z0 = initial_state(disc, J)
        integ = KrylovNDF(disc, 0.0, z0, rtol=1e-5, atol=1e-7, jacobian_product=product)
        t0 = time.perf_counter()
        z = integ.advance(t_end)
        wall = time.perf_counter() - t0
        st = integ.stats
        out[product] = (wall, disc.phi0 / disc.fields(z[..., 1], z[..., 2]).J, st)
        print(f"{product:>13} {st.steps:>6} {st.newton_iterations:>7} {st.krylov_iterations:>7} "
              f"{wall:>9.1f} {wall / st.krylov_iterations * 1e3:>9.2f}")
    (w_cs, phi_cs, _), (w_fd, phi_fd, _) = out["complex-step"], out["difference"]
    print(f"  complex-step / difference wall time: {w_cs / w_fd:.2f}; "
          f"max |phi difference| at t = {t_end:g}: {np.max(np.abs(phi_cs - phi_fd)):.1e} "
          f"(phi from {phi_cs.min():.3f} to {phi_cs.max():.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128])
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--direct-size", type=int, default=24)
    ap.add_argument("--separated-size", type=int, default=32)
    ap.add_argument("--separated-time", type=float, default=300.0)
    ap.add_argument("--parts", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    args = ap.parse_args()
    if 1 in args.parts:
        part1(args.sizes)
    if 2 in args.parts:
        part2(args.sizes, args.t_end)
    if 3 in args.parts:
        part3(args.direct_size)
    if 4 in args.parts:
        part4(args.separated_size, args.separated_time)
    if 5 in args.parts:
        part5(args.separated_size, args.separated_time)


if __name__ == "__main__":
    main()
