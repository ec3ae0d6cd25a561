r"""Pictures and movies of 2D runs: the network volume fraction in the deformed (current) frame.

A 2D run (:mod:`gelphase.twod.simulation`) stores, at every output time, the network volume
fraction ``phi`` and the current positions ``x``, ``y`` of the points of the reference grid
(dimensions ``(time, X, Y)``). The grid points move with the network, so the pictures are drawn
on the **deformed** grid: :func:`snapshot` colours the mesh whose nodes are the current positions
``(x, y)`` with ``phi`` (linear, Gouraud, interpolation between the nodes), optionally with every
``N``-th reference grid line drawn deformed to show how the network is stretched and sheared.
:func:`snapshot_strip` puts snapshots at log-spaced output times side by side with one colour
scale; :func:`movie` writes the run as a GIF or MP4 animation.

Periodic closure. The displacement ``u`` is periodic and the positions are
:math:`x = \bar F X + u` with :math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)` (the attribute
``Fbar``), so the grid point one reference period ``L1`` further along ``X`` is at
:math:`x + \mu_1 L_1`. The mesh of one period is closed by appending the first row (column) of
nodes shifted by the current period :math:`\mu_1 L_1` along ``x`` (:math:`\mu_2 L_2` along
``y``): it covers the deformed image of the reference cell, an area :math:`\mu_1 L_1 \times
\mu_2 L_2`, whose edges are the (generally wavy) images of the reference cell's edges.

The functions build :class:`matplotlib.figure.Figure` objects directly, without pyplot, so they
work under any backend (including Agg) and leave no global state behind.
"""

from __future__ import annotations

import errno
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib import animation
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, QuadMesh
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..model.specs import ParameterError
from .kymograph import FIELD_SYMBOLS, _math_number
from .style import PAPER_STYLE

__all__ = ["snapshot", "snapshot_strip", "movie", "movie_writer", "MOVIE_SUFFIXES", "GRID_LINE_STYLE"]

#: movie file suffixes and the matplotlib writer each needs
MOVIE_SUFFIXES: dict[str, str] = {".gif": "pillow", ".mp4": "ffmpeg"}

#: how the deformed reference grid lines are drawn (:class:`~matplotlib.collections.LineCollection`)
GRID_LINE_STYLE: dict[str, Any] = {"colors": "white", "linewidths": 0.5, "alpha": 0.7}

#: output times whose distance to a requested time is within this fraction of the run's span
#: count as inside the run (round-off of times written in decimal)
_TIME_RTOL = 1e-9

_REQUIRED_DIMS = ("time", "X", "Y")
_REQUIRED_VARS = ("phi", "x", "y")


# ---------------------------------------------------------------------------- input checks
def _check_run(ds: Any, function: str) -> xr.Dataset:
    """``ds`` if it is a 2D run with what the pictures need; a ParameterError otherwise."""
    if not isinstance(ds, xr.Dataset):
        raise ParameterError(
            f"ds = {type(ds).__name__} object is not a dataset: {function} needs a 2D run (an "
            "xarray.Dataset with dimensions (time, X, Y), as gelphase.simulate returns for "
            "L = (L1, L2))"
        )
    dims = tuple(str(d) for d in ds.dims)
    missing_dims = [d for d in _REQUIRED_DIMS if d not in dims]
    missing_vars = [v for v in _REQUIRED_VARS if v not in ds.variables]
    if missing_dims or missing_vars:
        hint = " (a 1D run: draw it with gelphase.figures.kymograph)" if "x" in dims else ""
        raise ParameterError(
            f"ds with dimensions ({', '.join(dims)}) is not a 2D run{hint}: {function} needs the "
            "dimensions (time, X, Y) and the variables phi, x, y"
        )
    for name in _REQUIRED_VARS:
        if tuple(ds[name].dims) != _REQUIRED_DIMS:
            ds = ds.assign({name: ds[name].transpose(*_REQUIRED_DIMS)})
    if ds.sizes["time"] == 0:
        raise ParameterError(f"ds holds no output time: {function} needs at least one")
    return ds


def _check_count(name: str, value: Any, minimum: int, meaning: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name} = {value!r} is out of range: {meaning}")
    return int(value)


