r"""The morphology map and the pattern length of sweeps over 2D runs, drawn from collated data.

Both functions take the dataset that ``gelphase collate`` writes for a sweep over 2D runs
(:func:`gelphase.ensembles.collate`, attribute ``dims = 2``; read ``DIR/collated.nc`` with
:func:`gelphase.reproduce.load_collated`) and return a :class:`matplotlib.figure.Figure`:

* :func:`morphology_map`: the morphology over the plane of ``phi_mean`` and ``G``, one cell per
  sweep point, coloured (and marked) by the most frequent morphology of its realisations
  (``morphology_mode``), annotated with the mean arrested length (``arrested_length_mean``),
  with the 2D spinodal of the homogeneous state drawn over it;
* :func:`pattern_length_2d`: the pattern length ``L_patt(G)`` of the 2D runs (the characteristic
  lab length ``2 pi / k_peak`` at the last output time) against the fastest-growing wavelength
  ``2 pi / k*`` of the 2D linear stability analysis and, if given, the ``L_patt`` of a collated
  1D sweep.

The model parameters of each point are the sweep's base values (attribute ``sweep``) overridden
by the coordinates; the fields of a tied axis (``"G=K"``) move together. The stability curves
come from :mod:`gelphase.twod.stability` with the runs' base state and couple modulus (the
attributes ``base`` and ``couple_modulus``).

2D spinodal. At fixed ``chi`` the boundary of linear instability in the ``(phi_mean, G)`` plane
is where the patterned spinodal :func:`~gelphase.twod.stability.chi_spinodal_patterned` (the
``chi`` at which :math:`\max_k s = 0`) equals ``chi``. It rises with the stiffness (the elastic
term :math:`T` of the growth rate grows with ``G`` and ``K``), so the boundary is one curve
:math:`G_\mathrm{sp}(\bar\phi)`: the homogeneous state is unstable below it. It is found by
bisection in :math:`\log G` at each of :data:`SPINODAL_POINTS` values of ``phi_mean`` across
the map and left out (NaN) where it does not cross the map's ``G`` range. The growth rates of
the isotropic base state are the same in every direction; for the confined one the spinodal and
:math:`k_*` are those of the most unstable of :data:`DIRECTIONS` directions from X1 to X2.

Like :mod:`gelphase.figures.twod`, the functions build figures without pyplot.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import matplotlib as mpl
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from ..model.specs import ParameterError
from ..reproduce.points import _plain
from .paper import _mean_std
from .style import PAPER_STYLE

__all__ = ["morphology_map", "pattern_length_2d", "spinodal_stiffness", "fastest_mode",
           "MORPHOLOGY_STYLE", "SPINODAL_POINTS", "DIRECTIONS"]

#: colour and marker of each morphology (:data:`gelphase.twod.analysis.MORPHOLOGIES`)
MORPHOLOGY_STYLE: dict[str, dict[str, Any]] = {
    "uniform": {"color": "0.55", "marker": "x"},
    "droplets": {"color": "tab:blue", "marker": "o"},
    "inverse droplets": {"color": "tab:orange", "marker": "s"},
    "stripes": {"color": "tab:green", "marker": "^"},
    "bicontinuous": {"color": "tab:purple", "marker": "D"},
}

#: number of ``phi_mean`` values at which the spinodal curve is computed
SPINODAL_POINTS = 161
#: number of wavevector directions searched for the confined base state (from X1 to X2)
DIRECTIONS = 13

#: style of the 2D spinodal curve
_SPINODAL_STYLE: dict[str, Any] = {"color": "k", "lw": 1.3, "ls": "-"}
#: the cell colours: the morphology colours mixed with white by this fraction
_TINT = 0.72
_BISECTIONS = 60


# ---------------------------------------------------------------------------- input checks
def _check_collated(ds: Any, function: str, name: str = "collated") -> xr.Dataset:
    """``ds`` if it is a collated sweep over 2D runs; a ParameterError naming ``name`` otherwise."""
    need = ("gelphase collate of a sweep over 2D runs, [grid] L = [L1, L2]: the variables "
            "morphology_mode and peak_wavelength and the attribute dims = 2")
    if not isinstance(ds, xr.Dataset):
        raise ParameterError(
            f"{name} = {type(ds).__name__} object is not a dataset: {function} needs a collated "
            f"sweep over 2D runs ({need})"
        )
    dims = ", ".join(str(d) for d in ds.dims)
    if int(ds.attrs.get("dims", 1)) != 2 or "morphology_mode" not in ds:
        what = ("a collated sweep over 1D runs" if "droplet_count" in ds
                else "not a collated sweep over 2D runs")
        raise ParameterError(
            f"{name} (dims {dims}) is {what}: {function} needs a collated sweep over 2D runs "
            f"({need})"
        )
    if "G" not in ds.dims:
        raise ParameterError(
            f"{name} (dims {dims}) has no dimension G: {function} needs a sweep with an axis G "
            '(or "G=K")'
        )
    return ds


def _select(ds: xr.Dataset, select: Mapping[str, Any], name: str) -> xr.Dataset:
    """``ds`` at the given coordinate values (nearest for numbers; checked)."""
    for dim, value in select.items():
        if dim not in ds.dims:
            raise ParameterError(
                f"{dim} = {value!r}: {name} has no dimension {dim} (dimensions: "
                f"{', '.join(map(str, ds.dims))})"
            )
        values = ds[dim].values
        if isinstance(value, str) or values.dtype.kind not in "fiu":
            if value not in list(values):
                raise ParameterError(f"{dim} = {value!r} is not a value of {name}: choose one of "
                                     f"{list(values)}")
            ds = ds.sel({dim: value})
            continue
        v = float(value)
        near = np.isclose(values.astype(float), v, rtol=1e-9, atol=0.0)
        if not near.any():
            raise ParameterError(
                f"{dim} = {value!r} is not a value of {name}: choose one of "
                f"{', '.join(f'{x:g}' for x in values.astype(float))}"
            )
        ds = ds.isel({dim: int(np.flatnonzero(near)[0])})
    return ds


def _time_position(ds: xr.Dataset, time: Any) -> int:
    t = np.asarray(ds["time"], dtype=float)
    n = t.size
    if isinstance(time, (int, np.integer)) and not isinstance(time, bool):
        if not -n <= time < n:
            raise ParameterError(f"time = {time!r} is out of range: a position along time, "
                                 f"-{n} <= time <= {n - 1}")
        return int(time) % n
    try:
        value = float(time)
    except (TypeError, ValueError):
        raise ParameterError(f"time = {time!r} is not an output time (a float) or a position "
                             "(an integer)") from None
    if not (math.isfinite(value) and t[0] * (1 - 1e-9) <= value <= t[-1] * (1 + 1e-9)):
        raise ParameterError(f"time = {time!r} is outside the sweep's output times: "
                             f"{t[0]:g} <= time <= {t[-1]:g}")
    return int(np.argmin(np.abs(t - value)))


def _remaining(ds: xr.Dataset, keep: tuple[str, ...], name: str, function: str) -> None:
    """A ParameterError if a dimension other than ``keep`` has several values."""
    extra = [str(d) for d in ds.dims if d not in keep and ds.sizes[d] > 1]
    if extra:
        d = extra[0]
        raise ParameterError(
            f"{name} has a dimension {d} with several values ({_values_text(ds[d].values)}): "
            f"{function} draws the dimensions {', '.join(keep)}; select one value, e.g. "
            f"{function}({name}, {d}=...)"
        )


def _values_text(values: NDArray) -> str:
    return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in values.tolist())


# ---------------------------------------------------------------------------- parameters
def _point_values(ds: xr.Dataset) -> dict[str, Any]:
    """Parameter values common to the selection: sweep base values, then scalar coordinates."""
    from ..parameters import parameter_specs

    names = set(parameter_specs())
    sweep = json.loads(ds.attrs.get("sweep", "{}"))
    values = {k: v for k, v in sweep.get("parameters", {}).items() if k in names}
    for name, coord in ds.coords.items():
        if name in names and coord.ndim == 0:
            values[str(name)] = _plain(coord.values)
    return values


def _tied(ds: xr.Dataset, dim: str) -> tuple[str, ...]:
    """The parameter fields set by the axis ``dim`` (``("G", "K")`` for ``"G=K"``)."""
    axes = json.loads(ds.attrs.get("axes", "{}"))
    return tuple(axes.get(dim, [dim]))


def _stability_options(ds: xr.Dataset) -> dict[str, Any]:
    from ..twod.discretisation import DEFAULT_COUPLE_MODULUS

    return {"base": str(ds.attrs.get("base", "isotropic")),
            "couple_modulus": float(ds.attrs.get("couple_modulus", DEFAULT_COUPLE_MODULUS))}


def _angles(base: str) -> tuple[float | None, ...]:
    """Directions of the reference wavevector over which the modes are searched.

    The isotropic base state has the same growth rates in every direction (None: along X1);
    the confined one ``diag(J, 1)`` is symmetric about its axes, so the directions from X1 to
    X2 cover it (:data:`DIRECTIONS` of them).
    """
    return (None,) if base == "isotropic" else tuple(np.linspace(0.0, 0.5 * np.pi, DIRECTIONS))


def fastest_mode(values: Mapping[str, Any], *, base: str, couple_modulus: float
                 ) -> tuple[NDArray, NDArray]:
    """Lab wavenumber :math:`k_*` and growth rate of the fastest-growing mode over directions.

    :func:`~gelphase.twod.stability.most_unstable_wavenumber` (``frame="lab"``) in the
    direction where its growth rate is largest (:func:`_angles`); ``values`` are the
    parameters (arrays broadcast).
    """
    from ..twod.stability import most_unstable_wavenumber

    best_k = best_s = None
    for angle in _angles(base):
        k, s = most_unstable_wavenumber(values, base=base, couple_modulus=couple_modulus,
                                        angle=angle, frame="lab")
        k, s = np.asarray(k, float), np.asarray(s, float)
        if best_s is None:
            best_k, best_s = k, s
        else:
            better = s > best_s
            best_k, best_s = np.where(better, k, best_k), np.where(better, s, best_s)
    return best_k, best_s


def spinodal_stiffness(
    phi_mean: NDArray, G_range: tuple[float, float], values: Mapping[str, Any], *,
    base: str, couple_modulus: float, tied: tuple[str, ...] = ("G",),
) -> NDArray:
    r"""The stiffness :math:`G_\mathrm{sp}(\bar\phi)` of the 2D spinodal at fixed ``chi``.

    The ``G`` in ``G_range`` (and with it every field in ``tied``, e.g. ``K`` for ``"G=K"``)
    where :func:`~gelphase.twod.stability.chi_spinodal_patterned` equals ``values["chi"]``, by
    bisection in :math:`\log G`; NaN where the spinodal does not cross ``G_range`` (stable at
    the lower end or unstable at the upper end). For the confined base state the spinodal is
    the lowest over the directions of the wavevector (:data:`DIRECTIONS` from X1 to X2).

    Parameters
    ----------
    phi_mean : array_like
        Mean network fractions.
    G_range : (float, float)
        The range of ``G`` searched, ``0 < G_lo < G_hi``.
    values : mapping
        The other parameters (``chi`` required), as for :mod:`gelphase.twod.stability`.
    base, couple_modulus
        The 2D base state and couple modulus.
    tied : tuple of str
        The parameters that take the value of ``G``.
    """
    from ..twod.stability import chi_spinodal_patterned

    phi = np.asarray(phi_mean, dtype=float)
    params = {k: v for k, v in values.items() if k not in tied and k != "phi_mean"}
    chi = float(params.pop("chi"))

    def excess(G: NDArray) -> NDArray:
        stiff = {name: G for name in tied}
        return np.min([chi_spinodal_patterned(params, phi_mean=phi, base=base, angle=angle,
                                              couple_modulus=couple_modulus, **stiff)
                       for angle in _angles(base)], axis=0) - chi

    lo = np.full(phi.shape, math.log(G_range[0]))
    hi = np.full(phi.shape, math.log(G_range[1]))
    f_lo, f_hi = excess(np.exp(lo)), excess(np.exp(hi))
    crosses = (f_lo < 0) & (f_hi > 0)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        below = excess(np.exp(mid)) < 0
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return np.where(crosses, np.exp(0.5 * (lo + hi)), np.nan)


# ---------------------------------------------------------------------------- the map
def _edges(values: NDArray, log: bool) -> NDArray:
    """Cell edges around sorted centres (geometric midpoints on a log axis)."""
    v = np.log(values) if log else np.asarray(values, dtype=float)
    if v.size == 1:
        half = 0.5 if log else max(0.05 * abs(v[0]), 0.025)
        e = np.array([v[0] - half, v[0] + half])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return np.exp(e) if log else e


def _tint(colour: Any) -> tuple[float, float, float]:
    r, g, b = to_rgb(colour)
    return (r + (1 - r) * _TINT, g + (1 - g) * _TINT, b + (1 - b) * _TINT)


def _legend_handles(kinds: tuple[str, ...], spinodal: bool) -> list[Line2D]:
    handles = [Line2D([], [], ls="none", markersize=5, label=k, markerfacecolor=_tint(s["color"]),
                      markeredgecolor=s["color"], color=s["color"], marker=s["marker"])
               for k, s in ((k, MORPHOLOGY_STYLE[k]) for k in kinds)]
    if spinodal:
        handles.append(Line2D([], [], label="2D spinodal", **_SPINODAL_STYLE))
    return handles


def morphology_map(
    collated: xr.Dataset,
    *,
    time: int | float = -1,
    ax: Axes | None = None,
    annotate: bool = True,
    spinodal: bool = True,
    legend: bool = True,
    **select: Any,
) -> Figure:
    """Map of the morphology over ``phi_mean`` and ``G`` of a collated sweep over 2D runs.

    Each sweep point is a cell of the ``(phi_mean, G)`` plane (``G`` on a log axis) coloured by
    its most frequent morphology at ``time`` (``morphology_mode``: a light tint of the colour of
    :data:`MORPHOLOGY_STYLE`, white for a point without complete realisations) with the marker of
    that morphology at its centre (one :class:`~matplotlib.lines.Line2D` per morphology,
    labelled with its name). With ``annotate``, the cell shows the mean arrested length
    ``arrested_length_mean`` (the characteristic lab length ``2 pi / k_peak`` at the last output
    time of the realisations whose domain count is arrested; nothing if none is) and, when not
    all realisations share the morphology, the fraction that does. With ``spinodal``, the 2D
    spinodal of the homogeneous state at the sweep's ``chi`` and ``ell``
    (:func:`spinodal_stiffness`; one Line2D labelled ``"2D spinodal"``): unstable below it.

    Parameters
    ----------
    collated : xarray.Dataset
        A collated sweep over 2D runs with the dimensions ``phi_mean`` and ``G``.
    time : int or float
        Output time of the morphology: a position along ``time`` (default -1: the last) or an
        output time (the nearest).
    ax : matplotlib Axes, optional
        Where to draw (default: a new figure).
    annotate, spinodal, legend : bool
        Draw the annotations, the spinodal curve, the legend.
    **select
        Values of the other dimensions of ``collated`` (e.g. ``ell=2.0``); required for every
        dimension besides ``phi_mean``, ``G``, ``realisation`` and ``time`` with several values.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If ``collated`` is not a collated sweep over 2D runs with the dimensions ``phi_mean``
        and ``G``, a selection is not a value of the dataset or leaves a dimension with several
        values, or ``time`` is out of range.
    """
    from ..twod.analysis import MORPHOLOGIES

    ds = _check_collated(collated, "morphology_map")
    if "phi_mean" not in ds.dims:
        raise ParameterError(
            f"collated (dims {', '.join(map(str, ds.dims))}) has no dimension phi_mean: "
            "morphology_map needs a sweep with the axes phi_mean and G"
        )
    ds = _select(ds, select, "collated")
    _remaining(ds, ("phi_mean", "G", "realisation", "time"), "collated", "morphology_map")
    ds = ds.squeeze([d for d in ds.dims if d not in ("phi_mean", "G", "realisation", "time")])
    ds = ds.sortby("phi_mean").sortby("G")
    k = _time_position(ds, time)
    phi = np.asarray(ds["phi_mean"], dtype=float)
    G = np.asarray(ds["G"], dtype=float)
    mode = np.asarray(ds["morphology_mode"].isel(time=k).transpose("phi_mean", "G"), dtype=int)
    fraction = np.asarray(ds["morphology_fraction"].isel(time=k).transpose("phi_mean", "G"), dtype=float)
    length = (np.asarray(ds["arrested_length_mean"].transpose("phi_mean", "G"), dtype=float)
              if "arrested_length_mean" in ds else np.full(mode.shape, np.nan))
    t = float(ds["time"][k])
    values = _point_values(ds)

    with mpl.rc_context(PAPER_STYLE):
        if ax is None:
            fig = Figure(figsize=(4.2, 3.3), layout="constrained")
            ax = fig.add_subplot()
        fig = ax.figure
        x_edges, y_edges = _edges(phi, log=False), _edges(G, log=True)
        cmap = ListedColormap([_tint(MORPHOLOGY_STYLE[m]["color"]) for m in MORPHOLOGIES]
                              ).with_extremes(bad="white")
        norm = BoundaryNorm(np.arange(len(MORPHOLOGIES) + 1) - 0.5, len(MORPHOLOGIES))
        cells = np.ma.masked_less(mode.T, 0)
        mesh = ax.pcolormesh(x_edges, y_edges, cells, cmap=cmap, norm=norm, edgecolors="white",
                             linewidth=0.6)
        mesh.set_gid("morphology cells")
        P, GG = np.meshgrid(phi, G, indexing="ij")
        present = []
        for code, kind in enumerate(MORPHOLOGIES):
            where = mode == code
            if not where.any():
                continue
            present.append(kind)
            style = MORPHOLOGY_STYLE[kind]
            ax.plot(P[where], GG[where], ls="none", marker=style["marker"], color=style["color"],
                    markerfacecolor="none" if style["marker"] == "x" else style["color"],
                    markersize=5, label=kind, zorder=3)
        if annotate:
            for i, j in np.ndindex(mode.shape):
                lines = []
                if np.isfinite(length[i, j]):
                    lines.append(f"{length[i, j]:.3g}")
                if mode[i, j] >= 0 and np.isfinite(fraction[i, j]) and fraction[i, j] < 1:
                    lines.append(f"{100 * fraction[i, j]:.0f}%")
                if lines:
                    ax.annotate("\n".join(lines), (phi[i], G[j]), xytext=(0, -5),
                                textcoords="offset points", ha="center", va="top", fontsize=5.5,
                                color="0.15", zorder=4)
        if spinodal:
            options = _stability_options(ds)
            phis = np.linspace(x_edges[0], x_edges[-1], SPINODAL_POINTS)
            phis = phis[(phis > 0) & (phis < 1)]
            G_sp = spinodal_stiffness(phis, (float(y_edges[0]), float(y_edges[-1])), values,
                                      tied=_tied(ds, "G"), **options)
            ax.plot(phis, G_sp, label="2D spinodal", zorder=2.5, **_SPINODAL_STYLE)
        ax.set_xscale("linear")
        ax.set_yscale("log")
        ax.set_xlim(x_edges[0], x_edges[-1])
        ax.set_ylim(y_edges[0], y_edges[-1])
        ax.set_xlabel(r"mean network fraction $\bar\phi$")
        tied = _tied(ds, "G")
        ax.set_ylabel(r"stiffness $\mathcal{G} = \mathcal{K}$" if "K" in tied else r"stiffness $\mathcal{G}$")
        title = [rf"$\chi = {values['chi']:g}$" if "chi" in values else "",
                 rf"$\ell = {values['ell']:g}$" if "ell" in values else "",
                 rf"$t = {t:g}$"]
        ax.set_title(", ".join(s for s in title if s) + f" ({ds.attrs.get('base', 'isotropic')})",
                     loc="left")
        if legend:
            ax.legend(handles=_legend_handles(tuple(present), spinodal), frameon=True,
                      framealpha=0.9, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return fig


# ---------------------------------------------------------------------------- L_patt(G)
def _check_one_d(ds: Any) -> xr.Dataset:
    if not isinstance(ds, xr.Dataset) or "pattern_length" not in ds or "G" not in ds.dims \
            or int(ds.attrs.get("dims", 1)) != 1:
        what = (f"a {type(ds).__name__} object" if not isinstance(ds, xr.Dataset)
                else f"a dataset with dims ({', '.join(map(str, ds.dims))})")
        raise ParameterError(
            f"one_d is {what}: pattern_length_2d needs for one_d a collated sweep over 1D runs "
            "(gelphase collate of a 1D sweep with an axis G: the variable pattern_length, "
            "dimension G, attribute dims = 1)"
        )
    return ds


def _one_d_at(one_d: xr.Dataset, point: Mapping[str, Any]) -> xr.Dataset | None:
    """The 1D sweep at the parameters of a 2D selection (flux A), or None if it has no such point
    (a dimension without the point's value, or a base value of the 1D sweep that differs)."""
    ds = one_d
    base = _point_values(ds)
    for name, value in point.items():
        if name in ds.dims or name not in base:
            continue
        mine = base[name]
        if isinstance(value, (int, float)) and isinstance(mine, (int, float)):
            if not np.isclose(float(mine), float(value), rtol=1e-9, atol=0.0):
                return None
        elif mine != value:
            return None
    for dim in list(ds.dims):
        if dim in ("G", "realisation", "time"):
            continue
        values = ds[dim].values
        if dim == "flux":
            if "A" not in list(values):
                return None
            ds = ds.sel(flux="A")
        elif dim in point and values.dtype.kind in "fiu":
            near = np.isclose(values.astype(float), float(point[dim]), rtol=1e-9, atol=0.0)
            if not near.any():
                return None
            ds = ds.isel({dim: int(np.flatnonzero(near)[0])})
        elif ds.sizes[dim] == 1:
            ds = ds.isel({dim: 0})
        else:
            raise ParameterError(
                f"one_d has a dimension {dim} with several values ({list(values)}) that the 2D "
                "sweep does not fix: select one first, e.g. one_d.sel(" + f"{dim}=...)"
            )
    return ds


def pattern_length_2d(
    collated: xr.Dataset,
    one_d: xr.Dataset | None = None,
    *,
    time: int | float = -1,
    ax: Axes | None = None,
    **select: Any,
) -> Figure:
    r"""Pattern length of the 2D runs against the stiffness, with the linear prediction.

    ``L_patt`` of a 2D run is its characteristic lab length ``2 pi / k_peak``
    (``peak_wavelength``) at ``time``: points with error bars, mean :math:`\pm` one sample
    standard deviation over the complete realisations (not drawn where the most frequent
    morphology is uniform);
    filled where every realisation is arrested (``arrested_mean == 1``), open otherwise; triangles
    where the pattern had coarsened to one domain of each phase, the size of the cell
    (:func:`~gelphase.twod.analysis.cell_sized` of the mean domain counts at ``time``), whose
    length is the cell's. The
    dashed line of the same colour is :math:`2\pi/k_*` of the 2D linear stability analysis
    (:func:`fastest_mode`: :func:`~gelphase.twod.stability.most_unstable_wavenumber`, lab
    frame, the runs' base state, the fastest direction) where the homogeneous state is unstable. With ``one_d``, the mean ``pattern_length``
    (``L / N``) at the last output time of a collated 1D sweep at the same parameters (flux
    ``"A"``; other dimensions selected at the values of the 2D points), grey squares.

    One curve per value of the dimension left besides ``G`` (e.g. ``ell`` of the morphology
    sweep, after ``phi_mean=0.4`` is selected).

    Parameters
    ----------
    collated : xarray.Dataset
        A collated sweep over 2D runs with the dimension ``G``.
    one_d : xarray.Dataset, optional
        A collated sweep over 1D runs with the dimension ``G``.
    time : int or float
        Output time of the 2D lengths (a position along ``time``, default the last, or a time).
    ax : matplotlib Axes, optional
    **select
        Values of dimensions of ``collated`` (e.g. ``phi_mean=0.4``); at most one dimension
        besides ``G``, ``realisation`` and ``time`` may keep several values.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ParameterError
        If ``collated`` is not a collated sweep over 2D runs with a dimension ``G``, ``one_d``
        not a collated sweep over 1D runs with a dimension ``G``, a selection is not a value of
        its dataset or two dimensions besides ``G`` keep several values.
    """
    ds = _check_collated(collated, "pattern_length_2d")
    if one_d is not None:
        one_d = _check_one_d(one_d)
    ds = _select(ds, select, "collated")
    rest = [str(d) for d in ds.dims if d not in ("G", "realisation", "time") and ds.sizes[d] > 1]
    if len(rest) > 1:
        shown = " and ".join(f"{d} ({_values_text(ds[d].values)})" for d in rest)
        raise ParameterError(
            f"collated has the dimensions {shown} with several values: pattern_length_2d draws "
            "one curve against G per value of at most one other dimension; select one value of "
            f"the others, e.g. pattern_length_2d(collated, {rest[-1]}=...)"
        )
    by = rest[0] if rest else None
    ds = ds.squeeze([d for d in ds.dims if d not in ("G", "realisation", "time") and d != by])
    ds = ds.sortby("G")
    k = _time_position(ds, time)
    G = np.asarray(ds["G"], dtype=float)
    options = _stability_options(ds)
    tied = _tied(ds, "G")
    G_fine = np.geomspace(G[0], G[-1], 120) if G.size > 1 else G
    groups = [(None, ds)] if by is None else [(v, ds.isel({by: i})) for i, v in
                                             enumerate(ds[by].values.tolist())]
    from ..twod.analysis import MORPHOLOGIES, cell_sized

    uniform = MORPHOLOGIES.index("uniform")
    cell_drawn = False
    with mpl.rc_context(PAPER_STYLE):
        if ax is None:
            fig = Figure(figsize=(3.8, 3.0), layout="constrained")
            ax = fig.add_subplot()
        fig = ax.figure
        colours = [mpl.colormaps["viridis"](v) for v in np.linspace(0.0, 0.75, len(groups))] \
            if len(groups) > 1 else ["C0"]
        for (value, d), colour in zip(groups, colours):
            label = "2D" if by is None else f"2D, ${_symbol(by)} = {value:g}$"
            at_k = d.isel(time=k)
            mean, std = _mean_std(at_k, "peak_wavelength")
            arrested = (np.asarray(d["arrested_mean"], dtype=float) == 1.0) if "arrested_mean" in d \
                else np.zeros(G.size, bool)
            ok = np.isfinite(mean) & (mean > 0)
            if "morphology_mode" in d:  # a uniform field's spectrum peaks somewhere too: no length
                ok &= np.asarray(at_k["morphology_mode"].values) != uniform
            cell = cell_sized(at_k["domain_count_mean"], at_k["network_domain_count_mean"]) \
                if {"domain_count_mean", "network_domain_count_mean"} <= set(d) else np.zeros(G.size, bool)
            ax.errorbar(G[ok], mean[ok], yerr=std[ok], fmt="none", ecolor=colour, capsize=2,
                        elinewidth=0.8)
            labelled = False
            for filled in (True, False):  # filled: arrested; one labelled line per group
                use = ok & (arrested == filled) & ~cell
                if not use.any():
                    continue
                ax.plot(G[use], mean[use], ls="none", marker="o", ms=4, color=colour,
                        markerfacecolor=colour if filled else "white",
                        label=None if labelled else label)
                labelled = True
            if (ok & cell).any():  # the cell's length, not the pattern's
                ax.plot(G[ok & cell], mean[ok & cell], ls="none", marker="^", ms=4.5, color=colour,
                        markerfacecolor="white", label=None if labelled else label)
                cell_drawn = True
            point = _point_values(d)
            params = {k_: v for k_, v in point.items() if k_ not in tied}
            stiff = {name: G_fine for name in tied}
            k_star, s_max = fastest_mode({**params, **stiff}, **options)
            k_star, s_max = np.broadcast_to(k_star, G_fine.shape), np.broadcast_to(s_max, G_fine.shape)
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = np.where((s_max > 0) & (k_star > 0), 2 * np.pi / k_star, np.nan)
            ax.plot(G_fine, lam, ls="--", color=colour, lw=1.0,
                    label=r"$2\pi/k_*$ (2D linear)" if len(groups) == 1 else None)
            if one_d is not None:
                sel = _one_d_at(one_d, point)
                if sel is not None:
                    from .paper import lpatt_table

                    table = lpatt_table(sel)
                    g1 = np.asarray(table["G"], float)
                    m1 = np.asarray(table["L_patt_mean"], float)
                    s1 = np.asarray(table["L_patt_std"], float)
                    good = np.isfinite(m1) & (m1 > 0)
                    grey = "0.45" if len(groups) == 1 else colour
                    ax.errorbar(g1[good], m1[good], yerr=s1[good], fmt="none", ecolor=grey,
                                capsize=2, elinewidth=0.8)
                    ax.plot(g1[good], m1[good], ls="none", marker="s", ms=3.5, color=grey,
                            markerfacecolor="none",
                            label="1D" if by is None else f"1D, ${_symbol(by)} = {value:g}$")
        if len(groups) > 1:
            ax.plot([], [], ls="--", color="0.3", lw=1.0, label=r"$2\pi/k_*$ (2D linear)")
        if cell_drawn:
            ax.plot([], [], ls="none", marker="^", ms=4.5, color="0.3", markerfacecolor="white",
                    label="one domain per phase (the cell's size)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(r"stiffness $\mathcal{G} = \mathcal{K}$" if "K" in tied else r"stiffness $\mathcal{G}$")
        ax.set_ylabel(r"pattern length $L_\mathrm{patt}$")
        values = _point_values(ds)
        parts = [rf"${_symbol(n)} = {values[n]:g}$" for n in ("phi_mean", "chi", "ell")
                 if n in values and n != by]
        ax.set_title(", ".join(parts + [rf"$t = {float(ds['time'][k]):g}$"]), loc="left")
        ax.legend(frameon=False)
    return fig


def _symbol(name: str) -> str:
    return {"phi_mean": r"\bar\phi", "chi": r"\chi", "ell": r"\ell", "G": r"\mathcal{G}",
            "K": r"\mathcal{K}"}.get(name, name)
