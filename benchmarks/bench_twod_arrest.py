"""Arrested 2D patterns against the 1D model: pattern lengths at the end of local-scheme runs.

For each 2D run file given (from ``bench_local_scheme_run.py --output``; isotropic cell), the
script prints at the last output time the morphology, the numbers of network-rich and
solvent-rich domains, the lab-frame length of the structure-factor peak, and the length per
network-rich domain ``sqrt(lab area / count)``. It then runs the 1D model at the same
parameters (stress "variational", flux A, ``--L`` long, dx 0.5, noise 1e-3, seed 0, to the
2D runs' final time) and prints its pattern length ``L / droplet count`` and whether its
droplet count is fixed over the last decade, and the fastest-growing wavelengths
``2 pi / k*`` of the 2D isotropic state (lab frame) and of the 1D state.

    OMP_NUM_THREADS=1 python benchmarks/bench_twod_arrest.py run64.nc [run32.nc ...] [--L 2000]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import xarray as xr

import gelphase
from gelphase.analysis import droplet_count
from gelphase.twod import stability as st2
from gelphase.twod.analysis import classify, domain_count, peak_wavelength


def two_d(path: str) -> tuple[dict, float]:
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    a = ds.attrs
    params = json.loads(a["parameters"])
    phi = ds.phi.values[-1]
    dx = (float(a["dx1"]), float(a["dx2"]))
    stretches = np.asarray(a["Fbar"], dtype=float).ravel()
    area = stretches[0] * float(a["L1"]) * stretches[1] * float(a["L2"])
    network = domain_count(phi, phase="network")
    t = float(ds.time.values[-1])
    print(f"{path}: {a['N1']} x {a['N2']} points, lab cell {stretches[0] * float(a['L1']):.1f} x "
          f"{stretches[1] * float(a['L2']):.1f}, t = {t:g}, scheme {a.get('scheme', 'spectral')}")
    print(f"   {classify(phi, dx).kind}: {network} network-rich and {domain_count(phi)} solvent-rich "
          f"domains; structure-factor length {peak_wavelength(phi, dx, stretches):.2f}; "
          f"sqrt(area / network domains) {math.sqrt(area / max(network, 1)):.2f}")
    return params, t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--L", type=float, default=2000.0, help="length of the 1D domain")
    args = ap.parse_args()
    params, t_end = None, 0.0
    for path in args.runs:
        params, t = two_d(path)
        t_end = max(t_end, t)
    keep = ("phi_mean", "chi", "G", "K", "ell", "phi0")
    point = {k: params[k] for k in keep}
    k_lab, s_max = st2.most_unstable_wavenumber({**point, "stress": "variational"}, base="isotropic",
                                               direction=1, frame="lab")
    one = gelphase.stability.summary({**point, "stress": "variational", "flux": "A"})
    print(f"fastest-growing wavelength 2 pi / k*: 2D isotropic (lab) {2 * np.pi / float(np.squeeze(k_lab)):.2f}, "
          f"1D {2 * np.pi / one['k_star']:.2f}")
    times = [t_end / 10.0, t_end / 3.0, t_end]
    ds = gelphase.simulate(gelphase.Parameters(**point, stress="variational", flux="A"), L=args.L,
                           dx=0.5, times=times, seed=0, progress=False)
    counts = droplet_count(ds.phi.values)
    print(f"1D, L = {args.L:g}: droplets {list(map(int, counts))} at t = {times}; pattern length "
          f"L / count {args.L / counts[-1]:.2f} at t = {t_end:g}"
          f"{' (count fixed over the last decade)' if counts[0] == counts[-1] else ''}")


if __name__ == "__main__":
    main()
