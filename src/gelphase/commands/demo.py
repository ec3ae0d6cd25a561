"""``gelphase demo``: an alias of ``gelphase reproduce --scale demo``."""

from __future__ import annotations

import argparse
from typing import Any

from .reproduce import add_arguments
from .reproduce import run as _run_reproduce

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo",
        help="alias of 'gelphase reproduce --scale demo': every figure and the report, small",
        description=(
            "Every figure of the paper (2-8), the pattern-selection figure 9 and the report at "
            "a small size (a few minutes): the same as 'gelphase reproduce --scale demo'."
        ),
    )
    return add_arguments(p, default_scale="demo", default_output="results/demo")


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase demo``; returns the exit code."""
    return _run_reproduce(args)
