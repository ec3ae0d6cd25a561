"""``gelphase collate``: one dataset of all runs of a sweep, with ensemble statistics."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "collate",
        help="collate the runs of a sweep into one dataset",
        description=(
            "Gather the analysis time series of every run of a sweep directory into one dataset "
            "with dimensions (axes..., realisation, time), add the mean, standard deviation and "
            "count over realisations, and save it (default DIR/collated.nc). The runs of a sweep "
            "over 2D runs are analysed first (gelphase.twod.analysis: domain count, mean radius, "
            "characteristic length, morphology), with the most frequent morphology per point."
        ),
    )
    p.add_argument("directory", metavar="DIR", help="sweep directory written by gelphase sweep")
    p.add_argument("-o", "--output", help="output file (default DIR/collated.nc or DIR/collated.zarr)")
    p.add_argument("--fields", action="store_true",
                   help="also gather the final phi and sigma of every run (2D runs: phi; large at "
                        "paper scale)")
    p.add_argument("--format", choices=("netcdf", "zarr"), default="netcdf")
    return p


def run(args: argparse.Namespace) -> int:
    from ..ensembles import collate
    from ._inputs import sweep_directory

    ds = collate(sweep_directory(args.directory), args.output, fields=args.fields,
                 format=args.format)
    default = "collated.zarr" if args.format == "zarr" else "collated.nc"
    out = args.output or str(Path(args.directory) / default)
    dims = ", ".join(f"{k}={v}" for k, v in ds.sizes.items())
    a = ds.attrs
    print(f"collated {a['runs_complete']} complete, {a['runs_failed']} failed and "
          f"{a['runs_missing']} missing runs into {out} ({dims})")
    return 0
