"""Runs of the local P1 scheme from noise to rest (docs/model2d.md, section 11).

``simulate(..., scheme="local")``: the 2D NDF integrator with GMRES preconditioned by reused
SuperLU factorisations of the scheme's sparse Newton matrix
(:class:`gelphase.twod.local.problem.LocalProblem2D`). The benchmark case is phi_mean 0.4,
chi 3, G = K = 0.05 (``--G``), ell 2 (``--ell``), isotropic cell, dx 0.5, noise 1e-3, rtol 1e-5.
The script prints, at every output time (10 per decade):

- steps, Newton corrections and GMRES iterations per correction;
- the range of phi and the free energy, flagged if it rises by more than round-off;
- the numbers of solvent-rich and network-rich domains (periodic labelling, twod.analysis),
  the morphology (twod.analysis.classify) and the lab-frame length of the structure-factor peak
  (twod.analysis.peak_wavelength);
- the wall time so far.

    OMP_NUM_THREADS=1 python benchmarks/bench_local_scheme_run.py [--n 32] [--t-end 1e6]
        [--penalty 0.1] [--ell 2] [--G 0.05] [--seed 0] [--linear-solver superlu|pardiso]
        [--factor-precision double|single] [--max-order 5] [--c-change 0.6]
        [--refresh 8] [--preconditioner coarse-smoothing|extended] [--breakdown] [--output run.nc]

``--breakdown`` also prints, per factorisation slot (the steps' and the equilibrium solves'),
the numbers and wall times of assemblies, factorisations and preconditioner applications (the
latter including the factorisations they trigger), and the time in the equilibrium solves.
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from gelphase.simulation import SimulationError
from gelphase.twod import simulate
from gelphase.twod.analysis import classify, domain_count, peak_wavelength


def report(ds) -> None:
    phi = ds.phi.values
    F = ds.free_energy.values
    dx = (float(ds.attrs["dx1"]), float(ds.attrs["dx2"]))
    stretches = np.asarray(ds.attrs["Fbar"], dtype=float).ravel()
    print(f"{'t':>10} {'steps':>6} {'phi':>13} {'F':>14} {'solvent':>7} {'network':>7} "
          f"{'length':>7}  morphology")
    for k, t in enumerate(ds.time.values):
        rises = k > 0 and F[k] > F[k - 1] + 1e-12 * abs(F[k - 1])
        print(f"{t:10.3g} {int(ds.steps.values[k]):6d} {phi[k].min():6.3f}-{phi[k].max():.3f} "
              f"{F[k]:14.8f}{'*' if rises else ' '} {domain_count(phi[k]):7d} "
              f"{domain_count(phi[k], phase='network'):7d} {peak_wavelength(phi[k], dx, stretches):7.2f}  "
              f"{classify(phi[k], dx).kind}")
    a = ds.attrs
    print(f"status {a['status']}: {a['stats_steps']} steps, {a['stats_newton_iterations']} Newton, "
          f"{a['stats_krylov_iterations'] / max(a['stats_newton_iterations'], 1):.1f} GMRES per "
          f"Newton, {a['stats_factorizations']} factorisations, wall {a['stats_wall_time']:.0f} s "
          "(* = free energy rises)")


def instrument(refresh: int | None) -> tuple[dict, dict]:
    """Wrap the local problem's assembly, factorisation and preconditioner, and the equilibrium
    solves, to count their calls and times per slot; set the GMRES refresh threshold."""
    import gelphase.twod.integrator as integrator
    import gelphase.twod.local.problem as problem

    times, counts = collections.defaultdict(float), collections.Counter()
    cls = problem.LocalProblem2D

    def timed(name_of, function):
        def wrapper(self, *args, **kwargs):
            name = name_of(self, *args)
            t0 = time.perf_counter()
            out = function(self, *args, **kwargs)
            times[name] += time.perf_counter() - t0
            counts[name] += 1
            return out
        return wrapper

    def slot_name(kind):
        return lambda self, slot, *args: f"{kind} ({'equilibrium' if slot is self._factors['equilibrium'] else 'step'})"

    cls._assemble = timed(slot_name("assembly"), cls._assemble)
    cls._factorise = timed(slot_name("factorisation"), cls._factorise)
    cls.precondition = timed(
        lambda self, x, c: f"preconditioner ({'equilibrium' if c == 0.0 else 'step'})", cls.precondition)
    solve = integrator.consistent_state

    def consistent_state(*args, **kwargs):
        t0 = time.perf_counter()
        out = solve(*args, **kwargs)
        times["equilibrium solves"] += time.perf_counter() - t0
        counts["equilibrium solves"] += 1
        return out

    integrator.consistent_state = consistent_state
    if refresh is not None:
        init = cls.__init__

        def __init__(self, *args, **kwargs):
            init(self, *args, **kwargs)
            self.refresh = refresh

        cls.__init__ = __init__
    return times, counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32, help="grid points per axis (dx = 0.5)")
    ap.add_argument("--t-end", type=float, default=1e6)
    ap.add_argument("--penalty", type=float, default=0.1, help="swelling_penalty beta")
    ap.add_argument("--ell", type=float, default=2.0)
    ap.add_argument("--G", type=float, default=0.05, help="G = K")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--linear-solver", default="superlu", help="superlu or pardiso")
    ap.add_argument("--factor-precision", default="double", help="double or single step factors")
    ap.add_argument("--max-order", type=int, default=None,
                    help="highest NDF order (default: the scheme's own, 5)")
    ap.add_argument("--c-change", type=float, default=None,
                    help="relative change of c that refactorises (default: the scheme's C_CHANGE)")
    ap.add_argument("--refresh", type=int, default=None,
                    help="GMRES iterations above which a slot refactorises (default: the scheme's, 8)")
    ap.add_argument("--equilibrium-refresh", type=int, default=None,
                    help="GMRES iterations above which an equilibrium solve refactorises")
    ap.add_argument("--equilibrium-precision", default=None, help="double or single equilibrium factors")
    ap.add_argument("--preconditioner", default=None,
                    help="coarse-smoothing (the default) or extended (the local scheme's setting)")
    ap.add_argument("--breakdown", action="store_true", help="counts and times per factorisation slot")
    ap.add_argument("--output", default=None, help="netCDF file to keep the run in")
    args = ap.parse_args()
    times, counts = instrument(args.refresh) if args.breakdown or args.refresh is not None else ({}, {})
    if args.c_change is not None:
        import gelphase.twod.local.problem as problem

        problem.C_CHANGE = args.c_change
    if args.equilibrium_refresh is not None or args.equilibrium_precision is not None:
        import gelphase.twod.local.problem as problem

        if args.equilibrium_refresh is not None:
            problem.EQUILIBRIUM_REFRESH = args.equilibrium_refresh
        if args.equilibrium_precision is not None:
            problem.EQUILIBRIUM_PRECISION = args.equilibrium_precision
    params = dict(phi_mean=0.4, chi=3.0, G=args.G, K=args.G, ell=args.ell)
    try:
        ds = simulate(params, L=(0.5 * args.n, 0.5 * args.n), dx=0.5, t_end=args.t_end,
                      seed=args.seed, scheme="local", swelling_penalty=args.penalty,
                      linear_solver=args.linear_solver, factor_precision=args.factor_precision,
                      preconditioner=args.preconditioner,
                      output=args.output, rtol=1e-5, atol=1e-7, progress=False,
                      solver_options={} if args.max_order is None else {"max_order": args.max_order})
    except SimulationError as exc:
        print(f"failed: {exc}")
        ds = exc.dataset
    report(ds)
    if args.breakdown:
        print(f"{'':34} {'calls':>7} {'wall s':>8}")
        for name in sorted(times):
            print(f"{name:34} {counts[name]:7d} {times[name]:8.1f}")


if __name__ == "__main__":
    main()
