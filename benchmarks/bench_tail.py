"""The arrested tail of a run: where the steps go after the droplet count stops changing.

Runs solver entries (the syntax of ``bench_simulation.py``: ``name[+option=value...][@rtol]``)
side by side in one process on one problem of ``bench_simulation.PROBLEMS`` (optionally at
another ``L`` or ``t_end``), with the step check of a real run (``disc.check_state``), and
a reference run at ``--ref-factor`` (100) times smaller rtol and atol. Prints, per entry,
the steps, factorisations, Newton iterations and wall time per decade of time, the share of
steps and wall time after ``--arrest`` (the time from which the droplet count is fixed), and
the agreement with the reference at every output time (10 per decade): droplet counts (and
so L_patt = L / count), free energy, and the distance of phi in the norm of the local error
test (``atol + rtol |phi|``, RMS), besides the same distances for the first entry.

    python benchmarks/bench_tail.py --problems P1 --L 4000
    python benchmarks/bench_tail.py --problems P1 --solvers bdf,bdf+reuse_backoff=0+refactor_on_failure=False
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from bench_simulation import PROBLEMS, parse_entry
from gelphase import Parameters
from gelphase.analysis import droplet_count
from gelphase.discretisation import Discretisation
from gelphase.grid import PeriodicGrid
from gelphase.integrators import get_integrator
from gelphase.simulation import default_output_times, initial_profile


def run(disc, y0, times, solver, rtol, atol, options):
    integ = get_integrator(solver)(disc, 0.0, y0, rtol=rtol, atol=atol, check=disc.check_state,
                                   **options)
    b = disc.n_fields
    rows = []
    start = time.perf_counter()
    for t in times:
        phi = integ.advance(t)[::b].copy()
        st = integ.stats
        rows.append(dict(t=t, wall=time.perf_counter() - start, steps=st.steps, lu=st.factorizations,
                         newton=st.newton_iterations, failures=st.newton_failures, phi=phi,
                         count=int(droplet_count(phi)), energy=float(disc.free_energy(phi))))
    return integ, rows


def decades(rows, arrest):
    print(f"  {'decade':>10} {'steps':>6} {'LU':>6} {'newton':>7} {'N fail':>6} {'wall s':>8}")
    prev = dict(t=0.0, wall=0.0, steps=0, lu=0, newton=0, failures=0)
    lo = 0.0
    for r in rows:
        if not np.isclose(math.log10(r["t"]), round(math.log10(r["t"]))) and r is not rows[-1]:
            continue
        d = {k: r[k] - prev[k] for k in ("wall", "steps", "lu", "newton", "failures")}
        print(f"  {lo:10.0e} {d['steps']:6d} {d['lu']:6d} {d['newton']:7d} {d['failures']:6d} {d['wall']:8.2f}")
        prev, lo = r, r["t"]
    at = next(r for r in rows if r["t"] >= arrest)
    end = rows[-1]
    print(f"  after t = {arrest:g}: {100 * (1 - at['steps'] / end['steps']):.1f}% of the steps, "
          f"{100 * (1 - at['wall'] / end['wall']):.1f}% of the wall time "
          f"({end['steps'] - at['steps']} steps, {end['wall'] - at['wall']:.2f} of {end['wall']:.2f} s)")


def agreement(rows, ref, rtol, atol):
    counts = sum(a["count"] != b["count"] for a, b in zip(rows, ref))
    energy = max(abs(a["energy"] - b["energy"]) / abs(b["energy"]) for a, b in zip(rows, ref))
    dist = [float(np.sqrt(np.mean(((a["phi"] - b["phi"]) / (atol + rtol * np.abs(b["phi"]))) ** 2)))
            for a, b in zip(rows, ref)]
    return counts, energy, max(dist), dist[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", default="P1")
    ap.add_argument("--L", type=float, default=None, help="domain length (default: the problem's)")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--solvers", default="bdf,bdf+reuse_backoff=0+refactor_on_failure=False")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--arrest", type=float, default=3e5, help="time from which the count is fixed")
    ap.add_argument("--ref-factor", type=float, default=100.0, help="0: no reference run")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=1,
                    help="run every entry this many times, interleaved, and keep the fastest")
    args = ap.parse_args()
    for name in args.problems.split(","):
        kw, L, t_end = PROBLEMS[name]
        L = args.L or L
        t_end = args.t_end or t_end
        params = Parameters(**kw)
        grid = PeriodicGrid(L, 0.5)
        disc = Discretisation(params, grid)
        y0 = disc.consistent_state(initial_profile(params, grid, args.seed, 1e-3))
        times = default_output_times(t_end)[1:]
        print(f"\n{name}-like: L = {L:g}, N = {disc.n_points}, t_end = {t_end:g}, rtol = {args.rtol:g}, "
              f"atol = {args.atol:g}, {len(times)} output times"
              + (f"; times: fastest of {args.repeat} interleaved runs" if args.repeat > 1 else ""))
        run(disc, y0, times[:3], "bdf", args.rtol, args.atol, {})  # load the compiled kernels
        results, integs = {}, {}
        for _ in range(args.repeat):
            for entry in args.solvers.split(","):
                solver, options, rt = parse_entry(entry, args.rtol)
                integ, rows = run(disc, y0, times, solver, rt, args.atol * rt / args.rtol, options)
                if entry not in results or rows[-1]["wall"] < results[entry][-1]["wall"]:
                    results[entry], integs[entry] = rows, integ
        for entry, rows in results.items():
            st = integs[entry].stats
            print(f"{entry}: {st.steps} steps, {st.failed_steps} failed ({st.error_test_failures} error "
                  f"test, {st.newton_failures} Newton), {st.jacobians} Jacobians, {st.factorizations} LU, "
                  f"{st.newton_iterations} Newton iterations, {rows[-1]['wall']:.2f} s; "
                  f"droplets at 1e2, 1e3, ...: "
                  + ", ".join(str(r["count"]) for r in rows
                              if r["t"] >= 100 and np.isclose(math.log10(r["t"]), round(math.log10(r["t"])))))
            decades(rows, args.arrest)
        entries = list(results)
        if args.ref_factor > 0:
            f = args.ref_factor
            _, ref = run(disc, y0, times, "bdf", args.rtol / f, args.atol / f, {"mixed_precision": False})
            print(f"reference: bdf at rtol = {args.rtol / f:g}, atol = {args.atol / f:g}, float64 factors, "
                  f"{ref[-1]['wall']:.1f} s")
            for entry in entries:
                c, e, dmax, dend = agreement(results[entry], ref, args.rtol, args.atol)
                print(f"  {entry} against the reference: droplet counts differ at {c} of {len(ref)} output "
                      f"times; free energy to {e:.1e} (relative); phi within {dmax:.3g} (largest over the "
                      f"outputs), {dend:.3g} at t_end, in the error norm")
        for entry in entries[1:]:
            c, e, dmax, dend = agreement(results[entry], results[entries[0]], args.rtol, args.atol)
            print(f"  {entry} against {entries[0]}: counts differ at {c} output times; free energy to "
                  f"{e:.1e}; phi within {dmax:.3g} ({dend:.3g} at t_end)")
        if len(entries) > 1:
            a, b = results[entries[0]][-1], results[entries[1]][-1]
            at = lambda rows: next(r for r in rows if r["t"] >= args.arrest)  # noqa: E731
            ta, tb = at(results[entries[0]]), at(results[entries[1]])
            print(f"ratio {entries[1]} / {entries[0]}: wall {b['wall'] / a['wall']:.2f}x, steps "
                  f"{b['steps'] / a['steps']:.2f}x; after t = {args.arrest:g}: wall "
                  f"{(b['wall'] - tb['wall']) / (a['wall'] - ta['wall']):.2f}x, steps "
                  f"{(b['steps'] - tb['steps']) / (a['steps'] - ta['steps']):.2f}x")


if __name__ == "__main__":
    main()
