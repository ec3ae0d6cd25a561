"""``gelphase plot``: kymograph and final profile of a run."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("plot", help="kymograph and final profile of a run",
                              description="Write <prefix>_kymograph.png and <prefix>_profile.png.")
    p.add_argument("file", help="netCDF file written by gelphase simulate")
    p.add_argument("-o", "--prefix", default=None, help="output prefix (default: the file name without .nc)")
    p.add_argument("--window", nargs=2, type=float, metavar=("X0", "X1"), help="window of the domain to show")
    p.add_argument("--format", default="png", help="image format (png, pdf, svg)")
    return p


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ..figures.kymograph import kymograph_figure, profile_figure
    from ._inputs import open_run_file

    ds = open_run_file(args.file, ("time", "x", "phi", "sigma"))
    prefix = Path(args.prefix) if args.prefix else Path(args.file).with_suffix("")
    window = tuple(args.window) if args.window else None
    written = []
    for name, fig in (("kymograph", kymograph_figure(ds, window=window)),
                      ("profile", profile_figure(ds, time=-1, window=window))):
        path = prefix.parent / f"{prefix.name}_{name}.{args.format}"
        fig.savefig(path, dpi=150)
        written.append(str(path))
    print("\n".join(written))
    return 0