def _check_grid_lines(grid_lines: Any) -> int:
    return _check_count("grid_lines", grid_lines, 0,
                        "give 0 (no grid lines) or an integer N >= 1 (every N-th reference grid line)")


def _check_positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} = {value!r} is out of range: it must be a finite number > 0")
    return float(value)


def _time_index(ds: xr.Dataset, time: Any, name: str = "time") -> int:
    """Position along ``time`` of ``time``: an int is a position, a float the nearest output."""
    t = np.asarray(ds["time"], dtype=float)
    n = t.size
    if isinstance(time, bool):
        raise ParameterError(f"{name} = {time!r} is not an output time or a position along time")
    if isinstance(time, (int, np.integer)):
        if not -n <= time < n:
            raise ParameterError(
                f"{name} = {time!r} is out of range: an integer is a position along time, "
                f"-{n} <= {name} <= {n - 1} (give a float for an output time, "
                f"{t[0]:g} <= {name} <= {t[-1]:g})"
            )
        return int(time) % n
    try:
        value = float(time)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} = {time!r} is not a number: give an output time (a float, "
            f"{t[0]:g} <= {name} <= {t[-1]:g}) or a position along time (an integer)"
        ) from None
    slack = _TIME_RTOL * max(abs(t[-1] - t[0]), abs(t[-1]), 1.0)
    if not (math.isfinite(value) and t[0] - slack <= value <= t[-1] + slack):
        raise ParameterError(
            f"{name} = {time!r} is outside the run: its output times go from {t[0]:g} to "
            f"{t[-1]:g}, so {t[0]:g} <= {name} <= {t[-1]:g}"
        )
    return int(np.argmin(np.abs(t - value)))


# ---------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class _Cell:
    """The periodic reference cell ``L1 x L2`` and its mean stretches ``mu1``, ``mu2``."""

    L1: float
    L2: float
    mu1: float
    mu2: float

    @property
    def period(self) -> tuple[float, float]:
        """The current periods ``(mu1 L1, mu2 L2)``."""
        return self.mu1 * self.L1, self.mu2 * self.L2


def _reference_length(ds: xr.Dataset, axis: str, attr: str) -> float:
    if attr in ds.attrs:
        return float(ds.attrs[attr])
    coord = np.asarray(ds[axis], dtype=float)
    if coord.size < 2:
        raise ParameterError(
            f"ds has no attribute {attr} and one grid point along {axis}: the reference cell "
            "length is unknown"
        )
    return float(coord.size * (coord[1] - coord[0]))


def _cell(ds: xr.Dataset) -> _Cell:
    a = ds.attrs
    if "Fbar" in a:
        mu = np.ravel(np.asarray(a["Fbar"], dtype=float))
        if mu.size == 4:  # a full 2 x 2 matrix: its diagonal
            mu = mu[[0, 3]]
    elif "base" in a and "J_mean" in a:
        from ..twod.model import principal_stretches

        mu = np.array([float(s) for s in principal_stretches(str(a["base"]), float(a["J_mean"]))])
    else:
        raise ParameterError(
            "ds has neither the attribute Fbar nor base and J_mean: the mean deformation of the "
            "cell (needed to close the periodic mesh) is unknown"
        )
    if mu.size != 2 or not np.all(np.isfinite(mu) & (mu > 0)):
        raise ParameterError(f"ds.attrs['Fbar'] = {a.get('Fbar')!r} is not a pair of stretches > 0")
    return _Cell(_reference_length(ds, "X", "L1"), _reference_length(ds, "Y", "L2"),
                 float(mu[0]), float(mu[1]))


def _closed_mesh(ds: xr.Dataset, index: int, cell: _Cell) -> tuple[NDArray, NDArray, NDArray]:
    """Nodes ``(xc, yc)`` and values ``phic``, each ``(N1 + 1, N2 + 1)``, of one period."""
    frame = ds.isel(time=index)
    x = np.asarray(frame["x"], dtype=float)
    y = np.asarray(frame["y"], dtype=float)
    phi = np.asarray(frame["phi"], dtype=float)
    P1, P2 = cell.period
    # the node (i + N1, j + N2) is at the node (i, j) shifted by the periods
    xc = np.pad(x, ((0, 1), (0, 1)), mode="wrap")
    yc = np.pad(y, ((0, 1), (0, 1)), mode="wrap")
    xc[-1, :] += P1
    yc[:, -1] += P2
    return xc, yc, np.pad(phi, ((0, 1), (0, 1)), mode="wrap")


