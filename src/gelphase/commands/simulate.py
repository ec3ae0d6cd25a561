"""``gelphase simulate``: run one simulation from a TOML run file and/or flags."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..integrators import registered_integrators
from ..parameters import parameter_specs
from ._options import add_parameter_arguments

__all__ = ["add_parser", "run"]

# flag -> (table, key); every model parameter overrides its key of [parameters]
_OVERRIDES = {
    **{name: ("parameters", name) for name in parameter_specs()},
    "L": ("grid", "L"),
    "dx": ("grid", "dx"),
    "base": ("grid", "base"),
    "t_end": ("time", "t_end"),
    "per_decade": ("time", "per_decade"),
    "seed": ("initial", "seed"),
    "noise": ("initial", "noise"),
    "solver": ("solver", "name"),
    "rtol": ("solver", "rtol"),
    "atol": ("solver", "atol"),
    "checkpoint_interval": ("solver", "checkpoint_interval"),
}


def _length_or_pair(text: str) -> float | list[float]:
    """``--L 50`` (1D) or ``--L 8,8`` (2D: the reference cell L1, L2); likewise ``--dx``."""
    parts = text.split(",")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number or a pair of numbers (e.g. 50 or 8,8)"
        ) from None
    if len(values) == 1:
        return values[0]
    if len(values) != 2:
        raise argparse.ArgumentTypeError(f"{text!r}: give one number or two (e.g. 8,8)")
    return values


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "simulate",
        help="run one simulation",
        description=(
            "Simulate the model from a noisy homogeneous state. Settings come from a TOML run "
            "file (tables [parameters], [grid], [time], [initial], [solver]); flags override "
            "it. [grid] L = [L1, L2] makes it a 2D run (docs/twod.md). Output is a netCDF "
            "file; an interrupted run continues with --resume."
        ),
    )
    p.add_argument("config", nargs="?", help="TOML run file (optional if flags give everything)")
    p.add_argument("-o", "--output", required=True, help="netCDF output file")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run writing to -o")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    g = p.add_argument_group("overrides")
    add_parameter_arguments(g, defaults=False)
    g.add_argument("--L", dest="L", type=_length_or_pair,
                   help="domain length; L1,L2 for a 2D run (the reference cell)")
    g.add_argument("--dx", type=_length_or_pair, help="grid spacing (2D: one or dx1,dx2)")
    g.add_argument("--base", choices=("isotropic", "confined"),
                   help="base state of a 2D run ([grid] base; default isotropic)")
    g.add_argument("--t-end", dest="t_end", type=float)
    g.add_argument("--per-decade", dest="per_decade", type=int)
    g.add_argument("--seed", type=int)
    g.add_argument("--noise", type=float)
    g.add_argument("--solver", choices=registered_integrators())
    g.add_argument("--rtol", type=float)
    g.add_argument("--atol", type=float)
    g.add_argument("--checkpoint-interval", dest="checkpoint_interval", type=float)
    g.add_argument("--fast-forward", dest="fast_forward", action=argparse.BooleanOptionalAction,
                   default=None,
                   help="fill the output after a certified arrest with its steady state "
                        "([solver] fast_forward; a table of options in the run file is kept)")
    return p


def run(args: argparse.Namespace) -> int:
    from ..config import load_run_config, parse_run_config
    from ..simulation import Simulation, SimulationError

    progress = False if args.quiet else None
    if args.resume:
        try:
            ds = Simulation.resume(args.output, progress=progress)
        except FileNotFoundError as exc:
            print(f"gelphase simulate: error: {exc}", file=sys.stderr)
            return 2
    else:
        overrides: dict[str, dict[str, Any]] = {}
        for flag, (table, key) in _OVERRIDES.items():
            value = getattr(args, flag)
            if value is not None:
                overrides.setdefault(table, {})[key] = value
        if args.config is None:
            cfg = parse_run_config({}, overrides, source="command line")
        else:
            cfg = load_run_config(args.config, overrides)
        if args.fast_forward and cfg.dims == 2:
            from ..parameters import ParameterError

            raise ParameterError("--fast-forward is not available for 2D runs (L = [L1, L2])")
        if args.fast_forward is not None:  # on: the run file's options, if it has any
            current = cfg.solver.fast_forward
            value = (current if isinstance(current, dict) else True) if args.fast_forward else False
            cfg = cfg.model_copy(update={"solver": cfg.solver.model_copy(update={"fast_forward": value})})
        sim = cfg.make_simulation(output=args.output, progress=progress)
        try:
            ds = sim.run()
        except SimulationError as exc:
            print(f"gelphase simulate: {exc}", file=sys.stderr)
            return 1
    if not args.quiet:
        from .show import summary

        print(summary(ds, args.output))
    return 0
