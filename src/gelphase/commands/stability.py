"""``gelphase stability``: linear stability of one homogeneous state (paper, section 3)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ..parameters import Parameters
from ..stability import summary as analyse
from ._options import add_parameter_arguments, parameters_from_args

__all__ = ["add_parser", "run", "analyse"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``stability`` sub-command."""
    p = subparsers.add_parser(
        "stability",
        help="linear stability analysis of a homogeneous state",
        description=(
            "Linear stability of the uniformly swollen network: instability case (1-4), most "
            "unstable wavenumber k*, its growth rate s(k*), the unstable band [k1, k2] and the "
            "macroscopic and patterned spinodals (values of chi) at the given parameters. "
            "The growth rate is that of the model as simulated (flux form A by default)."
        ),
    )
    add_parameter_arguments(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--plot", metavar="FILE", default=None,
                   help="write the dispersion curve s(k) to FILE (format from the extension)")
    return p


def _format(params: Parameters, result: dict[str, Any]) -> str:
    from ..stability import CASE_DESCRIPTIONS

    band = result["band"]
    band_text = "none (stable)" if band is None else f"[{band[0]:.6g}, {band[1]:.6g}]"
    lines = [
        str(params),
        f"instability case            : {result['case']} ({CASE_DESCRIPTIONS[result['case']]})",
        f"most unstable wavenumber k* : {result['k_star']:.6g}",
        f"growth rate s(k*)           : {result['s_max']:.6g}",
        f"unstable band [k1, k2]      : {band_text}",
        f"chi on macroscopic spinodal : {result['chi_spinodal_macro']:.6g}",
        f"chi on patterned spinodal   : {result['chi_spinodal_patterned']:.6g}",
    ]
    return "\n".join(lines)


def _plot(params: Parameters, result: dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .. import stability as st

    scale = max(result["band"][1] if result["band"] else 0.0, result["k_star"] or 0.0)
    if scale <= 0:
        coef = st.dispersion_coefficients(params)
        scale = math.sqrt(max(float(coef.Df), 0.0) + 1.0)
    k = np.linspace(0.0, 1.3 * scale, 801)
    s = st.growth_rate(k, params)
    fig, ax = plt.subplots(figsize=(4.5, 3.2), layout="constrained")
    ax.plot(k, s, color="C0", label=f"case {result['case']}")
    ax.axhline(0.0, color="0.6", lw=0.8)
    if result["k_star"]:
        ax.plot([result["k_star"]], [result["s_max"]], "o", color="C3", ms=4,
                label=r"$k_*$")
    if result["band"]:
        ax.axvspan(*result["band"], color="C0", alpha=0.12, lw=0, label="unstable band")
    if result["s_max"]:
        top = abs(result["s_max"])
        ax.set_ylim(max(float(s.min()), -3.0 * top) * 1.05, 1.4 * top)
    ax.set_xlim(0.0, float(k[-1]))
    ax.set_xlabel(r"wavenumber $k$")
    ax.set_ylabel(r"growth rate $s$")
    ax.set_title(
        rf"$\bar\phi={params.phi_mean:g}$, $\chi={params.chi:g}$, $G={params.G:g}$, "
        rf"$K={params.K:g}$, $\ell={params.ell:g}$ (flux {params.flux}, {params.stress}"
        + (f", {params.rheology}" if params.rheology != "neo-hookean" else "") + ")",
        fontsize=8,
    )
    ax.legend(frameon=False, fontsize=8)
    fig.savefig(path)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase stability``; returns the exit code."""
    params = parameters_from_args(args)
    result = analyse(params)
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        print(_format(params, result))
    if args.plot:
        _plot(params, result, args.plot)
        if not args.json:
            print(f"dispersion curve written to {args.plot}")
    return 0