def _grid_segments(xc: NDArray, yc: NDArray, every: int) -> list[NDArray]:
    """Polylines of every ``every``-th reference grid line of the closed mesh."""
    n1, n2 = xc.shape[0] - 1, xc.shape[1] - 1
    rows = sorted(set(range(0, n1, every)) | {n1})  # X = const, with the image of X = 0
    cols = sorted(set(range(0, n2, every)) | {n2})  # Y = const
    lines = [np.column_stack([xc[i, :], yc[i, :]]) for i in rows]
    lines += [np.column_stack([xc[:, j], yc[:, j]]) for j in cols]
    return lines


def _draw(ax: Axes, xc: NDArray, yc: NDArray, phic: NDArray, norm: Normalize, cmap: Any,
          grid_lines: int, **pcolormesh_kwargs: Any) -> tuple[QuadMesh, LineCollection | None]:
    pcolormesh_kwargs.setdefault("rasterized", True)
    mesh = ax.pcolormesh(xc, yc, phic, shading="gouraud", cmap=cmap, norm=norm,
                         **pcolormesh_kwargs)
    lines = None
    if grid_lines:
        lines = LineCollection(_grid_segments(xc, yc, grid_lines), **GRID_LINE_STYLE)
        ax.add_collection(lines, autolim=False)
    return mesh, lines


def _frame_axes(ax: Axes, xc: NDArray, yc: NDArray) -> None:
    ax.set_xlim(float(np.min(xc)), float(np.max(xc)))
    ax.set_ylim(float(np.min(yc)), float(np.max(yc)))
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$")
    ax.set_ylabel(r"$y$")


def _union_box(meshes: Sequence[tuple[NDArray, NDArray, NDArray]]) -> tuple[NDArray, NDArray]:
    """``([xmin, xmax], [ymin, ymax])`` over the nodes of all ``meshes``."""
    box_x = np.array([min(m[0].min() for m in meshes), max(m[0].max() for m in meshes)])
    box_y = np.array([min(m[1].min() for m in meshes), max(m[1].max() for m in meshes)])
    return box_x, box_y


def _title(t: float) -> str:
    return f"$t = {_math_number(t)}$"


def _height(width: float, aspect: float) -> float:
    """Height (inches) of a one-panel figure ``width`` wide, colour bar on the right, for a
    picture of height/width ``aspect`` (room for the title, the axis labels and the colour bar)."""
    return (max(width - 1.1, 0.5 * width)) * min(max(aspect, 0.2), 5.0) + 0.85


def _aspect(xc: NDArray, yc: NDArray) -> float:
    return float((np.max(yc) - np.min(yc)) / (np.max(xc) - np.min(xc)))


def _norm(values: list[NDArray], vmin: float | None, vmax: float | None) -> Normalize:
    lo = float(min(np.nanmin(v) for v in values)) if vmin is None else float(vmin)
    hi = float(max(np.nanmax(v) for v in values)) if vmax is None else float(vmax)
    return Normalize(lo, hi)


