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
    if int(a.get("dims", 1)) == 2:
        return summary_2d(ds, path)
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


def summary_2d(ds: xr.Dataset, path: str = "") -> str:
    """Human-readable summary of a 2D run dataset (:mod:`gelphase.twod.simulation`)."""
    from ..observers import summary_lines
    from ..parameters import parameter_specs

    a = ds.attrs
    t = ds.time.values
    lines = [
        f"run {path}".rstrip() + f"  [{a.get('status', '?')}]  gelphase {a.get('gelphase_version', '?')}"
        + "  (2D)",
        "parameters: " + ", ".join(f"{k}={a[k]}" for k in parameter_specs() if k in a),
        f"reference cell: L = ({a.get('L1')}, {a.get('L2')}), N = ({a.get('N1')}, {a.get('N2')}); "
        f"base {a.get('base')}, Fbar = diag{tuple(float(f) for f in np.atleast_1d(a.get('Fbar', [])))}; "
        f"seed={a.get('seed')}, noise={a.get('noise')}",
        f"times: {t.size} outputs" + (f", t = {t[0]:g} .. {t[-1]:g}" if t.size else ""),
    ]
    if t.size:
        phi = ds.phi.values[-1]
        volume = ds.solvent_volume.values
        lines += [
            f"phi at the last output: {np.nanmin(phi):.4g} .. {np.nanmax(phi):.4g}",
            f"free energy: {ds.free_energy.values[0]:.8g} -> {ds.free_energy.values[-1]:.8g}",
            f"solvent volume drift: {np.max(np.abs(volume / volume[0] - 1)):.2e} (relative); "
            f"largest mechanical residual {np.nanmax(ds.mechanical_residual.values):.2e}",
        ]
        if "grid_scale_fraction" in ds.variables:  # files written before it was recorded lack it
            from ..twod.grid import RESOLVED_GRID_SCALE_FRACTION

            fraction = float(ds.grid_scale_fraction.values[-1])
            lines.append(
                f"grid-scale share of the swelling at the last output: {fraction:.3g}"
                + (f" (above {RESOLVED_GRID_SCALE_FRACTION:g}: the reference grid does not resolve "
                   "the pattern; docs/twod.md, 'Resolution')"
                   if fraction > RESOLVED_GRID_SCALE_FRACTION else "")
            )
    lines.append("solver {}: ".format(a.get("solver")) + ", ".join(
        f"{k[6:]}={a[k]:.4g}" if k.endswith("wall_time") else f"{k[6:]}={int(a[k])}"
        for k in a if k.startswith("stats_")
    ))
    lines.extend(summary_lines(ds))
    if a.get("error"):
        lines.append(f"error: {a['error']}")
    return "\n".join(lines)


def _summary_variables(path: str) -> tuple[str, ...]:
    """The variables :func:`summary` needs from the run file at ``path`` (1D or 2D)."""
    try:
        import h5netcdf

        with h5netcdf.File(path, "r") as f:
            if int(f.attrs.get("dims", 1)) == 2:
                return SUMMARY_VARIABLES_2D
    except Exception:  # noqa: BLE001 - open_run_file reports unreadable files
        pass
    return SUMMARY_VARIABLES


#: variables :func:`summary_2d` reads
SUMMARY_VARIABLES_2D = ("time", "phi", "free_energy", "solvent_volume", "mechanical_residual")

#: variables :func:`summary` reads
SUMMARY_VARIABLES = ("time", "mass", "free_energy", "droplet_count", "mean_droplet_size",
                     "pattern_length")


def run(args: argparse.Namespace) -> int:
    from ._inputs import open_run_file

    print(summary(open_run_file(args.file, _summary_variables(args.file)), args.file))
    return 0
