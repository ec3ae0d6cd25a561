"""``gelphase status``: the state of every run of a sweep directory."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "status",
        help="show the progress of a sweep",
        description=(
            "Count the complete, failed, interrupted and pending runs of a sweep directory "
            "(from the run files themselves) and list the failed runs with their messages."
        ),
    )
    p.add_argument("directory", metavar="DIR", help="sweep directory written by gelphase sweep")
    p.add_argument("--runs", action="store_true", help="also list the state of every run")
    return p


def run(args: argparse.Namespace) -> int:
    from ..ensembles import sweep_status
    from ._inputs import sweep_directory

    print(sweep_status(sweep_directory(args.directory)).summary(runs=args.runs))
    return 0
