"""How wide are the interfaces of a separated 2D state in the reference and in the lab frame?

Runs the benchmark case (phi_mean 0.4, chi 3, G = K = 0.05, ell 2, isotropic cell, seed 1,
noise 1e-3, rtol 1e-5) with the spectral scheme on a 16 x 16 reference cell at each ``--dx`` to
``--t-end`` and measures, at the end:

- the principal stretches (square roots of the eigenvalues of C = F^T F, F from the spectral
  derivative of the stored positions) at the interface points (0.3 < phi < 0.6), in the swollen
  phase (phi < 0.2) and in the collapsed phase (phi > 0.8);
- the interface width in each frame: 0.7 (phi from 0.2 to 0.9) over the largest gradient of phi,
  in reference (Grad phi) and in lab coordinates (F^-T Grad phi);
- the largest change of phi between neighbouring grid points.

    OMP_NUM_THREADS=1 python benchmarks/bench_twod_interface.py [--dx 0.5 0.25] [--t-end 300]
"""

from __future__ import annotations

import argparse

import numpy as np

from gelphase.twod import simulate

PARAMS = dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=2.0)
L = 16.0


def _derivative(f, axis, n, h):
    k = 2 * np.pi * np.fft.fftfreq(n, h)
    k[n // 2] = 0.0  # the Nyquist mode has no derivative
    shape = [1, 1]
    shape[axis] = n
    return np.fft.ifft2(1j * k.reshape(shape) * np.fft.fft2(f)).real


def measure(dx: float, t_end: float) -> None:
    ds = simulate(PARAMS, L=(L, L), dx=dx, t_end=t_end, seed=1, rtol=1e-5, atol=1e-7, progress=False)
    n = int(ds.attrs["N1"])
    h = L / n
    mu = np.asarray(ds.attrs["Fbar"], dtype=float).ravel()
    X1, X2 = np.meshgrid(ds.X.values, ds.Y.values, indexing="ij")
    u1 = ds.x.values[-1] - mu[0] * X1
    u2 = ds.y.values[-1] - mu[1] * X2
    phi = ds.phi.values[-1]
    F = np.empty((n, n, 2, 2))
    F[..., 0, 0] = mu[0] + _derivative(u1, 0, n, h)
    F[..., 0, 1] = _derivative(u1, 1, n, h)
    F[..., 1, 0] = _derivative(u2, 0, n, h)
    F[..., 1, 1] = mu[1] + _derivative(u2, 1, n, h)
    lam = np.sqrt(np.linalg.eigvalsh(np.einsum("...ki,...kj->...ij", F, F)))
    grad_X = np.stack([_derivative(phi, 0, n, h), _derivative(phi, 1, n, h)], axis=-1)
    grad_x = np.einsum("...ji,...j->...i", np.linalg.inv(F), grad_X)
    interface, swollen, collapsed = (phi > 0.3) & (phi < 0.6), phi < 0.2, phi > 0.8
    jump = max(np.abs(np.diff(phi, axis=0, append=phi[:1])).max(),
               np.abs(np.diff(phi, axis=1, append=phi[:, :1])).max())
    print(f"dx = {dx:g} ({n} x {n}), t = {float(ds.time[-1]):g}: phi {phi.min():.3f}-{phi.max():.3f}")
    for name, m in (("interface", interface), ("swollen", swollen), ("collapsed", collapsed)):
        print(f"   {name:9s} ({m.sum():4d} points): median principal stretches "
              f"{np.median(lam[..., 0][m]):.2f}, {np.median(lam[..., 1][m]):.2f}")
    w_ref = 0.7 / np.linalg.norm(grad_X, axis=-1).max()
    w_lab = 0.7 / np.linalg.norm(grad_x, axis=-1).max()
    print(f"   interface width: reference {w_ref:.2f}, lab {w_lab:.2f} (ratio {w_lab / w_ref:.2f}); "
          f"largest change of phi between neighbouring points {jump:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, nargs="+", default=[0.5, 0.25])
    ap.add_argument("--t-end", type=float, default=300.0)
    args = ap.parse_args()
    for dx in args.dx:
        measure(dx, args.t_end)


if __name__ == "__main__":
    main()
