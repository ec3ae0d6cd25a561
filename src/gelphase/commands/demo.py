"""``gelphase demo``: write the linear-stability figures 2, 3 and 5 for both flux forms."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run", "FIGURES"]

#: file stem -> name of the plotting function in :mod:`gelphase.figures.stability`
FIGURES: dict[str, str] = {
    "fig2_dispersion": "figure2_dispersion",
    "fig3_local_lsa": "figure3_local_lsa",
    "fig5_nonlocal_lsa": "figure5_nonlocal_lsa",
}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo",
        help="write the paper's linear-stability figures (2, 3, 5) for flux forms A and B",
        description=(
            "Write figures 2 (dispersion relation), 3 (local spinodals) and 5 (non-local "
            "phase planes) of the paper, computed from the model as simulated, for flux form A "
            "(as written in the paper) and B (as linearised in the paper), as PNG and PDF."
        ),
    )
    p.add_argument("-o", "--output", default="results/demo", metavar="DIR",
                   help="output directory (created if missing; default results/demo)")
    p.add_argument("--stress", choices=("paper", "variational"), default="paper",
                   help="non-local stress law (default: paper)")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``gelphase demo``; returns the exit code."""
    import matplotlib

    matplotlib.use("Agg")
    from ..figures import stability as figs

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    for flux in ("A", "B"):
        for stem, name in FIGURES.items():
            fig = getattr(figs, name)(flux=flux, stress=args.stress)
            for ext in ("png", "pdf"):
                path = out / f"{stem}_{flux}.{ext}"
                fig.savefig(path)
                print(f"wrote {path}")
    print(f"{2 * len(FIGURES)} figures (PNG and PDF) in {out}/ "
          f"({time.perf_counter() - start:.1f} s)")
    return 0
