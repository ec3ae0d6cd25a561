"""Sparse Newton matrices of the local 2D scheme: assembly, and SuperLU against MKL PARDISO.

Part 1 (``--parts 1``): the gauged extended Newton matrix of the local scheme
(:class:`gelphase.twod.local.problem.LocalProblem2D`, benchmark case: phi_mean 0.4, chi 3,
G = K = 0.05, ell 2, isotropic cell, dx 0.5) at a random state (displacement 0.05, pressure 0.1,
standard normal) with c = 1, on N x N grids. Per grid: the assembly time (coloured complex-step
derivatives), the factorisation and solve times of SuperLU (scipy, COLAMD) and of PARDISO
(pypardiso), their ratio, and the two solutions' distance relative to max |x|.

Part 2 (``--parts 2``): the same run from noise (seed 0, noise 1e-3, rtol 1e-5) with either
factorisation, side by side: steps, Newton, GMRES iterations per Newton, wall time and the
largest difference of phi at the end.

Part 3 (``--parts 3``): the coloured assembly with the per-field reach
(:data:`gelphase.twod.local.scheme.FIELD_REACH`: 3 for the displacement, 1 for the other fields)
against one reach of 3 for every field, best of 3 in one process: times and the largest
difference of the two matrices.

Part 4 (``--parts 4``): the benchmark case on ``--run-size`` points to ``--t-end`` with SuperLU,
refactorising after a change of c alone from the assembled matrix (``REUSE_ASSEMBLY``, the default)
and with a new assembly at the current iterate: counts, wall time, largest difference of phi.

    OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python benchmarks/bench_local_solvers.py [--sizes 16 32 48 64]
        [--parts 1 2] [--run-size 32] [--t-end 300]

Parts 1 and 2 need the optional package pypardiso (``pip install 'gelphase[pardiso]'``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import gelphase.twod.local.sparse as sparse
from gelphase.twod import simulate
from gelphase.twod.grid import ReferenceGrid
import gelphase.twod.local.problem as problem_module
from gelphase.twod.local.problem import _FACTORISATIONS, LocalProblem2D

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)


def part1(sizes) -> None:
    print("part 1: factorisation of the local Newton matrix at a random state, c = 1")
    print(f"{'N':>4} {'unknowns':>9} {'nnz':>9} {'assembly':>9} {'SuperLU':>9} {'solve':>7} "
          f"{'PARDISO':>9} {'solve':>7} {'ratio':>6} {'|dx|/|x|':>9}")
    for n in sizes:
        grid = ReferenceGrid(0.5 * n, 0.5 * n, n, n, ell=PARAMS["ell"])
        problem = LocalProblem2D(PARAMS, grid, "isotropic")
        rng = np.random.default_rng(0)
        w = np.stack([0.05 * rng.standard_normal(grid.shape), 0.05 * rng.standard_normal(grid.shape),
                      0.1 * rng.standard_normal(grid.shape)])
        b = problem.local.fields(w[0], w[1]).Jn
        t0 = time.perf_counter()
        M = problem.local.newton_matrix(w, b, 1.0, gauge=True)
        t_asm = time.perf_counter() - t0
        rhs = rng.standard_normal(M.shape[0])
        times, xs = {}, {}
        for name in ("superlu", "pardiso"):
            t0 = time.perf_counter()
            lu = _FACTORISATIONS[name](M)
            t1 = time.perf_counter()
            xs[name] = lu.solve(rhs)
            t2 = time.perf_counter()
            times[name] = (t1 - t0, t2 - t1)
            lu.close()
        dist = np.max(np.abs(xs["superlu"] - xs["pardiso"])) / np.max(np.abs(xs["superlu"]))
        print(f"{n:4d} {M.shape[0]:9d} {M.nnz:9d} {t_asm:8.2f}s {times['superlu'][0]:8.2f}s "
              f"{times['superlu'][1]:6.3f}s {times['pardiso'][0]:8.2f}s {times['pardiso'][1]:6.3f}s "
              f"{times['superlu'][0] / times['pardiso'][0]:6.1f} {dist:9.1e}", flush=True)


def part2(n: int, t_end: float) -> None:
    print(f"part 2: the benchmark case on {n} x {n} from noise to t = {t_end:g}, both factorisations")
    runs = {}
    for name in ("superlu", "pardiso"):
        t0 = time.perf_counter()
        ds = simulate(PARAMS, L=(0.5 * n, 0.5 * n), dx=0.5, t_end=t_end, seed=0, scheme="local",
                      linear_solver=name, rtol=1e-5, atol=1e-7, progress=False)
        wall = time.perf_counter() - t0
        a = ds.attrs
        runs[name] = (ds, wall)
        phi = ds.phi.values[-1]
        print(f"   {name:8s}: {a['stats_steps']} steps, {a['stats_newton_iterations']} Newton, "
              f"{a['stats_krylov_iterations'] / a['stats_newton_iterations']:.1f} GMRES per Newton, "
              f"phi {phi.min():.3f}-{phi.max():.3f}, wall {wall:.0f} s", flush=True)
    diff = np.max(np.abs(runs["superlu"][0].phi.values[-1] - runs["pardiso"][0].phi.values[-1]))
    print(f"   wall time superlu / pardiso: {runs['superlu'][1] / runs['pardiso'][1]:.2f}x; "
          f"max |phi difference| at t = {t_end:g}: {diff:.1e}")


def _random_state(problem, n):
    rng = np.random.default_rng(0)
    w = np.stack([0.05 * rng.standard_normal((n, n)), 0.05 * rng.standard_normal((n, n)),
                  0.1 * rng.standard_normal((n, n))])
    return w, problem.local.fields(w[0], w[1]).Jn


def part3(sizes) -> None:
    print("part 3: assembly with the per-field reach against one reach for every field (best of 3)")
    per_field = sparse.FIELD_REACH
    for n in sizes:
        problem = LocalProblem2D(PARAMS, ReferenceGrid(0.5 * n, 0.5 * n, n, n, ell=PARAMS["ell"]),
                                 "isotropic")
        w, b = _random_state(problem, n)
        best, mats = {}, {}
        for _ in range(3):
            for name, reach in (("per-field", per_field), ("uniform", (max(per_field),) * len(per_field))):
                sparse.FIELD_REACH = reach
                t0 = time.perf_counter()
                mats[name] = problem.local.newton_matrix(w, b, 1.0)
                best[name] = min(best.get(name, np.inf), time.perf_counter() - t0)
        sparse.FIELD_REACH = per_field
        diff = abs(mats["per-field"] - mats["uniform"]).max()
        print(f"   {n} x {n}: per-field {best['per-field']:.2f} s, uniform {best['uniform']:.2f} s, "
              f"ratio {best['uniform'] / best['per-field']:.2f}, largest difference {diff:.1e}",
              flush=True)


def part4(n: int, t_end: float) -> None:
    print(f"part 4: the benchmark case on {n} x {n} to t = {t_end:g}, reusing the assembly after a "
          "change of c or not")
    runs = {}
    for reuse in (True, False):
        problem_module.REUSE_ASSEMBLY = reuse
        t0 = time.perf_counter()
        ds = simulate(PARAMS, L=(0.5 * n, 0.5 * n), dx=0.5, t_end=t_end, seed=0, scheme="local",
                      rtol=1e-5, atol=1e-7, progress=False)
        runs[reuse] = (ds, time.perf_counter() - t0)
        a = ds.attrs
        print(f"   reuse {str(reuse):5s}: {a['stats_steps']} steps, {a['stats_newton_iterations']} Newton, "
              f"{a['stats_krylov_iterations'] / a['stats_newton_iterations']:.1f} GMRES per Newton, "
              f"{a['stats_factorizations']} factorisations, wall {runs[reuse][1]:.0f} s", flush=True)
    problem_module.REUSE_ASSEMBLY = True
    diff = np.max(np.abs(runs[True][0].phi.values[-1] - runs[False][0].phi.values[-1]))
    print(f"   wall time without / with reuse: {runs[False][1] / runs[True][1]:.2f}x; "
          f"max |phi difference| at t = {t_end:g}: {diff:.1e}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 48, 64])
    ap.add_argument("--parts", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--run-size", type=int, default=32)
    ap.add_argument("--t-end", type=float, default=300.0)
    args = ap.parse_args()
    if 1 in args.parts:
        part1(args.sizes)
    if 2 in args.parts:
        part2(args.run_size, args.t_end)
    if 3 in args.parts:
        part3(args.sizes)
    if 4 in args.parts:
        part4(args.run_size, args.t_end)


if __name__ == "__main__":
    main()
