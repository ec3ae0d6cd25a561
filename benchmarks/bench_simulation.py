"""Integrator benchmark on the reference problems of docs/numerics.md (B1, B3, P1, P2).

Runs gelphase's own integrator ("bdf") and the SUNDIALS IDA backend ("ida") side by side, in
one process, on the same residual, Jacobian, initial state and output times, and prints wall
and CPU time, steps, factorisations, residual calls, the accuracy reached (max and RMS of
|phi - phi_ref| at a fixed early time against a tight-tolerance run) and the ratios of the
times. With ``--scaling`` it also prints the cost per step against N.

A solver entry is ``name[+option=value...][@rtol]``: ``bdf+mixed_precision=False`` runs the
bdf integrator with float64 factors, ``bdf@2e-7`` at a tighter tolerance. ``--repeat k`` runs
every entry k times, interleaved, and reports the fastest run (the counts do not change).

    python benchmarks/bench_simulation.py                      # B1 and B3, both solvers
    python benchmarks/bench_simulation.py --problems P1 --solvers bdf
    python benchmarks/bench_simulation.py --solvers bdf,bdf+mixed_precision=False,ida --repeat 3
    python benchmarks/bench_simulation.py --scaling
"""

from __future__ import annotations

import argparse
import ast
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


def parse_entry(entry: str, rtol: float) -> tuple[str, dict, float]:
    """``name[+option=value...][@rtol]`` -> (name, options, rtol)."""
    spec, _, tol = entry.partition("@")
    solver, *opts = spec.split("+")
    options = {}
    for opt in opts:
        key, _, value = opt.partition("=")
        options[key] = ast.literal_eval(value)
    return solver, options, float(tol) if tol else rtol


def run(disc, y0, times, solver: str, rtol: float, atol: float, options: dict | None = None):
    cls = get_integrator(solver)
    integ = cls(disc, 0.0, y0, rtol=rtol, atol=atol, **(options or {}))
    b = disc.n_fields
    out = {}
    counts = {}
    start = time.perf_counter()
    cpu = time.process_time()
    for t in times:
        y = integ.advance(t)
        if t == T_ACCURACY:
            out["phi_acc"] = y[::b].copy()
        if np.isclose(np.log10(t), np.round(np.log10(t))):
            counts[t] = droplets(y[::b])
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu
    return wall, cpu, integ, out["phi_acc"], counts


def compare(name: str, solvers: list[str], rtol: float, atol: float, repeat: int = 1) -> None:
    disc, y0, times = setup(name)
    ref_integ = get_integrator("bdf")(disc, 0.0, y0, rtol=1e-10, atol=1e-12, mixed_precision=False)
    phi_ref = ref_integ.advance(T_ACCURACY)[:: disc.n_fields]
    print(f"\n{name}: N = {disc.n_points}, unknowns = {disc.size}, t_end = {times[-1]:g}, "
          f"rtol = {rtol:g}, atol = {atol:g}; error = max and RMS of |phi - phi_ref| at "
          f"t = {T_ACCURACY:g}" + (f"; times: fastest of {repeat} interleaved runs" if repeat > 1 else ""))
    width = max(6, *(len(e) for e in solvers))
    print(f"{'solver':>{width}} {'wall s':>8} {'cpu s':>8} {'steps':>6} {'failed':>6} {'jac':>5} {'LU':>5} "
          f"{'f64 fb':>6} {'newton':>6} {'n/step':>6} {'error':>8} {'rms err':>8}  droplets at t = 1e2, 1e3, ...")
    best: dict[str, tuple[float, float]] = {}
    results = {}
    for rep in range(repeat):
        for entry in solvers:
            solver, options, rt = parse_entry(entry, rtol)
            try:
                wall, cpu, integ, phi_acc, counts = run(disc, y0, times, solver, rt, atol * rt / rtol, options)
            except ImportError as exc:
                if rep == 0:
                    print(f"{entry:>{width}} unavailable: {exc}")
                continue
            w, c = best.get(entry, (np.inf, np.inf))
            best[entry] = (min(w, wall), min(c, cpu))
            results[entry] = (integ, phi_acc, counts)
    walls = {}
    cpus = {}
    for entry in solvers:
        if entry not in results:
            continue
        integ, phi_acc, counts = results[entry]
        st = integ.stats
        wall, cpu = best[entry]
        walls[entry], cpus[entry] = wall, cpu
        err = np.max(np.abs(phi_acc - phi_ref))
        rms = np.sqrt(np.mean((phi_acc - phi_ref) ** 2))
        cs = ", ".join(str(counts[t]) for t in sorted(counts) if t >= 100)
        fb = getattr(st, "float64_fallbacks", None)
        print(f"{entry:>{width}} {wall:8.2f} {cpu:8.2f} {st.steps:6d} {st.failed_steps:6d} {st.jacobians:5d} "
              f"{st.factorizations:5d} {'-' if fb is None else fb:>6} {st.newton_iterations:6d} "
              f"{st.newton_iterations / st.steps:6.2f} {err:8.2e} {rms:8.2e}  {cs}")
        if entry.startswith("bdf") and "@" not in entry:
            floor = kernel_floor(disc, y0, st, getattr(integ, "mixed_precision", False))
            print(f"{'':>{width}} floor (the run's counts x kernel costs measured now, hot caches): "
                  f"{floor['total']:.2f} s = LU {floor['lu']:.2f} + Newton solves {floor['solve']:.2f} "
                  f"+ residuals {floor['rhs']:.2f} + Jacobians {floor['jac']:.2f}; "
                  f"the rest ({cpu - floor['total']:.2f} s CPU) is integrator work and cache misses")
    for entry in walls:
        if entry.startswith("bdf") and "ida" in walls:
            print(f"ratio ida / {entry}: wall time {walls['ida'] / walls[entry]:.1f}x, "
                  f"CPU time {cpus['ida'] / cpus[entry]:.1f}x")


def kernel_floor(disc, y0, st, float32: bool = False) -> dict[str, float]:
    """Cost of the kernels alone for the counts of a run: the floor of any BDF on them."""
    from gelphase.linalg import CyclicBlockBandedLU

    b = disc.n_fields
    A = -10.0 * disc.jacobian(y0)
    A[:, 2, np.arange(b), np.arange(b)] += disc.mass_diagonal[:b]
    reps = max(3, 200000 // disc.size)
    dtype = np.float32 if float32 else np.float64

    def timed(fn):
        fn()
        t0 = time.process_time()
        for _ in range(reps):
            fn()
        return (time.process_time() - t0) / reps

    lu = CyclicBlockBandedLU(A, dtype=dtype)
    r = np.ones(disc.size)
    costs = {
        "lu": timed(lambda: lu.refactor(A)) * st.factorizations,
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
    parser.add_argument("--repeat", type=int, default=1, help="runs per solver entry (fastest is shown)")
    parser.add_argument("--scaling", action="store_true")
    args = parser.parse_args()
    for name in args.problems.split(","):
        if name:
            compare(name, args.solvers.split(","), args.rtol, args.atol, args.repeat)
    if args.scaling:
        scaling()


if __name__ == "__main__":
    main()
