"""The ``gelphase`` command line: a thin dispatcher over :mod:`gelphase.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from . import __version__
from .parameters import ParameterError

# sub-command name -> module in gelphase.commands implementing add_parser(subparsers), run(args)
COMMANDS: dict[str, str] = {}


def _register() -> None:
    import pkgutil

    from . import commands

    for info in pkgutil.iter_modules(commands.__path__):
        if not info.name.startswith("_"):
            COMMANDS[info.name.replace("_", "-")] = info.name


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="gelphase",
        description="Phase separation in non-local elastic networks (Paulin, Qiang & Zwicker 2025).",
    )
    parser.add_argument("--version", action="version", version=f"gelphase {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    if not COMMANDS:
        _register()
    for name in sorted(COMMANDS):
        module = importlib.import_module(f".commands.{COMMANDS[name]}", __package__)
        p = module.add_parser(sub)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gelphase`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args._run(args)
    except ParameterError as exc:
        print(f"gelphase {args.command}: error: {exc}", file=sys.stderr)
        return 2
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
