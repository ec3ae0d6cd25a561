"""Grid convergence of 2D patterns: the same cell and initial state at dx = 0.5 and dx = 0.25.

The reference grid of a 2D run under-resolves the swollen, solvent-rich phase of a separated
state (``docs/twod.md``, "Resolution"). This script measures what that does to the observables
the morphology map reports. For each point it runs the 16 x 16 reference cell (isotropic, chi 3,
ell 2, noise 1e-3) to ``--t-end`` on 32 x 32 points (dx = 0.5) and on 64 x 64 points
(dx = 0.25). Both grids start from the same initial field: the noise of the coarse grid without
its Nyquist lines, interpolated exactly (Fourier zero-padding) to the fine grid. At each output
time it compares (``gelphase.twod.analysis.analyse``):

- the morphology;
- the domain counts of both phases;
- the lab-frame peak wavelength;
- the free energy per reference area;
- the grid-scale share of the swelling.

Usage (one core per run; about 1-2 minutes per coarse run and 10-20 per fine run)::

    OMP_NUM_THREADS=1 python benchmarks/bench_twod_resolution.py [--points 0.3:0.01 0.5:0.01 0.6:0.1]
                                                                  [--t-end 300] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import gelphase
from gelphase.twod.analysis import MORPHOLOGIES, analyse

CELL = 16.0
SIZES = ((32, 0.5), (64, 0.25))


def shared_noise(seed: int, n: int = 32) -> np.ndarray:
    """Standard normal noise on ``n x n`` points without its Nyquist lines (so that it is a
    trigonometric polynomial that every finer grid represents exactly)."""
    xi = np.random.default_rng(seed).standard_normal((n, n))
    xi_hat = np.fft.fft2(xi)
    xi_hat[n // 2, :] = 0.0
    xi_hat[:, n // 2] = 0.0
    return np.fft.ifft2(xi_hat).real


def on_grid(xi: np.ndarray, n: int) -> np.ndarray:
    """``xi`` (coarse, without Nyquist lines) on ``n x n`` points by Fourier zero-padding."""
    m = xi.shape[0]
    if n == m:
        return xi
    xi_hat = np.fft.fftshift(np.fft.fft2(xi))
    pad = (n - m) // 2
    big = np.zeros((n, n), dtype=complex)
    big[pad:pad + m, pad:pad + m] = xi_hat
    return np.fft.ifft2(np.fft.ifftshift(big)).real * (n / m) ** 2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", nargs="+", default=["0.3:0.01", "0.5:0.01", "0.6:0.1"],
                    help="phi_mean:G (G = K)")
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    xi = shared_noise(args.seed)
    times = [0.0, 0.25 * args.t_end, 0.5 * args.t_end, 0.75 * args.t_end, args.t_end]
    for point in args.points:
        phi_mean, G = (float(x) for x in point.split(":"))
        params = dict(phi_mean=phi_mean, chi=3.0, G=G, K=G, ell=2.0)
        print(f"\nphi_mean = {phi_mean:g}, G = K = {G:g}")
        print(f"  {'grid':>9} {'t':>6} {'morphology':>17} {'solvent/network domains':>24} "
              f"{'peak wavelength':>16} {'F per area':>12} {'grid-scale share':>17} {'wall s':>7}")
        for n, dx in SIZES:
            t0 = time.perf_counter()
            try:
                ds = gelphase.simulate(params, L=(CELL, CELL), dx=dx, times=times,
                                       initial=phi_mean + 1e-3 * on_grid(xi, n), progress=False)
            except gelphase.SimulationError as exc:
                print(f"  {n:>4} x {n:<3} failed: {exc}")
                continue
            wall = time.perf_counter() - t0
            out = analyse(ds)
            for k, t in enumerate(out.time.values):
                print(f"  {n:>4} x {n:<3} {t:>6g} {MORPHOLOGIES[int(out.morphology[k])]:>17} "
                      f"{int(out.domain_count[k]):>12d} / {int(out.network_domain_count[k]):<11d}"
                      f"{float(out.peak_wavelength[k]):>16.3f} "
                      f"{float(ds.free_energy[k]) / CELL ** 2:>12.6f} "
                      f"{float(ds.grid_scale_fraction[k]):>17.3g} "
                      f"{wall if k == len(times) - 1 else float('nan'):>7.0f}", flush=True)


if __name__ == "__main__":
    main()