# ---------------------------------------------------------------------------- pictures
def snapshot(
    ds: xr.Dataset,
    time: int | float = -1,
    ax: Axes | None = None,
    *,
    grid_lines: int = 0,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    colorbar: bool = True,
    **pcolormesh_kwargs: Any,
) -> Axes:
    """Draw phi at one output time in the current (deformed) frame.

    Parameters
    ----------
    ds : xarray.Dataset
        A 2D run: ``phi``, ``x``, ``y`` on ``(time, X, Y)``, the attribute ``Fbar`` (or
        ``base`` and ``J_mean``) and ``L1``, ``L2``.
    time : int or float
        An ``int`` is a position along ``time`` (default -1: the last output); a ``float``
        selects the output time nearest to it, and must lie within the run's output times.
    ax : matplotlib Axes, optional
        Where to draw; a new figure is created when omitted.
    grid_lines : int
        0 (default): no grid lines; ``N >= 1``: draw every ``N``-th line of the reference grid
        (``X = X_0, X_N, ...`` and ``Y = Y_0, Y_N, ...``, plus the images of ``X = L1`` and
        ``Y = L2`` that close the cell) at its current position, which shows the deformation of
        the network. Style: :data:`GRID_LINE_STYLE`.
    cmap : str
        Colour map of phi (default ``viridis``, as the 1D kymographs).
    vmin, vmax : float, optional
        Colour scale of phi (default: the range of this snapshot).
    colorbar : bool
        Add a colour bar labelled ``phi`` (default True).
    **pcolormesh_kwargs
        Passed to :meth:`matplotlib.axes.Axes.pcolormesh` (the shading is ``"gouraud"``).

    Returns
    -------
    matplotlib.axes.Axes
        The axes, titled with the time. The picture is its
        :class:`~matplotlib.collections.QuadMesh` ``ax.collections[0]``, with Gouraud shading:
        nodes (``mesh.get_coordinates()``, shape ``(N1 + 1, N2 + 1, 2)``) at the current
        positions ``(x, y)`` closed periodically (the first row shifted by ``mu1 L1`` along
        ``x``, the first column by ``mu2 L2`` along ``y``) and values phi at the nodes (wrapped
        likewise); the colour bar is ``mesh.colorbar``. With ``grid_lines``, the deformed grid
        lines are the :class:`~matplotlib.collections.LineCollection` ``ax.collections[1]``.

    Raises
    ------
    ParameterError
        If ``ds`` is not a 2D run, ``time`` lies outside it or ``grid_lines`` is negative.
    """
    ds = _check_run(ds, "snapshot")
    index = _time_index(ds, time)
    grid_lines = _check_grid_lines(grid_lines)
    xc, yc, phic = _closed_mesh(ds, index, _cell(ds))
    with mpl.rc_context(PAPER_STYLE):
        if ax is None:
            fig = Figure(figsize=(3.6, _height(3.6, _aspect(xc, yc))), layout="constrained")
            ax = fig.add_subplot()
        mesh, _ = _draw(ax, xc, yc, phic, _norm([phic], vmin, vmax), cmap, grid_lines,
                        **pcolormesh_kwargs)
        _frame_axes(ax, xc, yc)
        ax.set_title(_title(float(ds["time"][index])))
        if colorbar:
            ax.figure.colorbar(mesh, ax=ax, label=FIELD_SYMBOLS["phi"])
    return ax


def _strip_indices(ds: xr.Dataset, times: Sequence[float] | None, n: int) -> list[int]:
    t = np.asarray(ds["time"], dtype=float)
    if times is not None:
        if isinstance(times, (str, bytes)) or np.ndim(times) != 1 or len(times) == 0:
            raise ParameterError(
                f"times = {times!r} is not a non-empty sequence of output times "
                f"({t[0]:g} <= time <= {t[-1]:g})"
            )
        indices = []
        for k, value in enumerate(times):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ParameterError(
                    f"times[{k}] = {value!r} is not a number: give output times "
                    f"({t[0]:g} <= time <= {t[-1]:g})"
                )
            indices.append(_time_index(ds, float(value), name=f"times[{k}]"))
        return indices
    positive = np.flatnonzero(t > 0)
    if positive.size == 0:
        return [0]
    t0, t1 = t[positive[0]], t[-1]
    targets = np.geomspace(t0, t1, n) if n > 1 else np.array([t1])
    return sorted({int(np.argmin(np.abs(t - target))) for target in targets})


