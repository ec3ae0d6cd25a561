"""What a sparse direct solve of a local 2D scheme would cost: SuperLU and (if installed) PARDISO.

A local (finite-difference or finite-volume) 2D discretisation has a sparse Newton matrix: each
of ``fields`` unknowns per grid point couples to every unknown of the points within ``radius``
grid spacings (periodic). This script builds random matrices with that sparsity on N x N grids
(random entries plus 30 on the diagonal, so that they are safely non-singular) and times

* ``scipy.sparse.linalg.splu`` (SuperLU, COLAMD column ordering): factorisation, fill, solve;
* MKL PARDISO through ``pypardiso`` (nested-dissection ordering), when it is installed (it is not
  a dependency of gelphase: ``pip install pypardiso`` in a separate environment): analysis with
  the first factorisation, a refactorisation with the same pattern (phase 22), a solve, peak
  memory.

Single-threaded (set ``OMP_NUM_THREADS=1 MKL_NUM_THREADS=1``)::

    python benchmarks/bench_sparse_direct.py [--cases 64:7:1 128:7:1 128:3:2] [--no-superlu]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def local_matrix(n: int, fields: int, radius: int, rng: np.random.Generator) -> sp.csr_matrix:
    size = n * n
    i1, i2 = np.divmod(np.arange(size), n)
    rows, cols = [], []
    for d1 in range(-radius, radius + 1):
        for d2 in range(-radius, radius + 1):
            j = ((i1 + d1) % n) * n + (i2 + d2) % n
            for f in range(fields):
                for g in range(fields):
                    rows.append(f * size + np.arange(size))
                    cols.append(g * size + j)
    r, c = np.concatenate(rows), np.concatenate(cols)
    A = sp.csr_matrix((rng.standard_normal(r.size), (r, c)), shape=(fields * size,) * 2)
    return (A + 30.0 * sp.identity(fields * size)).tocsr()


def superlu(A: sp.csr_matrix, b: np.ndarray) -> str:
    t0 = time.perf_counter()
    lu = spla.splu(A.tocsc(), permc_spec="COLAMD")
    t1 = time.perf_counter()
    x = lu.solve(b)
    t2 = time.perf_counter()
    res = np.linalg.norm(A @ x - b) / np.linalg.norm(b)
    return (f"SuperLU: factor {t1 - t0:.2f} s, fill L+U {(lu.L.nnz + lu.U.nnz) / 1e6:.0f} M, "
            f"solve {1e3 * (t2 - t1):.0f} ms, residual {res:.1e}")


def pardiso(A: sp.csr_matrix, b: np.ndarray, rng: np.random.Generator) -> str:
    import pypardiso

    solver = pypardiso.PyPardisoSolver()
    t0 = time.perf_counter()
    solver.factorize(A)
    t1 = time.perf_counter()
    A2 = A.copy()
    A2.data *= 1.0 + 0.01 * rng.standard_normal(A2.data.size)
    solver.set_phase(22)
    t2 = time.perf_counter()
    solver._call_pardiso(A2, np.zeros_like(b))
    t3 = time.perf_counter()
    solver.set_phase(33)
    solver._call_pardiso(A2, b)
    t4 = time.perf_counter()
    x = solver._call_pardiso(A2, b)
    t5 = time.perf_counter()
    res = np.linalg.norm(A2 @ x - b) / np.linalg.norm(b)
    memory = max(solver.get_iparm(14), solver.get_iparm(15) + solver.get_iparm(16)) / 1e3
    return (f"PARDISO: analysis + factor {t1 - t0:.2f} s, refactor {t3 - t2:.2f} s, solve "
            f"{1e3 * (t4 - t3):.0f} ms (first) / {1e3 * (t5 - t4):.0f} ms, residual {res:.1e}, "
            f"peak memory {memory:.0f} MB")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["64:7:1", "128:7:1", "128:3:2"],
                    help="N:fields:radius")
    ap.add_argument("--no-superlu", action="store_true")
    args = ap.parse_args()
    try:
        import pypardiso  # noqa: F401
        have_pardiso = True
    except ImportError:
        have_pardiso = False
        print("pypardiso is not installed: SuperLU only")
    rng = np.random.default_rng(0)
    for case in args.cases:
        n, fields, radius = (int(x) for x in case.split(":"))
        A = local_matrix(n, fields, radius, rng)
        b = rng.standard_normal(A.shape[0])
        print(f"{n} x {n}, {fields} unknowns per point, radius {radius}: {A.shape[0]} unknowns, "
              f"{A.nnz / 1e6:.1f} M entries", flush=True)
        if not args.no_superlu:
            print("  " + superlu(A, b), flush=True)
        if have_pardiso:
            print("  " + pardiso(A, b, rng), flush=True)


if __name__ == "__main__":
    main()
