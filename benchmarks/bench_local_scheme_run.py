"""A first time integration of the local P1 scheme (docs/model2d.md, section 11).

The scheme has no integrator of its own yet. This experiment runs it through gelphase's 2D
NDF integrator (:class:`gelphase.twod.integrator.KrylovNDF`) by an adapter. GMRES is
preconditioned by a SuperLU factorisation of the scheme's sparse extended Newton matrix, which
is the exact inverse where it was factorised. The factorisation is refreshed when ``c`` moves
by more than 30 % or when the previous GMRES solve needed more than ``--refresh`` iterations.
The benchmark case is phi_mean 0.4, chi 3, G = K = 0.05, ell 2, isotropic cell, dx 0.5,
noise 1e-3, rtol 1e-5, with the noise's Nyquist lines removed: the nodal swelling cannot hold
them.

The initial state is a Newton solve at c = 1e-4, because at c = 0 the pressure modes the nodal
swelling does not see are undetermined. The script prints, at output times 1.5 apart in
ratio:

- steps, Newton corrections, GMRES iterations per correction and factorisations;
- the step size and the range of phi;
- the free energy, flagged if it rises;
- the drift of the cell volume.

If the run fails, it also prints the state at the failure: the triangle and nodal swellings
and how much the two triangles of a cell differ.

    OMP_NUM_THREADS=1 python benchmarks/bench_local_scheme_run.py [--n 16] [--t-end 300] [--penalty 0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_twod import PARAMS  # noqa: E402

import gelphase.twod.integrator as integrator_module  # noqa: E402
from gelphase.twod.discretisation import difference_product  # noqa: E402
from gelphase.twod.grid import ReferenceGrid  # noqa: E402
from gelphase.twod.integrator import KrylovNDF  # noqa: E402
from gelphase.twod.krylov import gmres  # noqa: E402
from gelphase.twod.local.scheme import N_EXTENDED, LocalDiscretisation2D  # noqa: E402
from gelphase.twod.local.sparse import GAUGE_ROWS  # noqa: E402


class _Fields:
    """What the integrator reads of the fields: the nodal swelling as ``J``."""

    def __init__(self, s, phi0):
        self.local, self.J, self.phi = s, s.Jn, phi0 / s.Jn


class LocalAsKrylovProblem:
    """The interface :class:`KrylovNDF` expects of a discretisation, for the local scheme."""

    def __init__(self, local: LocalDiscretisation2D, refresh: int):
        self.local = local
        for name in ("grid", "phi_mean", "chi", "values", "phi0", "J_mean", "shape"):
            setattr(self, name, getattr(local, name))
        self.refresh = refresh
        self.lu = None
        self.c_lu = None
        self.factorisations = 0
        self.last_iterations = 0
        self._w = self._b = None

    def project(self, a):
        return a

    def fields(self, u1, u2):
        return _Fields(self.local.fields(u1, u2), self.phi0)

    def admissible(self, s):
        return self.local.admissible(s.local)

    def darcy(self, u1, u2, p):
        return self.local.darcy(u1, u2, p)

    def residual(self, w, b, c):
        self._w, self._b = w, b
        return self.local.residual(w, b, c)

    def jvp(self, w, v, b, c):
        return self.local.jvp(w, v, b, c)

    def jvp_difference(self, w, v, b, c, r0, weights, w_norm=None):
        return difference_product(lambda x: self.local.residual(x, b, c), w, v, r0, weights, w_norm)

    def adapt_preconditioner(self, s):
        pass

    def precondition(self, x, c):
        if self.lu is None or abs(c / self.c_lu - 1.0) > 0.3 or self.last_iterations > self.refresh:
            matrix = self.local.newton_matrix(self._w, self._b, c, gauge=True).tocsc()
            self.lu, self.c_lu = spla.splu(matrix), c
            self.factorisations += 1
            self.last_iterations = 0
        n1, n2 = self.shape
        N = n1 * n2
        rhs = np.zeros(N_EXTENDED * N)
        rhs[:3 * N] = x.reshape(-1)
        for e, _ in GAUGE_ROWS:
            rhs[e * N] = 0.0
        y = self.lu.solve(rhs)[:3 * N].reshape(3, n1, n2)
        return y - y.mean(axis=(1, 2), keepdims=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--refresh", type=int, default=8)
    ap.add_argument("--penalty", type=float, default=0.0,
                    help="swelling_penalty beta of the scheme (the triangle-swelling mode)")
    args = ap.parse_args()
    n = args.n
    grid = ReferenceGrid(n * 0.5, n * 0.5, n, n, ell=PARAMS["ell"])
    local = LocalDiscretisation2D(PARAMS, grid, "isotropic", swelling_penalty=args.penalty)
    problem = LocalAsKrylovProblem(local, args.refresh)

    def counting_gmres(*a, **k):
        res = gmres(*a, **k)
        problem.last_iterations = res.iterations
        return res
    integrator_module.gmres = counting_gmres

    phi = PARAMS["phi_mean"] + 1e-3 * np.random.default_rng(0).standard_normal(grid.shape)
    J_hat = np.fft.fft2(local.phi0 / phi)
    J_hat[n // 2, :] = 0.0
    J_hat[:, n // 2] = 0.0
    J = np.fft.ifft2(J_hat).real
    J += local.J_mean - J.mean()
    w = np.zeros((3, n, n))
    for _ in range(20):
        if np.max(np.abs(local.residual(w, J, 1e-4))) < 1e-11:
            break
        w = w + local.newton_correction(w, J, 1e-4)
    z0 = np.empty((n, n, 4))
    z0[..., 0] = local.fields(w[0], w[1]).Jn
    z0[..., 1:] = np.moveaxis(w, 0, -1)
    integ = KrylovNDF(problem, 0.0, z0, rtol=1e-5, atol=1e-7)
    start, next_report, F_prev = time.perf_counter(), 1.0, np.inf
    while integ.t < args.t_end:
        try:
            integ.step()
        except Exception as exc:  # noqa: BLE001 - report the state at the failure
            z = integ.z.reshape(n, n, 4)
            s = local.fields(z[..., 1], z[..., 2])
            JT = np.asarray(s.J)
            print(f"failed at t = {integ.t:.4g}: {exc}")
            print(f"  triangle swelling J_T from {JT.min():.6g} to {JT.max():.4g} (phi0 = "
                  f"{local.phi0:g}: J_T > phi0 is needed for a positive mobility); nodal swelling "
                  f"from {s.Jn.min():.4g} to {s.Jn.max():.4g}; largest |J_lower - J_upper| / J_i "
                  f"of a cell {np.max(np.abs(JT[0] - JT[1]) / s.Jn):.3f}")
            return
        if integ.t >= next_report or integ.t >= args.t_end:
            z = integ.z.reshape(n, n, 4)
            s = local.fields(z[..., 1], z[..., 2])
            F = float(local.free_energy(z[..., 1], z[..., 2]))
            st = integ.stats
            print(f"t = {integ.t:8.3g}: {st.steps} steps, {st.newton_iterations} Newton, "
                  f"{st.krylov_iterations / max(st.newton_iterations, 1):.1f} GMRES per Newton, "
                  f"{problem.factorisations} LU, h = {integ.h:.3g}, phi {local.phi0 / s.Jn.max():.3f}"
                  f"-{local.phi0 / s.Jn.min():.3f}, F = {F:.8g}{' RISES' if F > F_prev else ''}, "
                  f"volume drift {np.mean(s.Jn) / local.J_mean - 1:.1e}, "
                  f"{time.perf_counter() - start:.0f} s", flush=True)
            F_prev = F
            next_report *= 1.5


if __name__ == "__main__":
    main()
