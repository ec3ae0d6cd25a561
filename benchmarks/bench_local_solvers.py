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

Part 5 (``--parts 5``): PARDISO alone on larger grids (``--sizes 64 128``), the state of part 1:
assembly, then with double and with single precision factors the first factorisation (with the
ordering), a refactorisation that keeps the ordering (same pattern) and one solve (best of 3):
the per-call costs of a step of a run.

Part 6 (``--parts 6 --state RUN.nc``): the Newton matrix at the last state of a local-scheme run
(``bench_local_scheme_run.py --output``; the history chosen so that the state solves the step of
coefficient c = its last step size), with the entries coupling nodes more than R grid steps apart
dropped, R = 2 and 1: their share, the PARDISO factorisation time, and the GMRES iterations
(restart 100, tolerance 1e-6) the truncated matrix needs as preconditioner of the whole one.

Part 7 (``--parts 7``): the benchmark case on ``--run-size`` points to ``--t-end`` with
``--linear-solver``, step factorisations in double and in single precision (``factor_precision``),
side by side: counts, wall time, largest difference of phi and of the free energy.

Part 8 (``--parts 8``): the benchmark case on ``--run-size`` points to ``--t-end`` (PARDISO,
rtol 1e-5) with NDF orders up to 2 and up to 5 (``solver_options={"max_order": ...}``), side by
side, and a reference run at rtol 1e-7 (orders up to 5): counts, wall time, network-rich domain
counts at every output, and the largest |phi - phi_ref| over the outputs and at the end.

Part 9 (``--parts 9 --state RUN.nc``): the two preconditioners of the local scheme
(``preconditioner``: the extended Newton matrix and its coarse-smoothing reduction,
:mod:`gelphase.twod.local.coarse`) at the last state of a run: the GMRES iterations (restart 100,
to 1e-6) with fresh float64 PARDISO factors of each at c = 1e-4 .. 1000, and the refactorisation
and solve times of both in single and double precision, best of 3 interleaved.

Part 10 (``--parts 10``): the benchmark case on ``--run-size`` points to ``--t-end`` with each
preconditioner, side by side: counts, wall time, largest difference of phi and of the free energy.

    OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 python benchmarks/bench_local_solvers.py [--sizes 16 32 48 64]
        [--parts 1 2] [--run-size 32] [--t-end 300] [--state RUN.nc]

Parts 1, 2, 5, 6, 8, 9 and 10 need the optional package pypardiso (``pip install 'gelphase[pardiso]'``).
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
            lu = _FACTORISATIONS[name]()
            lu.factorise(M)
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


def part5(sizes) -> None:
    print("part 5: PARDISO on the local Newton matrix at a random state, c = 1, double and single "
          "precision factors (solve: best of 3)")
    print(f"{'N':>4} {'unknowns':>9} {'nnz':>9} {'assembly':>9} {'precision':>9} {'factorise':>10} "
          f"{'refactorise':>12} {'solve':>7}")
    for n in sizes:
        problem = LocalProblem2D(PARAMS, ReferenceGrid(0.5 * n, 0.5 * n, n, n, ell=PARAMS["ell"]),
                                 "isotropic")
        w, b = _random_state(problem, n)
        t0 = time.perf_counter()
        M = problem.local.newton_matrix(w, b, 1.0, gauge=True).tocsr()
        t_asm = time.perf_counter() - t0
        rhs = np.random.default_rng(1).standard_normal(M.shape[0])
        for precision, dtype in (("double", np.float64), ("single", np.float32)):
            t0 = time.perf_counter()
            lu = _FACTORISATIONS["pardiso"](dtype)
            lu.factorise(M)  # analysis (phase 11) and numerical factorisation (phase 22)
            t_first = time.perf_counter() - t0
            t0 = time.perf_counter()
            lu.factorise(M)  # the same pattern: phase 22 alone, the analysis kept
            t_re = time.perf_counter() - t0
            t_solve = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                lu.solve(rhs)
                t_solve = min(t_solve, time.perf_counter() - t0)
            lu.close()
            print(f"{n:4d} {M.shape[0]:9d} {M.nnz:9d} {t_asm:8.2f}s {precision:>9} {t_first:9.2f}s "
                  f"{t_re:11.2f}s {t_solve:6.3f}s", flush=True)


