"""Quick start: linear stability, one simulation, and its droplet statistics.

    python examples/quickstart.py [--L 200] [--t-end 1e4]
"""

import argparse

from gelphase import Parameters, simulate
from gelphase.stability import instability_case, most_unstable_wavenumber


def main(L: float = 200.0, t_end: float = 1e4) -> None:
    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    k_star, s_max = most_unstable_wavenumber(params)
    print(f"{params}\n  case {int(instability_case(params))}, k* = {float(k_star):.4f}, s(k*) = {float(s_max):.4g}")
    ds = simulate(params, L=L, dx=0.5, t_end=t_end, seed=1, progress=False)
    for t in (1e2, 1e3, t_end):
        sel = ds.sel(time=t, method="nearest")
        print(f"  t = {float(sel.time):8.3g}: {int(sel.droplet_count):4d} droplets, "
              f"L_patt = {float(sel.pattern_length):6.2f}, F = {float(sel.free_energy):.5g}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--L", type=float, default=200.0)
    parser.add_argument("--t-end", type=float, default=1e4)
    args = parser.parse_args()
    main(args.L, args.t_end)
