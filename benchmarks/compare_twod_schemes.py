"""The two 2D discretisations against each other: pseudo-spectral and local (P1) on the same run.

gelphase has two independent discretisations of the 2D model (``docs/model2d.md`` sections 10
and 11): the pseudo-spectral scheme (Fourier collocation, Newton-Krylov with a Fourier-space
preconditioner) and the local scheme (P1 triangles, sparse LU). Both reduce to the 1D model and
match the dispersion relation; this script checks them against each other where neither check
reaches: a genuinely 2D, strongly non-linear run (finite strains, shear, domains formed).

Case: phi_mean 0.4, chi 3, G = K = 0.05, ell 2 (variational stress, flux A), an isotropic square
cell of ``--wavelengths`` fastest-growing wavelengths (2 pi / k* = 4.16 reference units, from
the 2D stability analysis), from a smooth initial field (three Fourier modes of amplitude 0.01,
so that every grid samples the same field exactly), on n x n points for each n of ``--sizes``.
For each run it prints the observables of a morphology map at the last output time
(:func:`gelphase.twod.analysis.analyse`). At every output time it prints, per n, the largest difference of phi between the schemes at the
points of the coarsest grid and the difference of their free energies, with the observed orders
between consecutive n; each scheme's own change from one n to the next; and the local scheme's
free energy extrapolated from its two finest grids (Richardson, order 2) against the spectral one.

Usage (one core per run; the local scheme on 64 x 64 takes about 8 minutes with SuperLU, less
with ``--linear-solver pardiso``)::

    OMP_NUM_THREADS=1 python benchmarks/compare_twod_schemes.py [--sizes 16,32,64]
        [--times 20,40,60,80] [--wavelengths 2] [--linear-solver superlu|pardiso] [--rtol 1e-8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gelphase.twod import simulate
from gelphase.twod import stability as stability_2d
from gelphase.twod.analysis import MORPHOLOGIES, analyse

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0, stress="variational")
#: most unstable reference wavenumber of PARAMS in the isotropic cell (1.5098)
K_STAR = float(stability_2d.summary(PARAMS, base="isotropic", direction=1)["k_star"])


def initial_field(n: int, L: float) -> np.ndarray:
    """Three Fourier modes of the cell on ``n x n`` points, with the cell's mean swelling."""
    X = np.arange(n) * L / n
    X1, X2 = np.meshgrid(X, X, indexing="ij")
    k = 2 * np.pi / L
    m = max(1, round(L * K_STAR / (2 * np.pi)))  # the mode nearest k*
    phi = 0.4 + 0.01 * (np.cos(m * k * X1) + 0.8 * np.cos(m * k * X2 + 0.4)
                        + 0.6 * np.cos(k * (X1 + m * X2) + 1.0))
    return 1.0 / (1.0 / phi - np.mean(1.0 / phi) + 1.0 / PARAMS["phi_mean"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="16,32,64", help="grid points per side, increasing")
    ap.add_argument("--times", default="20,40,60,80", help="output times")
    ap.add_argument("--wavelengths", type=int, default=2, help="fastest-growing wavelengths per side")
    ap.add_argument("--linear-solver", default="superlu", help="sparse LU of the local scheme")
    ap.add_argument("--rtol", type=float, default=1e-8)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    times = [0.0] + [float(t) for t in args.times.split(",")]
    L = args.wavelengths * 2 * np.pi / K_STAR
    print(f"cell {L:.4f} x {L:.4f} (reference), sizes {sizes}, rtol {args.rtol:g}, "
          f"atol {args.rtol / 100:g}, local scheme with {args.linear_solver}")
    runs = {}
    for n in sizes:
        for scheme in ("spectral", "local"):
            options = {"linear_solver": args.linear_solver} if scheme == "local" else {}
            start = time.perf_counter()
            runs[scheme, n] = simulate(PARAMS, L=(L, L), dx=L / n, times=times,
                                       initial=initial_field(n, L), scheme=scheme,
                                       progress=False, rtol=args.rtol, atol=args.rtol / 100,
                                       **options)
            ds = runs[scheme, n]
            a = analyse(ds).isel(time=-1)
            print(f"  {scheme:8s} n = {n:3d}: {time.perf_counter() - start:6.1f} s; at t = "
                  f"{times[-1]:g}: phi in [{float(ds.phi[-1].min()):.3f}, "
                  f"{float(ds.phi[-1].max()):.3f}], F = {float(ds.free_energy[-1]):.6f}, "
                  f"{MORPHOLOGIES[int(a.morphology)]}, {int(a.domain_count)} solvent-rich and "
                  f"{int(a.network_domain_count)} network-rich domains, peak wavelength "
                  f"{float(a.peak_wavelength):.3f}", flush=True)

    n0 = sizes[0]

    def phi_at_coarse(scheme: str, n: int) -> np.ndarray:
        s = n // n0
        return runs[scheme, n].phi.values[:, ::s, ::s]

    def orders(values: list[np.ndarray]) -> str:
        return "  ".join(np.array2string(np.log2(a / b), precision=2)
                         for a, b in zip(values[:-1], values[1:]))

    print(f"times {times}")
    print("spectral against local, largest |phi difference| at the coarsest grid's points:")
    dphi = [np.abs(phi_at_coarse("spectral", n) - phi_at_coarse("local", n)).max(axis=(1, 2))
            for n in sizes]
    for n, d in zip(sizes, dphi):
        print(f"  n = {n:3d}: {np.array2string(d, precision=3)}")
    print(f"  observed orders (t > 0): {orders([d[1:] for d in dphi])}")
    print("spectral against local, |free energy difference|:")
    dF = [np.abs(runs["spectral", n].free_energy.values - runs["local", n].free_energy.values)
          for n in sizes]
    for n, d in zip(sizes, dF):
        print(f"  n = {n:3d}: {np.array2string(d, precision=3)}")
    print(f"  observed orders: {orders(dF)}")
    for scheme in ("spectral", "local"):
        print(f"{scheme}: largest |phi change| from one n to the next, at the coarsest grid's points:")
        for a, b in zip(sizes[:-1], sizes[1:]):
            d = np.abs(phi_at_coarse(scheme, a) - phi_at_coarse(scheme, b)).max(axis=(1, 2))
            print(f"  n = {a:3d} -> {b:3d}: {np.array2string(d, precision=3)}")
    if len(sizes) >= 2:
        a, b = sizes[-2], sizes[-1]
        Fa, Fb = (runs["local", n].free_energy.values for n in (a, b))
        extrapolated = Fb + (Fb - Fa) * (a / b) ** 2 / (1 - (a / b) ** 2)
        spectral = runs["spectral", b].free_energy.values
        print(f"local free energy extrapolated from n = {a}, {b} (order 2) against spectral n = {b}:")
        print(f"  extrapolated {np.array2string(extrapolated, precision=6)}")
        print(f"  spectral     {np.array2string(spectral, precision=6)}")
        print(f"  relative difference {np.array2string(np.abs(extrapolated / spectral - 1), precision=2)}")


if __name__ == "__main__":
    main()
