"""Figure 8 at chi = 3 of the demo and medium scales (their own runs: same points and seeds as in
``gelphase reproduce --scale demo|medium``), written into the output directory of a paper-slice
reproduction, where the report section of the slice compares with them.

    PYTHONPATH=src nice -n 19 .venv/bin/python benchmarks/paper_slice_comparison.py DIR [--estimate]
    gelphase reproduce --scale paper-slice -o DIR      # the report, with the comparison
"""

import dataclasses
import sys


def main(out: str, estimate_only: bool = False) -> None:
    from gelphase.reproduce import SCALES, estimate_cost, format_estimate, run_sweeps, sweep_specs

    for name in ("demo", "medium"):
        scale = dataclasses.replace(SCALES[name], chi_coarsening=(3.0,))
        specs = {"fig8_coarsening": sweep_specs(scale)["fig8_coarsening"]}
        print(name, format_estimate(estimate_cost(specs, f"{out}/data/{name}"), 2), flush=True)
        if not estimate_only:
            run_sweeps(specs, f"{out}/data/{name}", workers=2, progress=False)


if __name__ == "__main__":
    main(sys.argv[1], "--estimate" in sys.argv[2:])
