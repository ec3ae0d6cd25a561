"""``gelphase pattern-scan``: branches of steady patterns over a range of periods.

Parses the options, calls :func:`gelphase.patterns.scan.period_scan` and prints (or writes) its
result: a table, JSON, a netCDF file or a plot.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from .pattern import add_model_arguments, model_parameters

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``pattern-scan`` sub-command."""
    p = subparsers.add_parser(
        "pattern-scan",
        help="steady periodic patterns over a range of periods: energy, stability, folds",
        description=(
            "Follow the one-droplet pattern through a range of periods: a table of the pattern "
            "at N periods (free energy per length, amplitude, largest Bloch growth rate, "
            "stability), the stable band of periods, the equilibrium period (minimum of the free "
            "energy per length, for energy-consistent models) and the folds of the branch found by "
            "pseudo-arclength continuation."
        ),
    )
    add_model_arguments(p)
    p.add_argument("--periods", type=float, nargs=2, metavar=("P0", "P1"), required=True,
                   help="range of periods")
    p.add_argument("--n", type=int, default=20, help="periods in the table (default 20)")
    p.add_argument("--linear", action="store_true",
                   help="space the table's periods linearly (default: geometrically)")
    p.add_argument("--no-branch", dest="branch", action="store_false",
                   help="skip the pseudo-arclength continuation (folds)")
    p.add_argument("--output", "-o", metavar="FILE", default=None,
                   help="write the scan (profiles and table) to a netCDF file")
    p.add_argument("--plot", metavar="FILE", default=None,
                   help="plot energy per length and growth rate against the period to FILE")
    return p


def _num(x: Any) -> Any:
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _json(params, result: dict[str, Any]) -> dict[str, Any]:
    eq = result["equilibrium"]
    return {
        "parameters": params.to_dict(),
        "table": [{k: _num(v) for k, v in row.items()} for row in result["table"]],
        "stable_band": {k: _num(v) if not isinstance(v, list) else v
                        for k, v in result["band"].summary().items()},
        "equilibrium_period": None if eq is None else eq.period,
        "equilibrium_energy_density": None if eq is None else eq.energy_density,
        "folds": [float(v) for v in result["folds"]],
        "branch_end_reason": result["branch_end_reason"],
    }


def _format(params, result: dict[str, Any]) -> str:
    lines = [str(params), "",
             f"{'period':>10} {'N':>5} {'F/L':>14} {'amplitude':>10} {'phi_min':>9} "
             f"{'phi_max':>9} {'max growth':>12}  stable"]
    for r in result["table"]:
        if not r["found"]:
            lines.append(f"{r['period']:>10.5g}   (no one-droplet pattern)")
            continue
        lines.append(
            f"{r['period']:>10.5g} {r['n_points']:>5d} {r['energy_density']:>14.8g} "
            f"{r['amplitude']:>10.5g} {r['phi_min']:>9.5g} {r['phi_max']:>9.5g} "
            f"{r['max_growth']:>12.4e}  {'yes' if r['stable'] else 'no'}")
    band = result["band"]
    lines.append("")
    if band.intervals:
        parts = []
        for a, b in band.intervals:
            lo = f"{a:.5g}" + (" (range end)" if a == band.periods[0] else "")
            hi = f"{b:.5g}" + (" (range end)" if b == band.periods[-1] else "")
            parts.append(f"[{lo}, {hi}]")
        lines.append("stable periods              : " + ", ".join(parts))
    else:
        lines.append("stable periods              : none in the range")
    eq = result["equilibrium"]
    if eq is not None:
        lines.append(f"equilibrium period          : {eq.period:.6g} "
                     f"(F/L = {eq.energy_density:.10g})")
    else:
        from .. import patterns as pt

        why = ("model is not energy-consistent" if not pt.is_energy_consistent(params)
               else "no interior minimum of F/L in the range")
        lines.append(f"equilibrium period          : none ({why})")
    if result["branch_end_reason"] is not None:
        folds = ", ".join(f"{v:.6g}" for v in result["folds"]) or "none"
        lines.append(f"folds of the branch (period): {folds}")
        lines.append(f"branch ends                 : {result['branch_end_reason']}")
    return "\n".join(lines)


