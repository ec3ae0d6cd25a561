"""Residual and Jacobian kernel cost of the neo-Hookean cases, for comparing two source trees.

Run it with each tree first on the path, alternately, and compare the printed times (ms, best
of 200 residuals and 50 Jacobians at N = 4e4):

    PYTHONPATH=/path/to/old/src .venv/bin/python benchmarks/compare_kernels_across_trees.py
    PYTHONPATH=src .venv/bin/python benchmarks/compare_kernels_across_trees.py
"""

from __future__ import annotations

import time

import numpy as np

from gelphase import Parameters
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid


def best(func, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        out.append(time.perf_counter() - t0)
    return min(out)


def main() -> None:
    for kw in (dict(ell=0.0), dict(ell=2.0), dict(ell=2.0, stress="variational")):
        p = Parameters(phi_mean=0.4, chi=3.0, G=0.02, K=0.01, **kw)
        disc = Discretisation(p, PeriodicGrid(20000.0, 0.5))
        rng = np.random.default_rng(1)
        y = disc.consistent_state(0.4 + 0.05 * rng.standard_normal(disc.n_points))
        out = np.empty_like(y)
        jac = disc.jacobian(disc.rhs(y, out) * 0 + y)
        t_rhs = best(lambda: disc.rhs(y, out), 200)
        t_jac = best(lambda: disc.jacobian(y, jac), 50)
        print(f"{kw}: residual {1e3 * t_rhs:.3f} ms, Jacobian {1e3 * t_jac:.3f} ms")


if __name__ == "__main__":
    main()
