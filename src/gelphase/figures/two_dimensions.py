"""Figure 11 (beyond the paper): what the 2D runs of a reproduction show.

:func:`figure11_twod` draws, from the collated 2D sweep ``fig11_twod`` and its run files:

* top row: the morphology map over ``phi_mean`` and ``G = K`` for each ``ell`` of the sweep, with
  the 2D spinodal (:func:`gelphase.figures.morphology.morphology_map`), and the 2D pattern length
  against ``G`` at the ``phi_mean`` closest to 0.4 with ``2 pi / k*`` and, if given, the 1D
  pattern length of figure 8 at chi = 3 (:func:`gelphase.figures.morphology.pattern_length_2d`);
* bottom row: the last snapshot of the first realisation of up to :data:`SNAPSHOTS` points, in
  the deformed (lab) frame (:func:`gelphase.figures.twod.snapshot`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from ..model.specs import ParameterError
from .morphology import morphology_map, pattern_length_2d
from .style import PAPER_STYLE
from .twod import snapshot

__all__ = ["figure11_twod", "SNAPSHOTS", "snapshot_points"]

#: largest number of snapshots in the bottom row
SNAPSHOTS = 6


def snapshot_points(runs: Sequence[tuple[dict[str, Any], xr.Dataset]], n: int = SNAPSHOTS
                    ) -> list[tuple[dict[str, Any], xr.Dataset]]:
    """Up to ``n`` runs for the snapshot row: those of the first ``ell`` (and the softest
    networks first), ordered by ``phi_mean``, spread evenly over the list if there are more."""
    if not runs:
        return []
    ells = sorted({float(c.get("ell", 0.0)) for c, _ in runs}, reverse=True)
    chosen = [(c, d) for c, d in runs if float(c.get("ell", 0.0)) == ells[0]]
    chosen.sort(key=lambda cd: (float(cd[0].get("phi_mean", 0.0)), float(cd[0].get("G", 0.0))))
    if len(chosen) > n:
        picks = np.unique(np.linspace(0, len(chosen) - 1, n).round().astype(int))
        chosen = [chosen[i] for i in picks]
    return chosen


def figure11_twod(collated: xr.Dataset, runs: Sequence[tuple[dict[str, Any], xr.Dataset]] = (),
                  one_d: xr.Dataset | None = None) -> Figure:
    """The 2D part of a reproduction: morphology maps, pattern length, snapshots.

    Parameters
    ----------
    collated : xarray.Dataset
        The collated sweep over 2D runs (dimensions ``ell``, ``phi_mean``, ``G``).
    runs : sequence of (coordinates, Dataset)
        Run files of the sweep (:func:`gelphase.reproduce.running.load_runs`) for the snapshots.
    one_d : xarray.Dataset, optional
        The collated 1D sweep of figure 8 (its chi = 3 lengths are drawn for comparison).
    """
    if int(collated.attrs.get("dims", 1)) != 2:
        raise ParameterError(
            f"collated has dims = {collated.attrs.get('dims', 1)!r}: figure11_twod needs a "
            "collated sweep over 2D runs (dims = 2)"
        )
    ells = [float(v) for v in np.atleast_1d(collated["ell"].values)] if "ell" in collated.dims else [None]
    shots = snapshot_points(runs)
    n_top = len(ells) + 1
    n_cols = max(n_top, len(shots), 1)
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(2.9 * n_cols, 5.6 if shots else 2.9), layout="constrained")
        grid = fig.add_gridspec(2 if shots else 1, n_cols)
        width = n_cols // n_top  # the top panels share the width of the snapshot row

        def top(i):
            return grid[0, i * width:(i + 1) * width]
        for i, ell in enumerate(ells):
            ax = fig.add_subplot(top(i))
            select = {} if ell is None else {"ell": ell}
            morphology_map(collated, ax=ax, legend=(i == 0), **select)
        ax = fig.add_subplot(top(len(ells)))
        phis = np.atleast_1d(collated["phi_mean"].values).astype(float) if "phi_mean" in collated.dims else None
        select = {}
        if phis is not None:
            select["phi_mean"] = float(phis[np.argmin(np.abs(phis - 0.4))])
        fig8 = None  # figure 8's runs are at phi_mean = 0.4
        if one_d is not None and select.get("phi_mean", 0.4) == 0.4 and "chi" in one_d.dims \
                and 3.0 in np.asarray(one_d["chi"], float):
            fig8 = one_d.sel(chi=3.0)
            if "flux" in fig8.dims:
                fig8 = fig8.sel(flux="A")
        pattern_length_2d(collated, fig8, ax=ax, **select)
        for j, (coords, ds) in enumerate(shots):
            ax = fig.add_subplot(grid[1, j])
            snapshot(ds, time=-1, ax=ax, colorbar=(j == len(shots) - 1), vmin=0.0, vmax=1.0)
            label = ", ".join(f"{name} = {float(coords[name]):g}" for name in ("phi_mean", "G", "ell")
                              if name in coords)
            ax.set_title(f"{label}\n$t = {float(ds['time'][-1]):g}$", fontsize="small")
    return fig