def _run_state(path: str):
    """The last state of a local-scheme run file: ``(ds, problem, w, b, c)``, the history ``b``
    chosen so that ``w`` solves the step of coefficient ``c`` = the run's last step size."""
    import xarray as xr

    from gelphase.twod import Simulation2D

    with xr.open_dataset(path) as ds:
        ds = ds.isel(time=-1).load()
    a = ds.attrs
    n1, n2 = int(a["N1"]), int(a["N2"])
    sim = Simulation2D(dict(phi_mean=a["phi_mean"], chi=a["chi"], G=a["G"], K=a["K"], ell=a["ell"]),
                       L=(float(a["L1"]), float(a["L2"])), dx=(float(a["dx1"]), float(a["dx2"])),
                       t_end=1.0, base=a["base"], scheme="local",
                       swelling_penalty=float(a["swelling_penalty"]))
    local = sim.disc.local
    m1, m2 = local.Fbar
    X = ds.X.values[:, None] * np.ones((1, n2))
    Y = np.ones((n1, 1)) * ds.Y.values[None, :]
    lab = (m1 * float(a["L1"]), m2 * float(a["L2"]))
    u = [(ds.x.values - m1 * X + lab[0] / 2) % lab[0] - lab[0] / 2,
         (ds.y.values - m2 * Y + lab[1] / 2) % lab[1] - lab[1] / 2]
    w = np.stack((u[0] - u[0].mean(), u[1] - u[1].mean(), ds.p.values))
    c = float(ds.step_size.values)
    b = local.fields(w[0], w[1]).Jn - c * local.darcy(*w)
    return ds, sim.disc, w, b, c


def part6(path: str) -> None:
    import pypardiso
    import scipy.sparse as sps
    import scipy.sparse.linalg as spla

    ds, problem, w, b, c = _run_state(path)
    local = problem.local
    n1, n2 = local.shape
    M = local.newton_matrix(w, b, c).tocoo()
    N = n1 * n2
    node = np.arange(M.shape[0]) % N
    (ri, rj), (ci, cj) = np.divmod(node[M.row], n2), np.divmod(node[M.col], n2)
    d1, d2 = np.abs(ri - ci), np.abs(rj - cj)
    dist = np.maximum(np.minimum(d1, n1 - d1), np.minimum(d2, n2 - d2))
    print(f"part 6: {path}, t = {float(ds.time):g}, c = {c:.4g}: phi {float(ds.phi.min()):.3f}-"
          f"{float(ds.phi.max()):.3f}; {M.nnz} entries")
    total = np.abs(M.data).sum()
    rhs = np.zeros(M.shape[0])
    rhs[:3 * N] = np.random.default_rng(1).standard_normal(3 * N)
    for e, _ in sparse.GAUGE_ROWS:
        rhs[e * N] = 0.0
    full = M.tocsr()
    for R in (3, 2, 1):
        keep = dist <= R
        A = sps.csr_matrix((M.data[keep], (M.row[keep], M.col[keep])), shape=M.shape)
        solver = pypardiso.PyPardisoSolver(mtype=11)
        t0 = time.perf_counter()
        solver.factorize(A)
        t_f = time.perf_counter() - t0
        count = [0]
        pre = spla.LinearOperator(M.shape, dtype=float,
                                  matvec=lambda v: solver.solve(A, np.asarray(v, dtype=float).ravel()))
        x, _ = spla.gmres(full, rhs, M=pre, rtol=1e-6, restart=100, maxiter=1,
                          callback=lambda _: count.__setitem__(0, count[0] + 1), callback_type="pr_norm")
        res = np.linalg.norm(full @ x - rhs) / np.linalg.norm(rhs)
        solver.free_memory(everything=True)
        print(f"   reach <= {R}: {keep.sum()} entries ({np.abs(M.data[~keep]).sum() / total:.1e} of the "
              f"absolute sum dropped), factorisation {t_f:.2f} s, GMRES {count[0]} iterations, "
              f"relative residual {res:.1e}", flush=True)


def part7(n: int, t_end: float, linear_solver: str) -> None:
    print(f"part 7: the benchmark case on {n} x {n} to t = {t_end:g} with {linear_solver}, step "
          "factorisations in double and in single precision")
    runs = {}
    for precision in ("double", "single"):
        t0 = time.perf_counter()
        ds = simulate(PARAMS, L=(0.5 * n, 0.5 * n), dx=0.5, t_end=t_end, seed=0, scheme="local",
                      linear_solver=linear_solver, factor_precision=precision, rtol=1e-5, atol=1e-7,
                      progress=False)
        runs[precision] = (ds, time.perf_counter() - t0)
        a = ds.attrs
        phi = ds.phi.values[-1]
        print(f"   {precision:6s}: {a['stats_steps']} steps, {a['stats_newton_iterations']} Newton, "
              f"{a['stats_krylov_iterations'] / a['stats_newton_iterations']:.2f} GMRES per Newton, "
              f"{a['stats_factorizations']} factorisations, phi {phi.min():.3f}-{phi.max():.3f}, "
              f"wall {runs[precision][1]:.0f} s", flush=True)
    (d, t_d), (s_, t_s) = runs["double"], runs["single"]
    print(f"   wall time double / single: {t_d / t_s:.2f}x; max |phi difference| over the outputs "
          f"{np.max(np.abs(d.phi.values - s_.phi.values)):.1e}, free energy to "
          f"{np.max(np.abs(s_.free_energy.values / d.free_energy.values - 1)):.1e} (relative)")


