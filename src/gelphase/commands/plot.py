"""``gelphase plot``: kymograph and final profile of a 1D run; snapshots and movies of a 2D run."""

from __future__ import annotations

import argparse
import errno
from pathlib import Path
from typing import Any

import numpy as np

from ..parameters import ParameterError
from . import CommandError

__all__ = ["add_parser", "run", "is_two_dimensional"]

#: the variables each kind of run file needs
_REQUIRED_1D = ("time", "x", "phi", "sigma")
_REQUIRED_2D = ("time", "X", "Y", "phi", "x", "y")

#: ``--movie`` without a path: ``<prefix>_movie`` (suffix chosen by :func:`gelphase.figures.twod.movie`)
_AUTO = "<prefix>_movie"

#: defaults of the options of 2D runs (None in the parser: an option given to a 1D run is an error)
_DEFAULTS_2D = {"panels": 5, "grid_lines": 0, "fps": 8.0}
_ONLY_2D = (("time", "--time"), ("panels", "--panels"), ("grid_lines", "--grid-lines"),
            ("movie", "--movie"), ("fps", "--fps"))


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "plot", help="kymograph and final profile of a run (2D: snapshots, movie)",
        description="1D run: write <prefix>_kymograph.png and <prefix>_profile.png. "
                    "2D run (dimensions X, Y): write <prefix>_snapshots.png, phi in the deformed "
                    "frame at log-spaced output times (--time T: <prefix>_snapshot.png at the "
                    "output time nearest to T instead), and with --movie an animation.")
    p.add_argument("file", help="netCDF file written by gelphase simulate")
    p.add_argument("-o", "--prefix", default=None, help="output prefix (default: the file name without .nc)")
    p.add_argument("--window", nargs=2, type=float, metavar=("X0", "X1"),
                   help="1D: window of the domain to show")
    p.add_argument("--format", default="png", help="image format (png, pdf, svg)")
    p.add_argument("--time", type=float, default=None, metavar="T",
                   help="2D: one snapshot at the output time nearest to T (within the run)")
    p.add_argument("--panels", type=int, default=None, metavar="N",
                   help=f"2D: number of log-spaced snapshots (default {_DEFAULTS_2D['panels']})")
    p.add_argument("--grid-lines", type=int, default=None, metavar="N",
                   help="2D: draw every N-th reference grid line, deformed (default 0: none)")
    p.add_argument("--movie", nargs="?", const=_AUTO, default=None, metavar="PATH",
                   help="2D: also write a movie, PATH.gif (Pillow) or PATH.mp4 (needs ffmpeg); "
                        "without a suffix or without PATH (<prefix>_movie) .mp4 if ffmpeg is "
                        "available, else .gif")
    p.add_argument("--fps", type=float, default=None,
                   help=f"2D: frames per second of the movie (default {_DEFAULTS_2D['fps']:g})")
    return p


def is_two_dimensional(ds: Any) -> bool:
    """Whether ``ds`` is a 2D run (it has the dimensions ``X`` and ``Y``)."""
    return "X" in ds.dims and "Y" in ds.dims


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ._inputs import open_run_file, require_variables

    ds = open_run_file(args.file, ("time",))
    prefix = Path(args.prefix) if args.prefix else Path(args.file).with_suffix("")
    if is_two_dimensional(ds):
        require_variables(ds, args.file, _REQUIRED_2D)
        written = _plot_2d(ds, args, prefix)
    else:
        require_variables(ds, args.file, _REQUIRED_1D)
        written = _plot_1d(ds, args, prefix)
    print("\n".join(written))
    return 0


def _plot_1d(ds: Any, args: argparse.Namespace, prefix: Path) -> list[str]:
    from ..figures.kymograph import kymograph_figure, profile_figure

    given = [flag for name, flag in _ONLY_2D if getattr(args, name) is not None]
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise CommandError(f"{args.file}: a 1D run; {', '.join(given)} {verb} to 2D runs only")
    window = tuple(args.window) if args.window else None
    written = []
    for name, fig in (("kymograph", kymograph_figure(ds, window=window)),
                      ("profile", profile_figure(ds, time=-1, window=window))):
        path = prefix.parent / f"{prefix.name}_{name}.{args.format}"
        fig.savefig(path, dpi=150)
        written.append(str(path))
    return written


def _plot_2d(ds: Any, args: argparse.Namespace, prefix: Path) -> list[str]:
    from ..figures.twod import movie, movie_writer, snapshot, snapshot_strip

    if args.window is not None:
        raise CommandError(f"{args.file}: a 2D run; --window applies to 1D runs only "
                           "(a 2D run is drawn whole)")
    if args.time is not None and args.panels is not None:
        raise CommandError("--time and --panels exclude each other: one snapshot at T, or a "
                           "strip of N snapshots")
    options = {name: default if getattr(args, name) is None else getattr(args, name)
               for name, default in _DEFAULTS_2D.items()}
    if args.fps is not None and args.movie is None:
        raise CommandError("--fps applies to the movie only: give --movie as well")
    for flag, value, minimum in (("--panels", options["panels"], 1),
                                 ("--grid-lines", options["grid_lines"], 0)):
        if value < minimum:
            raise CommandError(f"{flag} {value} is out of range: N >= {minimum}")
    if not options["fps"] > 0:
        raise CommandError(f"--fps {options['fps']:g} is out of range: frames per second > 0")
    if args.time is not None:
        times = np.asarray(ds["time"].values, dtype=float)
        if not times[0] <= args.time <= times[-1]:
            raise CommandError(f"--time {args.time:g} is outside the run: its output times go from "
                               f"{times[0]:g} to {times[-1]:g}")
    target = None
    if args.movie is not None:  # checked before anything is drawn
        given = prefix.parent / f"{prefix.name}_movie" if args.movie == _AUTO else Path(args.movie)
        try:
            target = movie_writer(given)[0]
        except ParameterError as exc:  # name the flag, not the function's parameter
            raise CommandError(str(exc).replace(f"path = {str(given)!r}", f"--movie {given}", 1)) from None
        if not target.parent.is_dir():
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(target))
    if args.time is not None:
        fig = snapshot(ds, time=float(args.time), grid_lines=options["grid_lines"]).figure
        name = "snapshot"
    else:
        fig = snapshot_strip(ds, n=options["panels"], grid_lines=options["grid_lines"])
        name = "snapshots"
    path = prefix.parent / f"{prefix.name}_{name}.{args.format}"
    fig.savefig(path, dpi=150)
    written = [str(path)]
    if target is not None:
        written.append(str(movie(ds, target, fps=options["fps"], grid_lines=options["grid_lines"])))
    return written