def _dataset(params, result: dict[str, Any]):
    import xarray as xr

    table = result["table"]
    states = [result["band"].states[list(result["band"].periods).index(r["period"])]
              if r["found"] else None for r in table]
    n = max((s.n_points for s in states if s is not None), default=1)
    phi = np.full((len(table), n), np.nan)
    sigma = np.full_like(phi, np.nan)
    for k, s in enumerate(states):
        if s is not None:
            phi[k, : s.n_points] = s.phi
            sigma[k, : s.n_points] = s.sigma

    def col(name, default=np.nan):
        return np.array([r.get(name, default) for r in table], dtype=float)

    data = {
        "energy_density": ("period", col("energy_density"), {"long_name": "free energy per length"}),
        "amplitude": ("period", col("amplitude")),
        "phi_min": ("period", col("phi_min")),
        "phi_max": ("period", col("phi_max")),
        "max_growth": ("period", col("max_growth"), {"long_name": "largest Bloch growth rate"}),
        "stable": ("period", col("stable", 0).astype(np.int8)),
        "n_points": ("period", col("n_points", 0).astype(np.int64)),
        "dx": ("period", col("dx")),
        "phi": (("period", "i"), phi, {"long_name": "network fraction at x = i dx"}),
        "sigma": (("period", "i"), sigma, {"long_name": "Cauchy stress at x = i dx"}),
    }
    attrs: dict[str, Any] = dict(params.to_dict())
    band = result["band"]
    attrs["stable_intervals"] = np.array(band.intervals, float).ravel()
    attrs["folds"] = np.array(result["folds"], float)
    eq = result["equilibrium"]
    attrs["equilibrium_period"] = math.nan if eq is None else eq.period
    attrs["branch_end_reason"] = result["branch_end_reason"] or ""
    return xr.Dataset(data, coords={"period": col("period")}, attrs=attrs)


def _plot(params, result: dict[str, Any], path: str) -> None:
    from matplotlib.figure import Figure

    from .. import patterns as pt

    table = [r for r in result["table"] if r["found"]]
    lam = np.array([r["period"] for r in table])
    E = np.array([r["energy_density"] for r in table])
    g = np.array([r["max_growth"] for r in table])
    fig = Figure(figsize=(5.0, 4.2), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(lam, E - pt.homogeneous_energy_density(params), "o-", ms=3, color="k")
    eq = result["equilibrium"]
    if eq is not None:
        ax1.axvline(eq.period, color="0.5", ls=":", lw=1)
    for v in result["folds"]:
        ax1.axvline(v, color="C3", ls="--", lw=0.8)
    ax1.set_ylabel(r"$F/\lambda - f(\bar\phi)$")
    ax2.plot(lam, g, "o-", ms=3, color="C0")
    ax2.set_yscale("symlog", linthresh=1e-9)
    from matplotlib.ticker import SymmetricalLogLocator

    ax2.yaxis.set_major_locator(SymmetricalLogLocator(base=1e3, linthresh=1e-9))
    ax2.axhline(0.0, color="0.6", lw=0.8)
    for a, b in result["band"].intervals:
        for ax in (ax1, ax2):
            ax.axvspan(a, b, color="C0", alpha=0.12, lw=0)
    ax2.set_ylabel("largest Bloch growth rate")
    ax2.set_xlabel(r"period $\lambda$")
    ax2.set_xscale("log")
    ax1.set_title(str(params), fontsize=6)
    fig.savefig(path)


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase pattern-scan``; returns the exit code."""
    from ..parameters import ParameterError

    params = model_parameters(args)
    p0, p1 = args.periods
    if not 0 < p0 < p1:
        raise ParameterError(f"--periods {p0:g} {p1:g}: need 0 < P0 < P1")
    if args.n < 2:
        raise ParameterError(f"--n {args.n}: need at least 2 periods")
    from ..patterns.scan import period_scan

    periods = np.linspace(p0, p1, args.n) if args.linear else np.geomspace(p0, p1, args.n)
    result = period_scan(params, periods, dx=args.dx, n_q=args.n_q, tol=args.tol, branch=args.branch)
    if args.json:
        print(json.dumps(_json(params, result), allow_nan=False))
    else:
        print(_format(params, result))
    if args.output:
        _dataset(params, result).to_netcdf(args.output, engine="h5netcdf")
        if not args.json:
            print(f"scan written to {args.output}")
    if args.plot:
        _plot(params, result, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return 0
