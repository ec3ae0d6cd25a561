"""The local (P1) 2D scheme (``gelphase.twod.local``): the numbers quoted in ``docs/model2d.md``
section 11.

1. gradient check: the mechanics residual against complex-step derivatives of
   ``Psi_h - sum A p J`` (both laws and bases, eta = 0 and 0.7, ell = 0 and 1; 12 x 10 grid);
2. growth rates of grid modes of the linearised semi-discrete DAE against
   ``growth_rate_wavevector`` at fixed reference wavevectors on h = L/8, L/16, L/32 (and L/64
   with ``--fine``), the observed orders, and the 90-degree rotation asymmetry of the mesh;
3. the sparse Newton matrix of the extended system: nonzeros per row by equation, assembly
   time, SuperLU factorisation time and fill (one core);
4. the growth-rate error at h = L/32 against the swelling penalty ``beta``.

Run: ``OMP_NUM_THREADS=1 PYTHONPATH=src python benchmarks/bench_local_scheme.py [--fine]``
(about 30 s; ``--fine`` adds h = L/64 and the 64 x 64 matrix, about 3 minutes, most of it the
SuperLU factorisations of the 64 x 64 matrix).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from scipy.sparse.linalg import splu

from gelphase.twod import stability as st2
from gelphase.twod.grid import ReferenceGrid
from gelphase.twod.local import EXTENDED_FIELDS, LocalDiscretisation2D
from gelphase.twod.local.modes import growth_rate, mode_wavevector

LAWS = [{"rheology": "neo-hookean"}, {"rheology": "gent", "Jm": 20.0}]
BASES = ["isotropic", "confined"]


def disc(law, base, *, ell=1.3, eta=0.7, shape=(12, 10), L=(9.0, 7.0), beta=0.0):
    params = dict(phi_mean=0.4, chi=2.5, G=0.05, K=0.03, ell=ell, phi0=0.9, **law)
    return LocalDiscretisation2D(params, ReferenceGrid(L[0], L[1], shape[0], shape[1], ell=ell), base,
                                 couple_modulus=eta, swelling_penalty=beta)


def params_of(d):
    return {k: v for k, v in d.values.items() if not (isinstance(v, float) and np.isnan(v))}


def gradient_check():
    worst = 0.0
    for law in LAWS:
        for base in BASES:
            for eta in (0.0, 0.7):
                for ell in (0.0, 1.0):
                    d = disc(law, base, eta=eta, ell=ell)
                    rng = np.random.default_rng(1)
                    u1, u2 = (0.05 * rng.standard_normal(d.shape) for _ in range(2))
                    p = 0.1 * rng.standard_normal(d.shape)
                    v1, v2 = rng.standard_normal((2,) + d.shape)
                    A = d.mesh.node_area
                    r = d.mechanics(u1, u2, p)
                    an = A * np.sum(r[0] * v1 + r[1] * v2)
                    h = 1e-30
                    z1, z2 = u1 + 1j * h * v1, u2 + 1j * h * v2
                    cs = (d.free_energy(z1, z2) - A * np.sum(p * d.fields(z1, z2).Jn)).imag / h
                    worst = max(worst, abs(cs - an) / abs(an))
    print(f"1. mechanics vs complex step, 16 cases: max relative error {worst:.1e}")


def growth_rates(fine: bool):
    ns = (8, 16, 32, 64) if fine else (8, 16, 32)
    L = (20.0, 16.0)
    print(f"2. growth rates, cell {L}, eta = 0.7, ell = 1.3, chi = 2.5; h = L/{ns}")
    for law in LAWS:
        for base in BASES:
            ds = [disc(law, base, shape=(n, n), L=L) for n in ns]
            for mode in [(1, 0), (0, 1), (2, 0), (1, 1), (2, -1), (1, -1), (1, 2)]:
                K1, K2 = mode_wavevector(ds[0], *mode)
                s = float(st2.growth_rate_wavevector(K1, K2, params_of(ds[0]), base=base, couple_modulus=0.7))
                err = np.array([growth_rate(d, *mode) - s for d in ds])
                orders = np.log2(np.abs(err[:-1] / err[1:]))
                print(f"   {law['rheology']:11s} {base:9s} {str(mode):8s} s = {s:+.3e}  errors "
                      + " ".join(f"{e:+.2e}" for e in err) + "  orders " + " ".join(f"{o:.2f}" for o in orders))
    diffs = []
    for n in ns:
        d = disc(LAWS[1], "isotropic", shape=(n, n), L=(16.0, 16.0))
        diffs.append(abs(growth_rate(d, 1, 1) - growth_rate(d, 1, -1)))
    print("   rotation asymmetry |s(1,1) - s(1,-1)| (isotropic, Gent, square 16 x 16 cell): "
          + " ".join(f"{x:.2e}" for x in diffs) + "  orders "
          + " ".join(f"{o:.2f}" for o in np.log2(np.array(diffs[:-1]) / np.array(diffs[1:]))))


def sparse(fine: bool):
    print("3. sparse Newton matrix (Gent, confined, ell = 1.3, eta = 0.7, random state, c = 0.8)")
    for n in ((8, 16, 32, 64) if fine else (8, 16, 32)):
        d = disc(LAWS[1], "confined", shape=(n, n), L=(0.6 * n, 0.5 * n))
        rng = np.random.default_rng(0)
        w = np.stack([0.05 * rng.standard_normal(d.shape), 0.05 * rng.standard_normal(d.shape),
                      0.1 * rng.standard_normal(d.shape)])
        b = d.fields(w[0], w[1]).Jn
        t0 = time.perf_counter()
        M = d.newton_matrix(w, b, 0.8)
        t1 = time.perf_counter()
        per_row = np.diff(M.indptr).reshape(len(EXTENDED_FIELDS), -1)
        line = f"   {n} x {n}: {M.shape[0]} unknowns, nnz/row mean {per_row.mean():.1f}, max by equation " + \
            str(dict(zip(("r_J", "r_u1", "r_u2", "ut1", "ut2", "zeta", "lam1", "lam2", "mu"),
                         per_row.max(axis=1).tolist())))
        print(line)
        for spec in ("COLAMD", "MMD_AT_PLUS_A"):
            t2 = time.perf_counter()
            lu = splu(M.tocsc(), permc_spec=spec)
            t3 = time.perf_counter()
            print(f"      assembly {t1 - t0:.2f} s; SuperLU {spec}: factorisation {t3 - t2:.2f} s, "
                  f"fill (nnz L + U) / nnz {(lu.L.nnz + lu.U.nnz) / M.nnz:.1f}")


def penalty_accuracy():
    """The largest growth-rate error of the modes of part 2 at h = L/32 (32 x 32 on the 20 x 16
    cell), relative to the largest rate, against the swelling penalty beta (both laws and bases)."""
    print("\n4. growth-rate error at h = L/32 against the swelling penalty beta")
    modes = [(1, 0), (0, 1), (2, 0), (1, 1), (2, -1), (1, -1)]
    for beta in (0.0, 0.03, 0.1, 0.3, 1.0):
        worst = 0.0
        for law in LAWS:
            for base in BASES:
                d = disc(law, base, shape=(32, 32), L=(20.0, 16.0), beta=beta)
                exact, error = [], []
                for mode in modes:
                    K1, K2 = mode_wavevector(d, *mode)
                    exact.append(float(st2.growth_rate_wavevector(K1, K2, params_of(d), base=base,
                                                                  couple_modulus=0.7)))
                    error.append(abs(growth_rate(d, *mode) - exact[-1]))
                worst = max(worst, max(error) / max(np.abs(exact)))
        print(f"  beta = {beta:<5g}: {worst:.3f} of the largest rate")


if __name__ == "__main__":
    fine = "--fine" in sys.argv
    gradient_check()
    growth_rates(fine)
    sparse(fine)
    penalty_accuracy()
