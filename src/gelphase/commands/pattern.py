"""``gelphase pattern``: one steady periodic pattern, its free energy and its stability."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ..parameters import Parameters
from ._options import add_parameter_arguments, parameters_from_args

__all__ = ["add_parser", "run", "add_model_arguments", "model_parameters", "analyse"]


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """The model options shared by ``pattern`` and ``pattern-scan``."""
    add_parameter_arguments(p)
    p.add_argument("--dx", type=float, default=0.5,
                   help="target grid spacing; N = round(period / dx) points (default 0.5)")
    p.add_argument("--n-q", dest="n_q", type=int, default=8,
                   help="Bloch wavenumbers q = pi j / (n_q period), j = 0..n_q (default 8)")
    p.add_argument("--tol", type=float, default=1e-9,
                   help="growth rates up to this count as neutral (default 1e-9)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def model_parameters(args: argparse.Namespace) -> Parameters:
    """Parameters from the shared options."""
    return parameters_from_args(args)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``pattern`` sub-command."""
    p = subparsers.add_parser(
        "pattern",
        help="steady periodic pattern of a given period: state, free energy, stability",
        description=(
            "Compute the steady one-droplet pattern of the given period by Newton's method on "
            "the discretisation gelphase simulates (mean fixed at phi_mean, zero flux), its free "
            "energy per unit length, and its linear stability against Bloch perturbations "
            "spanning any number of periods."
        ),
    )
    add_model_arguments(p)
    p.add_argument("--period", type=float, required=True, help="period lambda of the pattern")
    p.add_argument("--m", type=int, default=None,
                   help="examine only perturbations fitting m periods (q = 2 pi j/(m period))")
    p.add_argument("--output", "-o", metavar="FILE", default=None,
                   help="write phi and sigma on the period to a netCDF file")
    p.add_argument("--plot", metavar="FILE", default=None,
                   help="plot phi and sigma over three periods to FILE")
    return p


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def analyse(params: Parameters, period: float, *, dx: float = 0.5, n_q: int = 8,
            m: int | None = None, tol: float = 1e-9) -> tuple[Any, Any, dict[str, Any]]:
    """Pattern, stability and a JSON-ready summary ``{"parameters", "state", "stability"}``."""
    from .. import patterns as pt

    state = pt.steady_state(params, period, dx=dx)
    stab = pt.pattern_stability(state, m=m, n_q=n_q, tol=tol)
    summary = {
        "parameters": params.to_dict(),
        "state": {k: (_num(v) if isinstance(v, float) else v) for k, v in state.summary().items()},
        "stability": {k: (_num(v) if isinstance(v, float) else v)
                      for k, v in stab.summary().items()},
    }
    return state, stab, summary


def _format(params: Parameters, summary: dict[str, Any]) -> str:
    s, b = summary["state"], summary["stability"]
    spanned = b["periods_spanned"]
    where = ("every period alike (q = 0)" if spanned is None
             else f"q = {b['q_max']:.4g}, spanning {spanned:.4g} periods")
    verdict = "stable" if b["stable"] else "UNSTABLE"
    lines = [
        str(params),
        f"period                      : {s['period']:.6g} (N = {s['n_points']}, dx = {s['dx']:.4g})",
        f"phi range                   : [{s['phi_min']:.6g}, {s['phi_max']:.6g}]",
        f"sigma range                 : [{s['sigma_min']:.6g}, {s['sigma_max']:.6g}]",
        f"free energy per length F/L  : {s['energy_density']:.10g}"
        f" (homogeneous {s['homogeneous_energy_density']:.10g})",
        f"steady-state residual       : max |phi_t| = {s['residual']:.2e}",
        f"energy-consistent model     : {'yes' if s['energy_consistent'] else 'no'}",
        f"Bloch stability             : {verdict} (tolerance {b['threshold']:.1e})",
        f"largest growth rate         : {b['max_growth']:.4e} at {where}",
        f"grid pinning rate           : {b['pinning_rate']:.2e}",
    ]
    return "\n".join(lines)


def _plot(state: Any, path: str) -> None:
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0, 2.8), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(3 * state.n_points) * state.dx
    ax.plot(x, state.tile(3), color="C0", label=r"$\phi$")
    ax.set_xlabel(r"$x$")
    ax.set_ylabel(r"network fraction $\phi$", color="C0")
    ax2 = ax.twinx()
    ax2.plot(x, np.tile(state.sigma, 3), color="C1", label=r"$\sigma$")
    ax2.set_ylabel(r"stress $\sigma$", color="C1")
    ax.set_title(f"steady pattern, period {state.period:.4g} ({state.params})", fontsize=6)
    fig.savefig(path)


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase pattern``; returns the exit code."""
    import sys

    from .. import patterns as pt

    params = model_parameters(args)
    try:
        state, _, summary = analyse(params, args.period, dx=args.dx, n_q=args.n_q, m=args.m,
                                    tol=args.tol)
    except pt.PatternError as exc:
        print(f"gelphase pattern: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(_format(params, summary))
    if args.output:
        state.to_dataset().to_netcdf(args.output, engine="h5netcdf")
        if not args.json:
            print(f"pattern written to {args.output}")
    if args.plot:
        _plot(state, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return 0
