"""``gelphase reproduce``: the paper's figures 2-8, the pattern-selection figure 9 and a report."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "add_arguments", "run", "parse_figures"]


def parse_figures(text: str) -> list[int]:
    """``"2,3,8"`` or ``"all"`` -> figure numbers."""
    from ..parameters import ParameterError
    from ..reproduce import ALL_FIGURES

    if text.strip().lower() == "all":
        return list(ALL_FIGURES)
    try:
        figures = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ParameterError(f"--figures {text!r}: give comma-separated figure numbers, e.g. 4,8") from None
    bad = [f for f in figures if f not in ALL_FIGURES]
    if bad or not figures:
        raise ParameterError(f"--figures {text!r}: choose among {', '.join(map(str, ALL_FIGURES))}")
    return figures


def add_arguments(p: argparse.ArgumentParser, default_scale: str = "demo",
                  default_output: str = "results/reproduce") -> argparse.ArgumentParser:
    """The options shared by ``reproduce`` and ``demo``."""
    p.add_argument("--scale", choices=("demo", "medium", "paper", "paper-slice"),
                   default=default_scale,
                   help=f"size of the computation (default {default_scale}): demo (< 5 min), "
                        "medium (< 1 h on 2 cores), paper (the paper's sizes; for a cluster), "
                        "paper-slice (figure 8 at chi = 3 at the paper's sizes, 3 realisations; "
                        "~1-1.5 h on 2 cores)")
    p.add_argument("--figures", default="all", metavar="LIST",
                   help="comma-separated figure numbers among 2-11 (default all those the scale "
                        "draws; 9 is pattern selection, 10 strain stiffening)")
    p.add_argument("--flux", choices=("A", "B", "both"), default="A",
                   help="flux form(s) simulated (default A, the flux the paper writes; figure 4A "
                        "always shows the stiff network under both)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local Dask worker processes (default: one per core)")
    where.add_argument("--scheduler", default=None, metavar="ADDR",
                       help="address of a running Dask scheduler (tcp://HOST:PORT); its workers "
                            "must see the output directory at the same path")
    where.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    p.add_argument("--estimate", action="store_true",
                   help="only print the expected cost (runs to do, core time, disk) and stop")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("-o", "--output", default=default_output, metavar="DIR",
                   help=f"output directory (default {default_output})")
    return p


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``reproduce`` sub-command."""
    p = subparsers.add_parser(
        "reproduce",
        help="run what the paper's figures need (cached) and write figures 2-9 and a report",
        description=(
            "Run, through the sweep machinery (finished runs are never recomputed), the "
            "simulations behind figures 4, 6, 7 and 8 of Paulin, Qiang & Zwicker (2025), compute "
            "figures 2, 3, 5 (linear stability) and a pattern-selection figure 9, and write them "
            "as PNG and PDF together with report.md and report.html, which check the paper's "
            "claims."
        ),
    )
    return add_arguments(p)


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase reproduce``; returns the exit code."""
    from ..reproduce import reproduce

    flux = ("A", "B") if args.flux == "both" else (args.flux,)
    figures = None if args.figures.strip().lower() == "all" else parse_figures(args.figures)
    result = reproduce(
        args.output, args.scale, figures=figures, flux=flux,
        workers=args.workers, scheduler=args.scheduler, serial=args.serial,
        progress=False if args.quiet else None, estimate_only=args.estimate,
    )
    if result["report"] is not None:
        md, htm = result["report"]
        print(f"done in {result['seconds']:.0f} s: figures in {args.output}/, "
              f"report {md} ({htm})")
    return 0
