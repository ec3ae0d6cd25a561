"""``gelphase demo``: the stability figures 2, 3 and 5 for both flux forms, and a small run."""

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
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


#: the small default run of the demo: reference problem B1 on a shorter domain
DEMO_RUN = dict(L=400.0, dx=0.5, t_end=1e5, seed=1)


def demo_simulation(out: Path, progress: bool | None = None) -> list[Path]:
    """Simulate B1's parameters on L = 400 to t = 1e5; write the run, kymograph and profile."""
    from ..figures.kymograph import kymograph_figure, profile_figure
    from ..parameters import Parameters
    from ..simulation import simulate
    from .show import summary

    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    path = out / "run_B1_L400.nc"
    ds = simulate(params, output=path, progress=progress, **DEMO_RUN)
    print(summary(ds, str(path)))
    written = [path]
    for name, fig in (("kymograph", kymograph_figure(ds, window=(0.0, 200.0))),
                      ("profile", profile_figure(ds, time=-1, window=(0.0, 200.0)))):
        for ext in ("png", "pdf"):
            fpath = out / f"run_B1_L400_{name}.{ext}"
            fig.savefig(fpath, dpi=150)
            written.append(fpath)
    return written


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
    for path in demo_simulation(out, progress=False if args.quiet else None):
        print(f"wrote {path}")
    print(f"{2 * len(FIGURES)} stability figures, a simulation and its kymograph in {out}/ "
          f"({time.perf_counter() - start:.1f} s)")
    return 0