def part8(n: int, t_end: float) -> None:
    from gelphase.twod.analysis import domain_count

    print(f"part 8: the benchmark case on {n} x {n} to t = {t_end:g} (PARDISO, seed 0), NDF orders up "
          "to 2 and up to 5 at rtol 1e-5, and a reference at rtol 1e-7")
    runs = {}
    for label, order, rtol in (("max_order 2", 2, 1e-5), ("max_order 5", 5, 1e-5),
                               ("reference", 5, 1e-7)):
        t0 = time.perf_counter()
        ds = simulate(PARAMS, L=(0.5 * n, 0.5 * n), dx=0.5, t_end=t_end, seed=0, scheme="local",
                      linear_solver="pardiso", rtol=rtol, atol=rtol * 1e-2, progress=False,
                      solver_options={"max_order": order})
        runs[label] = (ds, time.perf_counter() - t0)
        a = ds.attrs
        counts = [domain_count(p, phase="network") for p in ds.phi.values]
        print(f"   {label:11s}: {a['stats_steps']} steps ({a['stats_failed_steps']} failed), "
              f"{a['stats_newton_iterations']} Newton, {a['stats_krylov_iterations']} GMRES, "
              f"{a['stats_factorizations']} factorisations, wall {runs[label][1]:.0f} s; "
              f"F(t_end) = {float(ds.free_energy.values[-1]):.10g}", flush=True)
        print(f"      network-rich domains: {counts}", flush=True)
    ref = runs["reference"][0].phi.values
    for label in ("max_order 2", "max_order 5"):
        err = np.max(np.abs(runs[label][0].phi.values - ref), axis=(1, 2))
        print(f"   {label}: max |phi - phi_ref| over the outputs {err.max():.1e}, at t_end {err[-1]:.1e}")
    print(f"   wall time order 2 / order 5: {runs['max_order 2'][1] / runs['max_order 5'][1]:.2f}x")


def part9(path: str) -> None:
    """The two preconditioners (``preconditioner``) at a run's last state."""
    import scipy.sparse.linalg as spla

    from gelphase.twod.local.coarse import CoarseSmoothing
    from gelphase.twod.local.pardiso import PardisoLU

    ds, problem, w, b, c_run = _run_state(path)
    local = problem.local
    n1, n2 = local.shape
    N = n1 * n2
    pattern = sparse.NewtonPattern(local)
    reduction = CoarseSmoothing(local, pattern)
    print(f"part 9: {path}, t = {float(ds.time):g} (last step coefficient {c_run:.4g}): phi "
          f"{float(ds.phi.min()):.3f}-{float(ds.phi.max()):.3f}; sigma = {reduction.sigma:.4g}; "
          f"extended {pattern.size} unknowns, coarse-smoothing {reduction.size}")
    rng = np.random.default_rng(1)
    rhs = rng.standard_normal((3, n1, n2))
    rhs = (rhs - rhs.mean(axis=(1, 2), keepdims=True)).ravel()
    print(f"   {'c':>8} {'GMRES, extended':>16} {'GMRES, coarse-smoothing':>24}  (fresh float64 PARDISO "
          "factors, restart 100, to 1e-6)")
    for c in (1e-4, 1.0, 10.0, 100.0, 1000.0):
        M = pattern.assemble(local, w, b, c, derivative="complex-step")
        A = spla.LinearOperator((3 * N, 3 * N), dtype=float,
                                matvec=lambda v, c=c: problem.jvp(w, v.reshape(3, n1, n2), b, c).ravel())
        counts = []
        for matrix in (M, reduction.reduce(M)):
            lu = PardisoLU(np.float64)
            lu.factorise(matrix)

            def apply(v, lu=lu, size=matrix.shape[0]):
                x = np.zeros(size)
                x[:3 * N] = v
                for e, _ in sparse.GAUGE_ROWS:
                    x[e * N] = 0.0
                y = lu.solve(x)[:3 * N].reshape(3, n1, n2)
                return (y - y.mean(axis=(1, 2), keepdims=True)).ravel()
            count = [0]
            spla.gmres(A, rhs, M=spla.LinearOperator(A.shape, matvec=apply, dtype=float), rtol=1e-6,
                       restart=100, maxiter=1, callback=lambda _: count.__setitem__(0, count[0] + 1),
                       callback_type="pr_norm")
            counts.append(count[0])
            lu.close()
        print(f"   {c:8.3g} {counts[0]:16d} {counts[1]:24d}", flush=True)
    M = pattern.assemble(local, w, b, c_run)
    K = reduction.reduce(M)
    times = {}
    for rnd in range(3):
        for name, matrix in (("extended", M), ("coarse-smoothing", K)):
            for dtype in (np.float32, np.float64):
                lu = PardisoLU(dtype)
                lu.factorise(matrix)
                t0 = time.perf_counter()
                lu.factorise(matrix)
                t_f = time.perf_counter() - t0
                x = rng.standard_normal(matrix.shape[0])
                t0 = time.perf_counter()
                lu.solve(x)
                t_s = time.perf_counter() - t0
                lu.close()
                key = (name, np.dtype(dtype).name)
                old = times.get(key, (np.inf, np.inf))
                times[key] = (min(old[0], t_f), min(old[1], t_s))
    t0 = time.perf_counter()
    for _ in range(3):
        reduction.reduce(M)
    t_r = (time.perf_counter() - t0) / 3
    print(f"   PARDISO at c = {c_run:.4g}, best of 3 interleaved (refactorisation keeping the analysis; "
          f"one solve); the reduction itself {t_r:.2f} s")
    for dtype in ("float32", "float64"):
        e, k = times["extended", dtype], times["coarse-smoothing", dtype]
        print(f"   {dtype}: extended {e[0]:.2f} s / {1e3 * e[1]:.1f} ms, coarse-smoothing {k[0]:.2f} s / "
              f"{1e3 * k[1]:.1f} ms: {e[0] / k[0]:.2f}x and {e[1] / k[1]:.2f}x cheaper", flush=True)


