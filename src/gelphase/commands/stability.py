"""``gelphase stability``: linear stability of one homogeneous state (paper, section 3)."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from ..parameters import Parameters
from ..stability import summary as analyse
from . import CommandError
from ._options import add_parameter_arguments, parameter_overrides, parameters_from_args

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
            "The growth rate is that of the model as simulated (flux form A by default). "
            "With --dims 2 --base isotropic|confined [--direction 1|2]: the same for the "
            "homogeneous states of the 2D model (docs/model2d.md), wavenumbers along the "
            "reference axis in the reference frame (the text output adds the lab frame)."
        ),
    )
    add_parameter_arguments(p)
    p.set_defaults(stress=None)  # 1D: Parameters' default ("paper"); 2D: "variational"
    p.add_argument("--dims", default="1", metavar="{1,2}",
                   help="1 (default): the 1D model; 2: the homogeneous states of the 2D model "
                        "(docs/model2d.md; flux A, stress variational, the default there)")
    p.add_argument("--base", default=None, metavar="{isotropic,confined}",
                   help="with --dims 2: the base state, isotropic (Fbar = sqrt(J) I) or "
                        "confined (Fbar = diag(J, 1), the 1D setting)")
    p.add_argument("--direction", default=None, metavar="{1,2}",
                   help="with --dims 2: the reference axis X1 (default) or X2 of the wavevector; "
                        "wavenumbers are reported in the reference frame (and the lab frame)")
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


def _plot(params: Parameters, result: dict[str, Any], path: str, twod: dict | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .. import stability as st

    scale = max(result["band"][1] if result["band"] else 0.0, result["k_star"] or 0.0)
    if scale <= 0:
        if twod is None:
            coef = st.dispersion_coefficients(params)
            scale = math.sqrt(max(float(coef.Df), 0.0) + 1.0)
        else:
            scale = twod["stretch"] * math.sqrt(max(2.0 * params.chi - 4.0, 0.0) + 1.0)
    k = np.linspace(0.0, 1.3 * scale, 801)
    if twod is None:
        s = st.growth_rate(k, params)
    else:
        from ..twod import stability as st2

        s = st2.growth_rate(k, twod["values"], base=twod["base"], direction=twod["direction"])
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
    if twod is None:
        ax.set_xlabel(r"wavenumber $k$")
        detail = f"flux {params.flux}, {params.stress}"
        rheology = params.rheology
    else:
        ax.set_xlabel(rf"reference wavenumber $K$ along $X_{twod['direction']}$")
        detail = f"2D, {twod['base']}"
        rheology = twod["values"].get("rheology", "neo-hookean")
    ax.set_ylabel(r"growth rate $s$")
    ax.set_title(
        rf"$\bar\phi={params.phi_mean:g}$, $\chi={params.chi:g}$, $G={params.G:g}$, "
        rf"$K={params.K:g}$, $\ell={params.ell:g}$ ({detail}"
        + (f", {rheology}" if rheology != "neo-hookean" else "") + ")",
        fontsize=8,
    )
    ax.legend(frameon=False, fontsize=8)
    fig.savefig(path)
    plt.close(fig)


def _two_dimensional(args: argparse.Namespace) -> dict | None:
    """The 2D options, checked: None for ``--dims 1``; CommandError for a bad combination."""
    if args.dims not in ("1", "2"):
        raise CommandError(f"--dims {args.dims} is not supported: choose 1 or 2")
    if args.dims == "1":
        for option, value in (("--base", args.base), ("--direction", args.direction)):
            if value is not None:
                raise CommandError(f"{option} applies to --dims 2 only (the 1D model is the "
                                   "laterally confined state)")
        return None
    if args.base is None:
        raise CommandError("--dims 2 needs --base isotropic or --base confined")
    if args.base not in ("isotropic", "confined"):
        raise CommandError(f"--base {args.base} is not a base state: choose isotropic or "
                           "confined")
    direction = "1" if args.direction is None else args.direction
    if direction not in ("1", "2"):
        raise CommandError(f"--direction {direction} is not a reference axis: choose 1 (X1) "
                           "or 2 (X2)")
    values = parameter_overrides(args)
    values.setdefault("stress", "variational")
    return {"base": args.base, "direction": int(direction), "values": values}


def _format_2d(twod: dict, result: dict[str, Any], lab: dict[str, Any], stretch: float) -> str:
    from ..stability import CASE_DESCRIPTIONS

    values = twod["values"]
    names = [n for n in ("phi_mean", "chi", "G", "K", "ell", "phi0", "flux", "stress",
                         "rheology") if n in values]
    names += [n for n in values if n not in names]
    shown = ", ".join(f"{n}={values[n]!r}" if isinstance(values[n], str) else f"{n}={values[n]:g}"
                      for n in names)
    box = "sqrt(J) I" if twod["base"] == "isotropic" else "diag(J, 1)"
    band = result["band"]
    band_text = "none (stable)" if band is None else (
        f"[{band[0]:.6g}, {band[1]:.6g}] (reference; lab [{lab['band'][0]:.6g}, "
        f"{lab['band'][1]:.6g}])")
    lines = [
        f"Parameters({shown})",
        f"two dimensions: base {twod['base']} (Fbar = {box}), wavevector along X"
        f"{twod['direction']}; wavenumbers in the reference frame, lab k = K / {stretch:.6g}",
        f"instability case            : {result['case']} ({CASE_DESCRIPTIONS[result['case']]})",
        f"most unstable wavenumber k* : {result['k_star']:.6g} (reference; lab "
        f"{lab['k_star']:.6g})",
        f"growth rate s(k*)           : {result['s_max']:.6g}",
        f"unstable band [k1, k2]      : {band_text}",
        f"chi on macroscopic spinodal : {result['chi_spinodal_macro']:.6g}",
        f"chi on patterned spinodal   : {result['chi_spinodal_patterned']:.6g}",
    ]
    return "\n".join(lines)


def _run_2d(args: argparse.Namespace, twod: dict) -> int:
    from ..twod import stability as st2

    where = {"base": twod["base"], "direction": twod["direction"]}
    result = st2.summary(twod["values"], **where)
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        lab = st2.summary(twod["values"], frame="lab", **where)
        stretch = float(st2.stretch(twod["values"], **where))
        print(_format_2d(twod, result, lab, stretch))
    if args.plot:
        v = twod["values"]
        shown = Parameters(phi_mean=v["phi_mean"], chi=v["chi"], G=v.get("G", 0.0),
                           K=v.get("K", 0.0), ell=v.get("ell", 0.0))  # the title's numbers
        twod = dict(twod, stretch=float(st2.stretch(v, **where)))
        _plot(shown, result, args.plot, twod)
        if not args.json:
            print(f"dispersion curve written to {args.plot}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase stability``; returns the exit code."""
    twod = _two_dimensional(args)
    if twod is not None:
        return _run_2d(args, twod)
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
