"""Figure 8 at chi = 3 of the demo and medium scales (their own runs, same points and seeds), into
the output directory of the paper-slice reproduction, for the comparison of its report section."""
import dataclasses
import sys

from gelphase.reproduce import SCALES, estimate_cost, format_estimate, run_sweeps, sweep_specs

out = sys.argv[1]
estimate_only = "--estimate" in sys.argv
for name in ("demo", "medium"):
    scale = dataclasses.replace(SCALES[name], chi_coarsening=(3.0,))
    specs = {"fig8_coarsening": sweep_specs(scale)["fig8_coarsening"]}
    print(name, format_estimate(estimate_cost(specs, f"{out}/data/{name}"), 2))
    if not estimate_only:
        run_sweeps(specs, f"{out}/data/{name}", workers=2, progress=False)