def part10(n: int, t_end: float) -> None:
    print(f"part 10: the benchmark case on {n} x {n} to t = {t_end:g} (PARDISO, single-precision step "
          "factors, seed 0) with each preconditioner")
    runs = {}
    for preconditioner in ("extended", "coarse-smoothing"):
        t0 = time.perf_counter()
        ds = simulate(PARAMS, L=(0.5 * n, 0.5 * n), dx=0.5, t_end=t_end, seed=0, scheme="local",
                      linear_solver="pardiso", preconditioner=preconditioner, rtol=1e-5, atol=1e-7,
                      progress=False)
        runs[preconditioner] = (ds, time.perf_counter() - t0)
        a = ds.attrs
        print(f"   {preconditioner:16s}: {a['stats_steps']} steps, {a['stats_newton_iterations']} Newton, "
              f"{a['stats_krylov_iterations']} GMRES, {a['stats_factorizations']} factorisations, "
              f"wall {runs[preconditioner][1]:.0f} s", flush=True)
    (e, t_e), (k, t_k) = runs["extended"], runs["coarse-smoothing"]
    print(f"   wall time extended / coarse-smoothing: {t_e / t_k:.2f}x; max |phi difference| over the "
          f"outputs {np.max(np.abs(e.phi.values - k.phi.values)):.1e}, free energy to "
          f"{np.max(np.abs(k.free_energy.values / e.free_energy.values - 1)):.1e} (relative)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 48, 64])
    ap.add_argument("--parts", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--run-size", type=int, default=32)
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--state", default=None, help="run file of parts 6 and 9")
    ap.add_argument("--linear-solver", default="pardiso", help="sparse LU of part 7")
    args = ap.parse_args()
    if 1 in args.parts:
        part1(args.sizes)
    if 2 in args.parts:
        part2(args.run_size, args.t_end)
    if 3 in args.parts:
        part3(args.sizes)
    if 4 in args.parts:
        part4(args.run_size, args.t_end)
    if 5 in args.parts:
        part5(args.sizes)
    if 6 in args.parts:
        if args.state is None:
            ap.error("part 6 needs --state RUN.nc")
        part6(args.state)
    if 7 in args.parts:
        part7(args.run_size, args.t_end, args.linear_solver)
    if 8 in args.parts:
        part8(args.run_size, args.t_end)
    if 9 in args.parts:
        if args.state is None:
            ap.error("part 9 needs --state RUN.nc")
        part9(args.state)
    if 10 in args.parts:
        part10(args.run_size, args.t_end)


if __name__ == "__main__":
    main()
