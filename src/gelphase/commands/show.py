"""``gelphase show``: print a summary of a run's output file."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
import xarray as xr

__all__ = ["add_parser", "run", "summary"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("show", help="summarise a run's netCDF output",
                              description="Print parameters, status, diagnostics and solver statistics of a run.")
    p.add_argument("file", help="netCDF file written by gelphase simulate")
    return p


def summary(ds: xr.Dataset, path: str = "") -> str:
    """Human-readable summary of a run dataset."""
    from ..parameters import parameter_specs

    a = ds.attrs
    t = ds.time.values
    mass = ds.mass.values
    lines = [
        f"run {path}".rstrip() + f"  [{a.get('status', '?')}]  gelphase {a.get('gelphase_version', '?')}",
        "parameters: " + ", ".join(f"{k}={a[k]}" for k in parameter_specs() if k in a),
        f"grid: L={a.get('L')}, dx={a.get('dx')}, N={a.get('N')}; seed={a.get('seed')}, noise={a.get('noise')}",
        f"times: {t.size} outputs, t = {t[0]:g} .. {t[-1]:g}",
        f"droplets at the last output: {int(ds.droplet_count.values[-1])} "
        f"(mean size {ds.mean_droplet_size.values[-1]:.4g}, pattern length {ds.pattern_length.values[-1]:.4g})",
        f"free energy: {ds.free_energy.values[0]:.8g} -> {ds.free_energy.values[-1]:.8g}",
        f"mass drift: {np.max(np.abs(mass / mass[0] - 1)):.2e} (relative)",
        "solver {}: ".format(a.get("solver")) + ", ".join(
            f"{k[6:]}={a[k]:.4g}" if k.endswith("wall_time") else f"{k[6:]}={int(a[k])}"
            for k in a if k.startswith("stats_")
        ),
    ]
    from ..observers import summary_lines

    lines.extend(summary_lines(ds))  # user observers
    if a.get("error"):
        lines.append(f"error: {a['error']}")
    return "\n".join(lines)


#: variables :func:`summary` reads
SUMMARY_VARIABLES = ("time", "mass", "free_energy", "droplet_count", "mean_droplet_size",
                     "pattern_length")


def run(args: argparse.Namespace) -> int:
    from ._inputs import open_run_file

    print(summary(open_run_file(args.file, SUMMARY_VARIABLES), args.file))
    return 0
