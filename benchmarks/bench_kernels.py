"""Residual and Jacobian kernels of every registered law, treatment and flux form.

Times the compiled residual ``f(y)`` and Jacobian of :class:`gelphase.discretisation.
Discretisation` at N grid points against the numpy reference residual
(:func:`gelphase.discretisation.reference_rhs`) in the same process, and prints the compile
time of each kernel pair (the closure factory compiles once per law, treatment and flux form
and process).

    python benchmarks/bench_kernels.py                 # N = 4e4 (paper scale), every combination
    python benchmarks/bench_kernels.py --N 2000 --repeat 50

Timings are the best of ``--repeat`` calls; ratios (numpy / compiled) are what to compare
between machines.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from gelphase import Parameters
from gelphase.discretisation import Discretisation, reference_rhs
from gelphase.grid import PeriodicGrid
from gelphase.model import TREATMENTS, get_law, registered_fluxes, registered_laws


def best(func, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=40_000)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    grid = PeriodicGrid(args.N * 0.5, 0.5)
    rng = np.random.default_rng(1)
    phi = np.clip(0.4 + 0.05 * rng.standard_normal(grid.N), 0.25, 0.6)
    print(f"# N = {grid.N}; times in ms (best of {args.repeat}); compile in s")
    print(f"{'law':>12} {'flux':>4} {'ell':>4} {'stress':>12} {'b':>2} {'compile':>8} "
          f"{'rhs':>8} {'jac':>8} {'numpy':>8} {'numpy/rhs':>9}")
    structures = [(0.0, "paper")] + [(2.0, t) for t in TREATMENTS]
    for law, flux, (ell, stress) in itertools.product(registered_laws(), registered_fluxes(),
                                                      structures):
        p = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=ell, flux=flux, stress=stress,
                       rheology=law, **get_law(law).example)
        disc = Discretisation(p, grid)
        y = disc.consistent_state(phi)
        out = np.empty_like(y)
        t0 = time.perf_counter()
        disc.rhs(y, out)
        jac = disc.jacobian(y)
        compile_time = time.perf_counter() - t0
        t_rhs = best(lambda: disc.rhs(y, out), args.repeat)
        t_jac = best(lambda: disc.jacobian(y, jac), max(3, args.repeat // 3))
        t_ref = best(lambda: reference_rhs(disc, y), max(3, args.repeat // 3))
        print(f"{law:>12} {flux:>4} {ell:>4g} {stress if ell else '-':>12} {disc.n_fields:>2} "
              f"{compile_time:>8.2f} {1e3 * t_rhs:>8.3f} {1e3 * t_jac:>8.3f} {1e3 * t_ref:>8.2f} "
              f"{t_ref / t_rhs:>9.1f}")


if __name__ == "__main__":
    main()