def snapshot_strip(
    ds: xr.Dataset,
    times: Sequence[float] | None = None,
    n: int = 5,
    *,
    grid_lines: int = 0,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    panel_width: float = 1.9,
) -> Figure:
    """A row of snapshots (:func:`snapshot`) with one colour scale.

    Parameters
    ----------
    ds : xarray.Dataset
        A 2D run (see :func:`snapshot`).
    times : sequence of float, optional
        The times to show, one panel each (the nearest output time to each; every one within the
        run's output times). Default: ``n`` times log-spaced from the first output time > 0 to
        the last, each replaced by the nearest output time, repeated ones dropped (so a run with
        fewer than ``n`` output times > 0 gives fewer panels; a run with only ``t = 0`` gives one).
    n : int
        Number of log-spaced panels when ``times`` is not given (default 5, at least 1; with
        ``n = 1``, the last output).
    grid_lines : int
        Every ``N``-th deformed reference grid line in each panel (0: none), see :func:`snapshot`.
    cmap : str
        Colour map of phi.
    vmin, vmax : float, optional
        The shared colour scale (default: the range of phi over the panels shown).
    panel_width : float
        Width of one panel in inches (the height follows the current cell's aspect ratio).

    Returns
    -------
    matplotlib.figure.Figure
        Panels ``fig.axes[:-1]``, left to right in the order of the times (each titled with its
        time; their meshes share one :class:`~matplotlib.colors.Normalize`), and the colour bar
        ``fig.axes[-1]``.

    Raises
    ------
    ParameterError
        If ``ds`` is not a 2D run, a time lies outside it, or ``n`` or ``grid_lines`` is out of
        range.
    """
    ds = _check_run(ds, "snapshot_strip")
    if times is None:
        n = _check_count("n", n, 1, "the strip needs n >= 1 panels")
    grid_lines = _check_grid_lines(grid_lines)
    panel_width = _check_positive("panel_width", panel_width)
    indices = _strip_indices(ds, times, n)
    cell = _cell(ds)
    meshes = [_closed_mesh(ds, k, cell) for k in indices]
    norm = _norm([m[2] for m in meshes], vmin, vmax)
    P1, P2 = cell.period
    height = panel_width * P2 / P1 + 0.7
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(panel_width * len(indices) + 0.9, height), layout="constrained")
        axes = fig.subplots(1, len(indices), sharex=True, sharey=True, squeeze=False)[0]
        box_x, box_y = _union_box(meshes)  # shared axes: the extent of every panel
        for ax, k, (xc, yc, phic) in zip(axes, indices, meshes):
            _draw(ax, xc, yc, phic, norm, cmap, grid_lines)
            _frame_axes(ax, box_x, box_y)
            ax.set_title(_title(float(ds["time"][k])))
        for ax in axes[1:]:
            ax.set_ylabel("")
        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=list(axes), label=FIELD_SYMBOLS["phi"])
    return fig


