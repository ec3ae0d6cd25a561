"""Command-line options shared by several sub-commands."""

from __future__ import annotations

import argparse

from ..parameters import FLUX_FORMS, STRESS_LAWS, Parameters

__all__ = ["add_parameter_arguments", "parameters_from_args"]


def add_parameter_arguments(p: argparse.ArgumentParser) -> None:
    """The model parameters as options (``--phi-mean``, ``--chi`` required; the rest default)."""
    p.add_argument("--phi-mean", dest="phi_mean", type=float, required=True,
                   help="mean network fraction phi_mean, 0 < phi_mean < 1")
    p.add_argument("--chi", type=float, required=True, help="Flory interaction parameter chi")
    p.add_argument("--G", dest="G", type=float, default=0.0, help="shear modulus G (default 0)")
    p.add_argument("--K", dest="K", type=float, default=0.0, help="bulk modulus K (default 0)")
    p.add_argument("--ell", type=float, default=0.0, help="non-locality length ell (default 0)")
    p.add_argument("--phi0", type=float, default=1.0,
                   help="relaxed network fraction phi0 (default 1)")
    p.add_argument("--flux", choices=FLUX_FORMS, default="A",
                   help="flux form: A as written in the paper (default), B as linearised there")
    p.add_argument("--stress", choices=STRESS_LAWS, default="paper",
                   help="non-local stress law (default: paper)")


def parameters_from_args(args: argparse.Namespace) -> Parameters:
    """:class:`~gelphase.Parameters` from the options of :func:`add_parameter_arguments`."""
    return Parameters(phi_mean=args.phi_mean, chi=args.chi, G=args.G, K=args.K, ell=args.ell,
                      phi0=args.phi0, flux=args.flux, stress=args.stress)
