"""Space-time pictures of a run: kymographs of phi and sigma, and profiles at one time.

``kymograph`` draws a field ``f(time, x)`` as an image with ``x`` horizontal and time vertical
(logarithmic by default, as in the paper's figures 4A and 7); ``kymograph_figure`` stacks the
network fraction above the elastic stress (figure 7); ``profile_figure`` shows both fields along
``x`` at one output time, phi in blue on the left axis and sigma in orange on the right (figure 6).

Each grid value is drawn as a cell: in ``x`` from ``x_i - dx/2`` to ``x_i + dx/2``; in time from
the midpoint with the previous output time to the midpoint with the next one (geometric
midpoints on a logarithmic axis, arithmetic on a linear one). A logarithmic axis cannot show
``t = 0``, so on it output times ``t <= 0`` are left out.

The functions build :class:`matplotlib.figure.Figure` objects directly, without pyplot, so they
work under any backend (including Agg) and leave no global state behind.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

__all__ = ["kymograph", "kymograph_figure", "profile_figure", "FIELD_SYMBOLS"]

#: Axis and colour-bar labels of the fields a run stores.
FIELD_SYMBOLS: dict[str, str] = {
    "phi": r"$\phi$",
    "sigma": r"$\sigma$",
}

_DEFAULT_CMAPS: dict[str, str] = {"phi": "viridis", "sigma": "magma"}


def _symbol(ds: xr.Dataset, field: str) -> str:
    if field in FIELD_SYMBOLS:
        return FIELD_SYMBOLS[field]
    return str(ds[field].attrs.get("long_name", field))


def _grid_spacing(ds: xr.Dataset) -> float:
    if "dx" in ds.attrs:
        return float(ds.attrs["dx"])
    x = np.asarray(ds["x"], dtype=float)
    return float(x[1] - x[0]) if x.size > 1 else 1.0


def _window_mask(x: NDArray[np.float64], window: tuple[float, float] | None) -> NDArray[np.bool_]:
    """Grid points with ``x0 <= x <= x1`` (all points without a window)."""
    if window is None:
        return np.ones(x.shape, dtype=bool)
    x0, x1 = (float(v) for v in window)
    if not x0 < x1:
        raise ValueError(f"window = {window!r}: need x0 < x1")
    mask = (x >= x0) & (x <= x1)
    if not mask.any():
        raise ValueError(f"window = {window!r} contains no grid point (x from {x[0]} to {x[-1]})")
    return mask


def _cell_edges(centres: NDArray[np.float64], log: bool, spacing: float | None = None) -> NDArray[np.float64]:
    """Edges of the cells around ``centres`` (midpoints, extrapolated at both ends)."""
    c = np.asarray(centres, dtype=float)
    if log:
        return np.exp(_cell_edges(np.log(c), log=False, spacing=spacing))
    if c.size == 1:
        half = 0.5 * (spacing if spacing is not None else 1.0)
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _math_number(value: float) -> str:
    """``1e+08`` as ``10^{8}``, ``2.5e+04`` as ``2.5 \\times 10^{4}`` (mathtext), ``12.5`` as is."""
    text = f"{value:.3g}"
    if "e" not in text:
        return text
    mantissa, exponent = text.split("e")
    power = f"10^{{{int(exponent)}}}"
    return power if mantissa == "1" else f"{mantissa} \\times {power}"


def _new_axes() -> tuple[Figure, Axes]:
    fig = Figure(layout="constrained")
    return fig, fig.add_subplot()


def kymograph(
    ds: xr.Dataset,
    field: str = "phi",
    window: tuple[float, float] | None = None,
    ax: Axes | None = None,
    log_time: bool = True,
    *,
    cmap: str | None = None,
    colorbar: bool = True,
    **pcolormesh_kwargs: Any,
) -> Axes:
    """Draw ``field(time, x)`` as an x-t image.

    Parameters
    ----------
    ds : xarray.Dataset
        A run with ``field`` on dimensions ``(time, x)``.
    field : str
        Data variable to draw (``"phi"``, ``"sigma"``, ...).
    window : (x0, x1), optional
        Show only grid points with ``x0 <= x <= x1`` (a non-wrapping part of the domain).
    ax : matplotlib Axes, optional
        Where to draw; a new figure is created when omitted.
    log_time : bool
        Logarithmic time axis (default). Output times ``t <= 0`` are then omitted.
    cmap : str, optional
        Colour map; default ``viridis`` for phi, ``magma`` for sigma.
    colorbar : bool
        Add a colour bar labelled with the field's symbol (default True).
    **pcolormesh_kwargs
        Passed to :meth:`matplotlib.axes.Axes.pcolormesh` (e.g. ``vmin``, ``vmax``).

    Returns
    -------
    matplotlib.axes.Axes
        The axes; the image is its first :class:`~matplotlib.collections.QuadMesh`
        (``ax.collections[0]``) and the colour bar is ``ax.collections[0].colorbar``.
    """
    data = ds[field].transpose("time", "x")
    x = np.asarray(ds["x"], dtype=float)
    t = np.asarray(ds["time"], dtype=float)
    keep_x = _window_mask(x, window)
    keep_t = t > 0 if log_time else np.ones(t.shape, dtype=bool)
    if not keep_t.any():
        raise ValueError("no output time t > 0 to show on a logarithmic time axis")
    values = np.asarray(data.values, dtype=float)[np.ix_(keep_t, keep_x)]
    dx = _grid_spacing(ds)
    x_edges = _cell_edges(x[keep_x], log=False, spacing=dx)
    t_edges = _cell_edges(t[keep_t], log=log_time)

    if ax is None:
        _, ax = _new_axes()
    pcolormesh_kwargs.setdefault("rasterized", True)
    mesh = ax.pcolormesh(
        x_edges,
        t_edges,
        values,
        cmap=cmap or _DEFAULT_CMAPS.get(field, "viridis"),
        shading="flat",
        **pcolormesh_kwargs,
    )
    if log_time:
        ax.set_yscale("log")
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_ylim(t_edges[0], t_edges[-1])
    ax.set_xlabel(r"$x$")
    ax.set_ylabel(r"$t$")
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=_symbol(ds, field))
    return ax


def kymograph_figure(
    ds: xr.Dataset,
    window: tuple[float, float] | None = None,
    log_time: bool = True,
    fields: tuple[str, ...] = ("phi", "sigma"),
) -> Figure:
    """Kymographs of phi (top) and sigma (bottom) sharing their axes (paper, figure 7).

    Parameters
    ----------
    ds : xarray.Dataset
        A run with ``phi`` and ``sigma`` on ``(time, x)``.
    window : (x0, x1), optional
        Part of the domain to show, see :func:`kymograph`.
    log_time : bool
        Logarithmic time axis (default).
    fields : tuple of str
        Fields to stack, top to bottom.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(6.4, 2.4 * len(fields)), layout="constrained")
    axes = fig.subplots(len(fields), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for ax, field in zip(axes, fields):
        kymograph(ds, field, window=window, ax=ax, log_time=log_time)
    for ax in axes[:-1]:
        ax.set_xlabel("")
    return fig


def profile_figure(
    ds: xr.Dataset,
    time: int | float = -1,
    window: tuple[float, float] | None = None,
) -> Figure:
    """Profiles of phi (blue, left axis) and sigma (orange, right axis) at one time (figure 6).

    Parameters
    ----------
    ds : xarray.Dataset
        A run with ``phi`` and ``sigma`` on ``(time, x)``.
    time : int or float
        An ``int`` is a position along ``time`` (default -1: the last output); a ``float`` selects
        the output time nearest to it.
    window : (x0, x1), optional
        Show only grid points with ``x0 <= x <= x1``.

    Returns
    -------
    matplotlib.figure.Figure
        Its first axes holds the phi line, the twin axes (``fig.axes[1]``) the sigma line.
    """
    if isinstance(time, (int, np.integer)):
        snapshot = ds.isel(time=int(time))
    else:
        snapshot = ds.sel(time=float(time), method="nearest")
    x = np.asarray(ds["x"], dtype=float)
    keep = _window_mask(x, window)
    phi = np.asarray(snapshot["phi"], dtype=float)[keep]
    sigma = np.asarray(snapshot["sigma"], dtype=float)[keep]

    fig, ax = _new_axes()
    fig.set_size_inches(6.4, 3.2)
    ax.plot(x[keep], phi, color="C0", label=FIELD_SYMBOLS["phi"])
    ax.set_xlabel(r"$x$")
    ax.set_ylabel(FIELD_SYMBOLS["phi"], color="C0")
    ax.tick_params(axis="y", colors="C0")
    ax.set_xlim(x[keep][0], x[keep][-1])
    twin = ax.twinx()
    twin.plot(x[keep], sigma, color="C1", label=FIELD_SYMBOLS["sigma"])
    twin.set_ylabel(FIELD_SYMBOLS["sigma"], color="C1")
    twin.tick_params(axis="y", colors="C1")
    ax.set_title(f"$t = {_math_number(float(snapshot['time']))}$")
    return fig
