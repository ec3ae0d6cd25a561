"""``gelphase sweep``: run an ensemble / parameter sweep on Dask (or serially)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "sweep",
        help="run an ensemble / parameter sweep",
        description=(
            "Run every run of a TOML sweep file (tables [sweep], [parameters], [axes], [grid], "
            "[time], [initial], [solver]) that is not done yet, one netCDF file per run under "
            "DIR/runs/. By default on a local Dask cluster with one single-threaded worker "
            "process per core (listening on 127.0.0.1 only). Rerunning the same command after a "
            "crash or kill finishes the sweep without recomputing finished runs."
        ),
    )
    p.add_argument("config", help="TOML sweep file")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="sweep directory")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="number of local worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDR",
                       help="address of a running Dask scheduler, e.g. tcp://HOST:8786 "
                            "(its workers must see DIR at the same path)")
    where.add_argument("--serial", action="store_true",
                       help="run in this process, one run after another, without Dask")
    p.add_argument("--retries", type=int, default=2,
                   help="retries of a run that raised an error other than a simulation failure "
                        "(default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return p


def run(args: argparse.Namespace) -> int:
    from ..ensembles import load_sweep, run_sweep

    spec = load_sweep(args.config)
    try:
        status = run_sweep(
            spec, args.output, workers=args.workers, scheduler=args.scheduler, serial=args.serial,
            retries=args.retries, progress=False if args.quiet else None,
        )
    except KeyboardInterrupt:
        print("gelphase sweep: interrupted; run the same command again to continue", file=sys.stderr)
        return 130
    if not args.quiet:
        print(status.summary())
        if status.finished:
            print(f"collate the results with: gelphase collate {args.output}")
    return 0 if status.finished else 1
