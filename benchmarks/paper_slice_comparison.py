"""Figure 8 at chi = 3 of the demo and medium scales (their own runs: same points and seeds as in
``gelphase reproduce --scale demo|medium``), written into the output directory of a paper-slice
reproduction, where the report section of the slice compares with them; ``--table`` prints the
measured cost per modulus of the three against the cost model (benchmarks/RESULTS.md).

    PYTHONPATH=src nice -n 19 .venv/bin/python benchmarks/paper_slice_comparison.py DIR [--estimate]
    gelphase reproduce --scale paper-slice -o DIR      # the report, with the comparison
    PYTHONPATH=src .venv/bin/python benchmarks/paper_slice_comparison.py DIR --table
"""

import dataclasses
import json
import sys
import warnings


def main(out: str, estimate_only: bool = False) -> None:
    """Run (or only estimate) the demo and medium figure 8 sweeps at chi = 3 into ``out``."""
    from gelphase.reproduce import SCALES, estimate_cost, format_estimate, run_sweeps, sweep_specs

    for name in ("demo", "medium"):
        scale = dataclasses.replace(SCALES[name], chi_coarsening=(3.0,))
        specs = {"fig8_coarsening": sweep_specs(scale)["fig8_coarsening"]}
        print(name, format_estimate(estimate_cost(specs, f"{out}/data/{name}"), 2), flush=True)
        if not estimate_only:
            run_sweeps(specs, f"{out}/data/{name}", workers=2, progress=False)


def table(out: str) -> None:
    """Steps, measured and estimated wall time per run, by scale and modulus (complete runs)."""
    from pathlib import Path

    import numpy as np

    from gelphase.ensembles import collate
    from gelphase.reproduce import run_cost

    warnings.simplefilter("ignore", RuntimeWarning)
    print("scale            L   t_end   G = K  runs  steps (mean)  wall s (mean)  estimate s  "
          "fast-forwarded")
    for name in ("paper-slice", "medium", "demo"):
        directory = Path(out) / "data" / name / "fig8_coarsening"
        if not directory.exists():
            continue
        ds = collate(directory, write=False).squeeze()
        grid = json.loads(ds.attrs["sweep"])["grid"]
        t_end = float(ds.time[-1])
        wall, steps = ds.wall_time.values, ds.steps.values
        ok = ds.status.values == 1
        ff = (np.isfinite(ds.fast_forwarded_from.values) & ok).sum(axis=-1)
        est = np.array([run_cost({"G": g, "ell": 2.0}, grid["L"], grid["dx"], t_end)
                        for g in ds.G.values])
        for g, w, s, e, f, o in zip(ds.G.values, wall, steps, est, ff, ok):
            if o.any():
                print(f"{name:<12} {grid['L']:>5g} {t_end:>7g} {g:>7g} {o.sum():>5} "
                      f"{np.mean(s[o]):>13.0f} {np.mean(w[o]):>14.1f} {e:>11.1f} {f:>15}")
        print(f"{name:<12} total: {ok.sum()} runs, measured {np.sum(wall[ok]):.0f} core-s, "
              f"estimated {np.sum(est * ok.sum(-1)):.0f} core-s")


if __name__ == "__main__":
    if "--table" in sys.argv[2:]:
        table(sys.argv[1])
    else:
        main(sys.argv[1], "--estimate" in sys.argv[2:])
