"""Benchmark of the vectorised linear stability analysis (:mod:`gelphase.stability`).

Times :func:`gelphase.stability.phase_diagram` on a 1000 x 1000 grid (phi_mean x chi, 10^6
points) for both stress laws and both flux forms, and compares it with a brute-force numpy
scan of s(k) on a k grid, run in the same process on a subset of the points and scaled to
10^6 points. Also reports the accuracy of the brute-force k* against the closed forms.

Run with ``.venv/bin/python benchmarks/bench_stability.py [--n-k 400] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gelphase import stability as st


def brute_force(kw: dict, k: np.ndarray, chunk: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """k* and s(k*) by scanning s on the grid ``k`` (broadcast in chunks of points)."""
    n = np.broadcast(*[np.asarray(v) for v in kw.values() if not isinstance(v, str)]).size
    flat = {name: (np.broadcast_to(v, (n,)) if not isinstance(v, str) else v)
            for name, v in kw.items()}
    k_star = np.empty(n)
    s_max = np.empty(n)
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        part = {name: (v[sl, None] if not isinstance(v, str) else v) for name, v in flat.items()}
        s = st.growth_rate(k[None, :], part)
        i = np.argmax(s, axis=1)
        k_star[sl] = k[i]
        s_max[sl] = s[np.arange(s.shape[0]), i]
    return k_star, s_max


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="grid points per axis")
    parser.add_argument("--n-k", type=int, default=400, help="k grid of the brute-force scan")
    parser.add_argument("--subset", type=int, default=20000, help="points for the scan")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    phi = np.linspace(0.02, 0.98, args.n)
    chi = np.linspace(1.8, 4.0, args.n)
    npts = phi.size * chi.size
    print(f"phase_diagram on {args.n} x {args.n} = {npts:.0e} points "
          f"(G = K = 0.01, ell = 2, phi0 = 1); best of {args.repeat}")
    rng = np.random.default_rng(0)
    for flux in ("A", "B"):
        for stress in ("paper", "variational"):
            base = dict(G=0.01, K=0.01, ell=2.0, flux=flux, stress=stress)
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                ds = st.phase_diagram(base, phi_mean=phi, chi=chi)
                times.append(time.perf_counter() - t0)
            t_fast = min(times) / npts * 1e6

            idx = rng.choice(npts, size=min(args.subset, npts), replace=False)
            P, C = np.meshgrid(phi, chi, indexing="ij")
            kw = dict(base, phi_mean=P.ravel()[idx], chi=C.ravel()[idx])
            kmax = float(np.nanmax(ds["k2"].values)) * 1.05
            kgrid = np.linspace(0.0, kmax, args.n_k)
            t0 = time.perf_counter()
            k_bf, s_bf = brute_force(kw, kgrid)
            t_bf = (time.perf_counter() - t0) / idx.size * 1e6
            k_ex = ds["k_star"].values.ravel()[idx]
            unstable = ds["case"].values.ravel()[idx] <= 2
            missed = unstable & (s_bf <= 0)  # band narrower than the k spacing
            found = unstable & ~missed
            err = np.max(np.abs(k_bf[found] - k_ex[found])) if found.any() else 0.0
            counts = np.bincount(ds["case"].values.ravel(), minlength=5)[1:]
            print(f"  flux {flux}, {stress:11s}: {t_fast:6.3f} s per 1e6 points; brute force "
                  f"({args.n_k} k values) {t_bf:6.2f} s per 1e6 points = {t_bf / t_fast:4.0f}x "
                  f"slower; the scan's k* is off by up to {err:.1e} and it misses "
                  f"{missed.sum()} of {unstable.sum()} unstable points; "
                  f"cases 1-4: {counts.tolist()}")

if __name__ == "__main__":
    main()