# ---------------------------------------------------------------------------- movies
def movie_writer(path: str | os.PathLike) -> tuple[Path, str]:
    """The file a movie at ``path`` is written to and the name of its matplotlib writer.

    Parameters
    ----------
    path : path
        The movie file: ``.gif`` (writer ``"pillow"``), ``.mp4`` (writer ``"ffmpeg"``), or no
        suffix (``.mp4`` appended if ffmpeg is available, else ``.gif``); see :func:`movie`.

    Returns
    -------
    (pathlib.Path, str)
        The file and the writer's name in :data:`matplotlib.animation.writers`.

    Raises
    ------
    ParameterError
        If the suffix is another one, or its writer is not available.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    ffmpeg = animation.writers.is_available("ffmpeg")
    if suffix == "":
        p = p.with_name(p.name + (".mp4" if ffmpeg else ".gif"))
        suffix = p.suffix
    if suffix not in MOVIE_SUFFIXES:
        raise ParameterError(
            f"path = {str(path)!r} has the suffix {suffix!r}: a movie is written as .gif "
            "(Pillow) or .mp4 (ffmpeg); without a suffix, .mp4 if ffmpeg is available, else .gif"
        )
    writer = MOVIE_SUFFIXES[suffix]
    if not animation.writers.is_available(writer):
        available = ", ".join(animation.writers.list()) or "none"
        raise ParameterError(
            f"path = {str(path)!r}: writing {suffix} needs the {writer} movie writer, which is "
            f"not available (matplotlib's available writers: {available}); install {writer} or "
            "give a .gif path (or no suffix: .gif is then written)"
        )
    return p, writer


def _frame_indices(ds: xr.Dataset, frames: Sequence[int] | None) -> list[int]:
    n = ds.sizes["time"]
    if frames is None:
        return list(range(n))
    if isinstance(frames, (str, bytes)) or np.ndim(frames) != 1 or len(frames) == 0:
        raise ParameterError(
            f"frames = {frames!r} is not a non-empty sequence of positions along time "
            f"(-{n} <= frame <= {n - 1})"
        )
    out = []
    for k, i in enumerate(frames):
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not -n <= i < n:
            raise ParameterError(
                f"frames[{k}] = {i!r} is out of range: frames are positions along time, "
                f"integers -{n} <= frame <= {n - 1}"
            )
        out.append(int(i) % n)
    return out


def _even_pixels(inches: float, dpi: float) -> int:
    return max(2, 2 * int(round(inches * dpi / 2)))


def movie(
    ds: xr.Dataset,
    path: str | os.PathLike,
    *,
    fps: float = 8,
    frames: Sequence[int] | None = None,
    grid_lines: int = 0,
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    width: float = 4.8,
    dpi: float = 120,
) -> Path:
    """Write an animation of phi in the current frame, one frame per output time.

    Each frame is a :func:`snapshot` (titled with its time) with one colour scale and fixed axes
    for the whole movie. The writer follows the suffix of ``path``:

    ``.gif``
        :class:`matplotlib.animation.PillowWriter` (Pillow comes with matplotlib: always
        available);
    ``.mp4``
        :class:`matplotlib.animation.FFMpegWriter` (H.264); needs the ``ffmpeg`` program, and
        a :class:`ParameterError` naming the suffix and the available writers says so when it
        is missing (no silent change of format);
    no suffix
        ``.mp4`` if ffmpeg is available, else ``.gif``, appended to the name.

    Parameters
    ----------
    ds : xarray.Dataset
        A 2D run (see :func:`snapshot`).
    path : path
        The movie file (its suffix chooses the writer, see above).
    fps : float
        Frames per second (default 8).
    frames : sequence of int, optional
        The output times to show, as positions along ``time`` (``-n <= i < n``); default all.
    grid_lines : int
        Every ``N``-th deformed reference grid line (0: none), see :func:`snapshot`.
    cmap : str
        Colour map of phi.
    vmin, vmax : float, optional
        The colour scale (default: the range of phi over the frames).
    width : float
        Width of the frames in inches (the height follows the cell's aspect ratio).
    dpi : float
        Pixels per inch: a frame is about ``width * dpi`` pixels wide, rounded to an even number
        of pixels in both directions (as H.264 needs).

    Returns
    -------
    pathlib.Path
        The file written (with the suffix appended when ``path`` had none).

    Raises
    ------
    ParameterError
        If ``ds`` is not a 2D run, a frame is out of range, ``path`` has another suffix or needs
        a writer that is not available (:func:`movie_writer`), or ``fps``, ``width``, ``dpi``,
        ``grid_lines`` are out of range.
    FileNotFoundError
        If the directory of ``path`` does not exist (checked before any frame is drawn).
    """
    ds = _check_run(ds, "movie")
    indices = _frame_indices(ds, frames)
    fps = _check_positive("fps", fps)
    width = _check_positive("width", width)
    dpi = _check_positive("dpi", dpi)
    grid_lines = _check_grid_lines(grid_lines)
    out, writer_name = movie_writer(path)
    if not out.parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(out))
    cell = _cell(ds)
    meshes = [_closed_mesh(ds, k, cell) for k in indices]
    norm = _norm([m[2] for m in meshes], vmin, vmax)
    box_x, box_y = _union_box(meshes)  # fixed axes over the movie
    w_px = _even_pixels(width, dpi)
    h_px = _even_pixels(_height(width, _aspect(box_x, box_y)), dpi)
    if writer_name == "ffmpeg":
        writer = animation.FFMpegWriter(fps=fps)
    else:
        writer = animation.PillowWriter(fps=fps)
    with mpl.rc_context(PAPER_STYLE):
        fig = Figure(figsize=(w_px / dpi, h_px / dpi), layout="constrained")
        ax = fig.add_subplot()
        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label=FIELD_SYMBOLS["phi"])
        _frame_axes(ax, box_x, box_y)
        drawn: list[Any] = []
        with writer.saving(fig, str(out), dpi):
            for k, (xc, yc, phic) in zip(indices, meshes):
                for artist in drawn:
                    artist.remove()
                mesh, lines = _draw(ax, xc, yc, phic, norm, cmap, grid_lines)
                drawn = [mesh] + ([lines] if lines is not None else [])
                ax.set_title(_title(float(ds["time"][k])))
                writer.grab_frame()
    return out
