"""Integrator benchmark on the reference problems of docs/numerics.md (B1, B3, P1, P2).

Runs gelphase's own integrator ("bdf") and the SUNDIALS IDA backend ("ida") side by side, in
one process, on the same residual, Jacobian, initial state and output times, and prints wall
time, steps, factorisations, residual calls, the accuracy reached (max |phi - phi_ref| at a fixed
early time against a tight-tolerance run) and the ratio of wall times. With ``--scaling`` it
also prints the cost per step against N.

    python benchmarks/bench_simulation.py                      # B1 and B3, both solvers
    python benchmarks/bench_simulation.py --problems P1 --solvers bdf
    python benchmarks/bench_simulation.py --scaling
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gelphase import Parameters
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid
from gelphase.integrators import get_integrator
from gelphase.simulation import default_output_times, initial_profile

PROBLEMS = {
    "B1": (dict(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), 1000.0, 1e5),
    "B3": (dict(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0), 1000.0, 1e5),
    "P1": (dict(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), 2e4, 1e8),
    "P2": (dict(phi_mean=0.4, chi=2.5, G=0.01, K=0.01, ell=0.0), 1e4, 1e8),
}
T_ACCURACY = 300.0  # early time at which accuracy is measured (pattern formed, little coarsening)


def setup(name: str, seed: int = 1, dx: float = 0.5):
    kw, L, t_end = PROBLEMS[name]
    params = Parameters(**kw)
    grid = PeriodicGrid(L, dx)
    disc = Discretisation(params, grid)
    y0 = disc.consistent_state(initial_profile(params, grid, seed, 1e-3))
    times = np.union1d(default_output_times(t_end)[1:], [T_ACCURACY])
    return disc, y0, times


def droplets(phi: np.ndarray, threshold: float = 0.4) -> int:
    below = phi < threshold
    return int(np.sum(below & ~np.roll(below, 1)))


def run(disc, y0, times, solver: str, rtol: float, atol: float):
    cls = get_integrator(solver)
    integ = cls(disc, 0.0, y0, rtol=rtol, atol=atol)
    b = disc.n_fields
    out = {}
    counts = {}
    start = time.perf_counter()
    for t in times:
        y = integ.advance(t)
        if t == T_ACCURACY:
            out["phi_acc"] = y[::b].copy()
        if np.isclose(np.log10(t), np.round(np.log10(t))):
            counts[t] = droplets(y[::b])
    wall = time.perf_counter() - start
    return wall, integ.stats, out["phi_acc"], counts


def compare(name: str, solvers: list[str], rtol: float, atol: float) -> None:
    disc, y0, times = setup(name)
    ref_integ = get_integrator("bdf")(disc, 0.0, y0, rtol=1e-10, atol=1e-12)
    phi_ref = ref_integ.advance(T_ACCURACY)[:: disc.n_fields]
    print(f"\n{name}: N = {disc.n_points}, unknowns = {disc.size}, t_end = {times[-1]:g}, "
          f"rtol = {rtol:g}, atol = {atol:g}; accuracy = max|phi - phi_ref| at t = {T_ACCURACY:g}")
    print(f"{'solver':>6} {'wall s':>9} {'steps':>7} {'failed':>7} {'jac':>6} {'LU':>6} "
          f"{'rhs':>7} {'newton':>7} {'error':>9}  droplets at t = 1e2, 1e3, ...")
    walls = {}
    for entry in solvers:
        # "name" or "name@rtol" (e.g. bdf@3e-7 to match the accuracy of another solver)
        solver, _, tol = entry.partition("@")
        rt = float(tol) if tol else rtol
        try:
            wall, st, phi_acc, counts = run(disc, y0, times, solver, rt, atol * rt / rtol)
        except ImportError as exc:
            print(f"{entry:>6} unavailable: {exc}")
            continue
        walls[entry] = wall
        err = np.max(np.abs(phi_acc - phi_ref))
        cs = ", ".join(str(counts[t]) for t in sorted(counts) if t >= 100)
        print(f"{entry:>6} {wall:9.2f} {st.steps:7d} {st.failed_steps:7d} {st.jacobians:6d} "
              f"{st.factorizations:6d} {st.rhs_calls:7d} {st.newton_iterations:7d} {err:9.2e}  {cs}")
        if entry == "bdf":
            floor = kernel_floor(disc, y0, st)
            print(f"{'':>6} floor of the bdf run (its counts x kernel costs measured now): "
                  f"{floor['total']:.2f} s = LU {floor['lu']:.2f} + Newton solves {floor['solve']:.2f} "
                  f"+ residuals {floor['rhs']:.2f} + Jacobians {floor['jac']:.2f}; "
                  f"the rest ({wall - floor['total']:.2f} s) is integrator overhead")
    for entry, wall in walls.items():
        if entry.startswith("bdf") and "ida" in walls:
            print(f"ratio ida / {entry} wall time: {walls['ida'] / wall:.1f}x")


def kernel_floor(disc, y0, st) -> dict[str, float]:
    """Cost of the kernels alone for the counts of a run: the floor of any BDF on them."""
    from gelphase.linalg import CyclicBlockBandedLU

    b = disc.n_fields
    A = -10.0 * disc.jacobian(y0)
    A[:, 2, np.arange(b), np.arange(b)] += disc.mass_diagonal[:b]
    reps = max(3, 200000 // disc.size)

    def timed(fn):
        fn()
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        return (time.perf_counter() - t0) / reps

    lu = CyclicBlockBandedLU(A)
    r = np.ones(disc.size)
    costs = {
        "lu": timed(lambda: CyclicBlockBandedLU(A)) * st.factorizations,
        "solve": timed(lambda: lu.solve(r)) * st.newton_iterations,
        "rhs": timed(lambda: disc.rhs(y0)) * st.rhs_calls,
        "jac": timed(lambda: disc.jacobian(y0)) * st.jacobians,
    }
    costs["total"] = sum(costs.values())
    return costs


def scaling() -> None:
    from gelphase.linalg import CyclicBlockBandedLU

    print("\ncost per step against N (B1 parameters, steps to t = 30, rtol 1e-6)")
    print(f"{'N':>7} {'steps':>6} {'s/step':>9} {'us/step/point':>14} {'LU ms':>8} {'solve ms':>9} {'rhs ms':>8}")
    base = None
    warm = setup("B1")  # compile the kernels before timing
    get_integrator("bdf")(warm[0], 0.0, warm[1]).advance(1.0)
    for N in (1000, 2000, 5000, 10000, 20000, 40000):
        params = Parameters(**PROBLEMS["B1"][0])
        grid = PeriodicGrid(N * 0.5, 0.5)
        disc = Discretisation(params, grid)
        y0 = disc.consistent_state(initial_profile(params, grid, 1, 1e-3))
        integ = get_integrator("bdf")(disc, 0.0, y0, rtol=1e-6, atol=1e-8)
        start = time.perf_counter()
        integ.advance(30.0)
        wall = time.perf_counter() - start
        per_step = wall / integ.stats.steps
        A = -0.1 * disc.jacobian(y0)
        A[:, 2, np.arange(disc.n_fields), np.arange(disc.n_fields)] += disc.mass_diagonal[: disc.n_fields]
        reps = max(3, 20000 // N)
        t0 = time.perf_counter()
        for _ in range(reps):
            lu = CyclicBlockBandedLU(A)
        t_lu = (time.perf_counter() - t0) / reps
        r = np.ones(disc.size)
        t0 = time.perf_counter()
        for _ in range(reps):
            lu.solve(r)
        t_solve = (time.perf_counter() - t0) / reps
        t0 = time.perf_counter()
        for _ in range(reps):
            disc.rhs(y0)
        t_rhs = (time.perf_counter() - t0) / reps
        per_point = per_step / N * 1e6
        base = base or per_point
        print(f"{N:7d} {integ.stats.steps:6d} {per_step:9.4f} {per_point:14.3f} {1e3 * t_lu:8.2f} "
              f"{1e3 * t_solve:9.3f} {1e3 * t_rhs:8.3f}   ({per_point / base:.2f}x the N = 1000 cost per point)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", default="B1,B3")
    parser.add_argument("--solvers", default="bdf,ida")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--atol", type=float, default=1e-8)
    parser.add_argument("--scaling", action="store_true")
    args = parser.parse_args()
    for name in args.problems.split(","):
        if name:
            compare(name, args.solvers.split(","), args.rtol, args.atol)
    if args.scaling:
        scaling()


if __name__ == "__main__":
    main()
