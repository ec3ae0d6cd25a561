"""The ``gelphase`` command line: a thin dispatcher over :mod:`gelphase.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from . import __version__
from .commands import CommandError
from .parameters import ParameterError

#: errors that report bad input, not a bug: printed as one line, exit status 2
USER_ERRORS: tuple[type[Exception], ...] = (ParameterError, CommandError)

#: file-system errors about a named file (a path given on the command line, or derived from one)
FILE_ERRORS: tuple[type[OSError], ...] = (
    FileNotFoundError, FileExistsError, IsADirectoryError, NotADirectoryError, PermissionError,
)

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


def _one_line(message: object) -> str:
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def report_error(command: str, message: object) -> None:
    """Print ``gelphase <command>: error: <message>`` as one line on stderr."""
    print(f"gelphase {command}: error: {_one_line(message)}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gelphase`` console script; returns the exit code.

    Bad input (:data:`USER_ERRORS`, and :data:`FILE_ERRORS` that name their file) is reported as
    one line on stderr with exit status 2; any other exception propagates with its traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args._run(args)
    except USER_ERRORS as exc:
        report_error(args.command, exc)
        return 2
    except FILE_ERRORS as exc:
        if exc.filename is None:
            raise
        reason = (exc.strerror or type(exc).__name__).lower()
        report_error(args.command, f"{exc.filename}: {reason}")
        return 2
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
