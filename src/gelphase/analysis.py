"""Observables of a phase-separating gel: droplets, structure factor and coarsening arrest.

A simulation stores the network volume fraction ``phi(time, x)`` on a uniform periodic grid
``x_i = i dx``, ``i = 0 .. N-1``, of length ``L = N dx``. This module turns such profiles into the
quantities the paper reports (Paulin, Qiang & Zwicker 2025, sections 4-5):

Droplets
    A *droplet* is a phase-separated domain of the network-poor phase, not a fluctuation. Its
    interfaces lie where ``phi`` crosses a ``threshold`` between the two coexisting phases
    (default: the mean network fraction ``phi_mean``), and it must be *deep*: somewhere inside it
    ``phi < threshold - depth``. Symmetrically, two droplets are separate only if the continuous
    (network-rich) phase between them rises to ``phi >= threshold + depth``. Operationally this is
    a hysteresis (a Schmitt trigger) along the periodic grid: a deep point switches *into* a
    droplet, a point with ``phi >= threshold + depth`` switches *out*, points in between keep the
    current state; each droplet then extends to its outermost threshold crossings (from the first
    point below the threshold after the last point of the continuous phase to the last point below
    it before the next one). Consequences: a noisy uniform state has no droplet; a shallow dip
    (minimum above ``threshold - depth``) is not a droplet; noise that pokes above the threshold
    inside a droplet, or a small sub-run next to its interface, does not split it; a droplet that
    crosses ``x = 0 = L`` is one droplet. A profile without a deep point, or without a point
    ``phi >= threshold + depth`` (e.g. entirely below the threshold: no interface) has **no
    droplet**.

    The default ``depth`` is :data:`DROPLET_DEPTH` = 0.05 in volume fraction. It must be large
    against fluctuations and small against the contrast of phase-separated domains. Initial noise
    is 1e-3 by default (0.05 is 50 standard deviations; 5 for noise 1e-2, whose largest excursion
    over 10^4 grid points is ~4 standard deviations), and linear growth smooths it before the
    amplitude rises. The coexisting phases lie much further from ``phi_mean``: in simulations at
    the paper's ``phi_mean = 0.4`` (``chi = 2.5`` and 3, ``ell = 0`` and 2, ``G = K = 0 .. 0.3``,
    both flux forms) the network-poor phase lies 0.16 - 0.33 below ``phi_mean`` (closest:
    ``chi = 2.5``, ``ell = 2``, ``G = K = 0.1``, droplets at 0.24) and the network-rich phase 0.23 - 0.53
    above it, so 0.05 is at most a third of the way to either phase (docs/model.md, section 8). A
    growing pattern is counted from the time its amplitude reaches ``depth``, i.e. from the onset
    of phase separation, and a dissolving droplet stops counting shortly before it vanishes. The
    depth is fixed, not a fraction of the binodal gap, because it must apply to profiles without
    their model parameters (the simulator's online diagnostics); close to a critical point, where
    the gap itself shrinks towards ``depth``, choose a smaller one. ``depth=0`` restores the plain
    criterion: every maximal run with ``phi < threshold``. A point with ``phi == threshold`` counts
    as outside.

Droplet size
    The length of a droplet in the lab (Eulerian) frame. Each of its two interfaces is located
    by linear interpolation of ``phi`` between the last point outside and the first point inside,
    so a droplet made of points ``i .. j`` has size ``(j - i) dx + a + b`` with ``a, b`` in
    ``(0, dx]`` the sub-grid distances to the threshold crossings. Sizes then vary continuously
    with the data instead of jumping in steps of ``dx``; for a smooth interface the error is of
    order ``dx^3 / w^2`` (interface width ``w``). The number of grid points is reported too.

Pattern length
    ``L_patt = L / droplet_count``: the mean spacing of droplets; NaN when there is no droplet.

Structure factor
    ``S(q_n) = |sum_j (phi_j - <phi>) exp(-i q_n x_j)|^2 / N`` at ``q_n = 2 pi n / L``,
    ``n = 0 .. N // 2``. With this normalisation uncorrelated noise of variance ``v`` has
    ``<S> = v`` at every ``q``, and a sinusoid of amplitude ``A`` with an integer number of periods
    gives a single peak of height ``N A^2 / 4``. ``S(0) = 0`` by construction and is never taken
    as the peak.

Arrest of coarsening
    The earliest output time from which the droplet count keeps its final value to the end of
    the run; a run whose count still changed over its last output interval is not arrested.

Every function accepts plain numpy arrays, a single profile of shape ``(N,)`` or a history of
shape ``(T, N)`` (the last axis is space), and is vectorised over the leading axes;
:func:`analyse` applies them to a simulation's :class:`xarray.Dataset`.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DROPLET_DEPTH",
    "Droplet",
    "droplet_mask",
    "find_droplets",
    "droplet_count",
    "droplet_sizes",
    "total_droplet_size",
    "mean_droplet_size",
    "pattern_length",
    "structure_factor",
    "peak_wavenumber",
    "peak_wavelength",
    "arrest_time",
    "final_intervals",
    "is_arrested",
    "coarsening_exponent",
    "default_threshold",
    "grid_spacing",
    "domain_length",
    "analyse",
]

PeakRefinement = Literal["parabolic", "sinc", "none"]

#: Default minimum depth of a droplet below the threshold, and height of the continuous phase
#: above it (volume fraction); see the module notes.
DROPLET_DEPTH = 0.05


# --------------------------------------------------------------------------- helpers
def _profiles(phi: ArrayLike) -> NDArray[np.float64]:
    """``phi`` as a float array with at least one dimension (space is the last axis)."""
    phi = np.asarray(phi, dtype=float)
    if phi.ndim == 0:
        raise ValueError("phi must have at least one (spatial) dimension, got a scalar")
    if phi.shape[-1] < 2:
        raise ValueError(f"phi needs at least 2 grid points along its last axis, got {phi.shape[-1]}")
    return phi


def _thresholds(phi: NDArray[np.float64], threshold: ArrayLike | None) -> NDArray[np.float64]:
    """Threshold broadcast against ``phi``; ``None`` means each profile's own spatial mean."""
    if threshold is None:
        return phi.mean(axis=-1, keepdims=True)
    threshold = np.asarray(threshold, dtype=float)
    if threshold.ndim == 0:
        return threshold
    # one threshold per profile: shape phi.shape[:-1]
    return np.broadcast_to(threshold, phi.shape[:-1])[..., np.newaxis]


def _check_depth(depth: float) -> float:
    depth = float(depth)
    if not (np.isfinite(depth) and depth >= 0.0):
        raise ValueError(f"depth = {depth} must be a finite number >= 0")
    return depth


def _previous_index(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Index of the nearest True at or before each point, periodically (unwrapped: may be < 0).

    Rows without any True get values below ``-N``; callers must exclude them.
    """
    n = mask.shape[-1]
    index = np.where(mask, np.arange(n), -1)
    previous = np.maximum.accumulate(index, axis=-1)
    last = previous[..., -1:]  # last True of the row, -1 if none
    return np.where(previous >= 0, previous, last - n)


def _next_index(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Index of the nearest True at or after each point, periodically (unwrapped: may be >= N).

    Rows without any True get values of ``3 N`` and more; callers must exclude them.
    """
    n = mask.shape[-1]
    index = np.where(mask, np.arange(n), 2 * n)
    following = np.minimum.accumulate(index[..., ::-1], axis=-1)[..., ::-1]
    first = following[..., :1]  # first True of the row, 2N if none
    return np.where(following < 2 * n, following, first + n)


def _lookup(values: NDArray, index: NDArray[np.int64]) -> NDArray:
    """``values[..., index % N]`` row by row."""
    return np.take_along_axis(values, index % values.shape[-1], axis=-1)


def _droplet_mask(
    phi: NDArray[np.float64], thr: NDArray[np.float64], depth: float
) -> NDArray[np.bool_]:
    """Points inside a droplet (phase-separated domain, see the module notes), periodic.

    Hysteresis: a point with ``phi < thr - depth`` is *deep* (certainly inside), one with
    ``phi >= thr + depth`` is *high* (certainly outside). Along the periodic grid the droplets
    are the stretches from a deep point to the next high point; each is bounded by its outermost
    threshold crossings: it starts at the first point with ``phi < thr`` after the last high
    point before its first deep point, and ends at the last point with ``phi < thr`` before the
    next high point. Points in
    the band ``thr - depth <= phi < thr + depth`` between two deep points (noise inside a
    droplet) belong to it, those between two high points (shallow dips in the continuous phase)
    do not. A row without a deep or without a high point has no droplet. For ``depth = 0`` this
    is exactly ``phi < thr``.
    """
    below = phi < thr
    if depth == 0.0:  # every point is decisive: the droplets are the runs below the threshold
        return below & below.any(axis=-1, keepdims=True) & ~below.all(axis=-1, keepdims=True)
    deep = phi < thr - depth
    high = phi >= thr + depth
    decisive = deep | high
    previous = _previous_index(decisive)
    following = _next_index(decisive)
    came_from_inside = _lookup(deep, previous)
    goes_inside = _lookup(deep, following)
    here = np.arange(phi.shape[-1])
    # unwrapped indices of the first point < thr at or after the previous decisive point and of
    # the last point < thr at or before the next one: the outermost threshold crossings
    n = phi.shape[-1]
    first_below = _lookup(_next_index(below), previous) + (previous - previous % n)
    last_below = _lookup(_previous_index(below), following) + (following - following % n)
    entering = ~came_from_inside & goes_inside & (here >= first_below)
    leaving = came_from_inside & ~goes_inside & (here <= last_below)
    inside = (came_from_inside & goes_inside) | entering | leaving
    has_both = deep.any(axis=-1, keepdims=True) & high.any(axis=-1, keepdims=True)
    return inside & has_both


def _interfaces(
    phi: NDArray[np.float64], threshold: ArrayLike | None, depth: float = 0.0
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
    """Inside mask, left/right interface masks and the sub-grid distances (in units of dx).

    ``inside`` is :func:`_droplet_mask`. ``left[..., i]`` marks the first point of a droplet
    (``i`` inside, ``i-1`` outside); ``right[..., j]`` the last one (``j`` inside, ``j+1``
    outside). At both, ``phi`` crosses the threshold: ``phi_{i-1} >= thr > phi_i`` and
    ``phi_j < thr <= phi_{j+1}``. ``a[..., i]`` is the distance, in grid spacings, from ``x_i``
    back to the threshold crossing between ``x_{i-1}`` and ``x_i``; ``b[..., j]`` the distance
    from ``x_j`` forward to the crossing between ``x_j`` and ``x_{j+1}``. Both lie in (0, 1] and
    are 0 away from interfaces.
    """
    thr = _thresholds(phi, threshold)
    inside = _droplet_mask(phi, thr, _check_depth(depth))
    previous = np.roll(phi, 1, axis=-1)
    following = np.roll(phi, -1, axis=-1)
    left = inside & ~np.roll(inside, 1, axis=-1)
    right = inside & ~np.roll(inside, -1, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(left, (thr - phi) / (previous - phi), 0.0)
        b = np.where(right, (thr - phi) / (following - phi), 0.0)
    return inside, left, right, a, b


def _droplet_statistics(
    phi: NDArray[np.float64],
    dx: float,
    threshold: ArrayLike | None,
    interpolate: bool = True,
    depth: float = DROPLET_DEPTH,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Droplet count and summed droplet length of each profile, from one pass."""
    inside, left, _, a, b = _interfaces(phi, threshold, depth)
    count = left.sum(axis=-1)
    n_inside = np.where(count > 0, inside.sum(axis=-1), 0)
    if interpolate:
        total = (n_inside - count + a.sum(axis=-1) + b.sum(axis=-1)) * dx
    else:
        total = n_inside * dx
    return count, total


class Droplet(NamedTuple):
    """One droplet of a periodic profile (see :func:`find_droplets`).

    Attributes
    ----------
    start, end : int
        Indices of its first and last grid point (inclusive). ``end < start`` for a droplet that
        wraps around ``x = 0 = L``.
    n_points : int
        Number of grid points inside the droplet.
    size : float
        Lab-frame length between the two interpolated threshold crossings.
    left, right : float
        Positions of the left and right interfaces (threshold crossings), in ``[0, L)``.
    center : float
        Midpoint between the two interfaces, in ``[0, L)``.
    """

    start: int
    end: int
    n_points: int
    size: float
    left: float
    right: float
    center: float


# --------------------------------------------------------------------------- droplets
def droplet_mask(
    phi: ArrayLike, threshold: ArrayLike | None = None, *, depth: float = DROPLET_DEPTH
) -> NDArray[np.bool_]:
    """Grid points that lie inside a droplet (vectorised over all but the last axis).

    Parameters
    ----------
    phi : array_like, shape (..., N)
        Periodic profile(s); the last axis is space.
    threshold : float or array_like of shape phi.shape[:-1], optional
        Level of the interfaces; default: each profile's spatial mean.
    depth : float
        Minimum droplet depth, see :func:`droplet_count`.

    Returns
    -------
    ndarray of bool, shape phi.shape
        True inside a droplet. Besides the points below the threshold this includes noise inside
        a droplet that rises above the threshold by less than ``depth``; it excludes shallow
        dips. With ``depth=0`` it is ``phi < threshold`` (unless that holds everywhere).
    """
    phi = _profiles(phi)
    return _interfaces(phi, threshold, depth)[0]


def find_droplets(
    phi: ArrayLike, dx: float, threshold: float | None = None, *, depth: float = DROPLET_DEPTH
) -> list[Droplet]:
    """All droplets of one periodic profile, ordered by their first grid point.

    Parameters
    ----------
    phi : array_like, shape (N,)
        Network volume fraction at ``x_i = i dx`` on a periodic domain of length ``L = N dx``.
    dx : float
        Grid spacing.
    threshold : float, optional
        Level between the two phases at which the interfaces lie. Default: the spatial mean of
        ``phi`` (which equals ``phi_mean`` for a mass-conserving run).
    depth : float
        A droplet must reach ``phi < threshold - depth``, and the continuous phase between two
        droplets ``phi >= threshold + depth`` (default :data:`DROPLET_DEPTH`); see the module
        notes. ``depth=0`` gives every run with ``phi < threshold``.

    Returns
    -------
    list of Droplet
        Empty when ``phi`` has no droplet (in particular when it lies within ``depth`` of the
        threshold, or entirely above or below it). A droplet wrapping around ``x = 0 = L``
        appears once, with ``end < start``.
    """
    phi = _profiles(phi)
    if phi.ndim != 1:
        raise ValueError(f"find_droplets takes one profile of shape (N,), got shape {phi.shape}")
    n = phi.size
    length = n * dx
    _, left, right, a, b = _interfaces(phi, threshold, depth)
    starts = np.flatnonzero(left)
    ends = np.flatnonzero(right)
    if starts.size == 0:
        return []
    if ends[0] < starts[0]:  # the first end closes the droplet that wraps around x = 0
        ends = np.roll(ends, -1)
    n_points = (ends - starts) % n + 1
    sizes = (n_points - 1 + a[starts] + b[ends]) * dx
    lefts = np.mod(starts * dx - a[starts] * dx, length)
    rights = np.mod(ends * dx + b[ends] * dx, length)
    centers = np.mod(lefts + 0.5 * sizes, length)
    return [
        Droplet(int(s), int(e), int(k), float(r), float(xl), float(xr), float(xc))
        for s, e, k, r, xl, xr, xc in zip(starts, ends, n_points, sizes, lefts, rights, centers)
    ]


def droplet_count(
    phi: ArrayLike, threshold: ArrayLike | None = None, *, depth: float = DROPLET_DEPTH
) -> NDArray[np.int64]:
    """Number of droplets of each profile (vectorised over all but the last axis).

    Parameters
    ----------
    phi : array_like, shape (..., N)
        Periodic profile(s); the last axis is space.
    threshold : float or array_like of shape phi.shape[:-1], optional
        Level of the interfaces; default: each profile's spatial mean.
    depth : float
        Minimum depth of a droplet below the threshold (and height of the continuous phase above
        it); default :data:`DROPLET_DEPTH`, see the module notes.

    Returns
    -------
    ndarray of int, shape phi.shape[:-1]
        0 for a profile without a phase-separated domain: within ``depth`` of the threshold
        (noise), or entirely above or entirely below it.
    """
    phi = _profiles(phi)
    _, left, _, _, _ = _interfaces(phi, threshold, depth)
    return left.sum(axis=-1)


def droplet_sizes(
    phi: ArrayLike,
    dx: float,
    threshold: ArrayLike | None = None,
    interpolate: bool = True,
    *,
    depth: float = DROPLET_DEPTH,
) -> NDArray[np.float64] | list[NDArray[np.float64]]:
    """Lab-frame sizes of the droplets of a profile, or of each profile of a history.

    Parameters
    ----------
    phi : array_like, shape (N,) or (T, N)
        Periodic profile(s).
    dx : float
        Grid spacing.
    threshold : float or array_like of shape (T,), optional
        Default: each profile's spatial mean.
    interpolate : bool
        True (default): distance between the interpolated threshold crossings. False: number of
        grid points times ``dx``.
    depth : float
        Minimum droplet depth, see :func:`droplet_count`.

    Returns
    -------
    ndarray or list of ndarray
        For one profile, the sizes ordered by first grid point; for a history, one such array per
        time (their lengths differ).
    """
    phi = _profiles(phi)
    if phi.ndim == 1:
        return np.array(
            [
                d.size if interpolate else d.n_points * dx
                for d in find_droplets(phi, dx, threshold, depth=depth)
            ]
        )
    if phi.ndim != 2:
        raise ValueError(f"droplet_sizes takes shape (N,) or (T, N), got {phi.shape}")
    thr = [None] * phi.shape[0] if threshold is None else np.broadcast_to(
        np.asarray(threshold, dtype=float), phi.shape[:1]
    )
    return [
        droplet_sizes(row, dx, t, interpolate, depth=depth)  # type: ignore[misc]
        for row, t in zip(phi, thr)
    ]


def total_droplet_size(
    phi: ArrayLike,
    dx: float,
    threshold: ArrayLike | None = None,
    interpolate: bool = True,
    *,
    depth: float = DROPLET_DEPTH,
) -> NDArray[np.float64]:
    """Summed lab-frame length of all droplets of each profile (vectorised).

    With ``interpolate=True`` it equals the sum of :func:`droplet_sizes`; it is 0 when there is no
    droplet (including a profile entirely below the threshold).

    Parameters
    ----------
    phi : array_like, shape (..., N)
    dx : float
    threshold : float or array_like of shape phi.shape[:-1], optional
    interpolate : bool
    depth : float
        Minimum droplet depth, see :func:`droplet_count`.

    Returns
    -------
    ndarray, shape phi.shape[:-1]
    """
    return _droplet_statistics(_profiles(phi), dx, threshold, interpolate, depth)[1]


def mean_droplet_size(
    phi: ArrayLike,
    dx: float,
    threshold: ArrayLike | None = None,
    interpolate: bool = True,
    *,
    depth: float = DROPLET_DEPTH,
) -> NDArray[np.float64]:
    """Mean lab-frame droplet size R of each profile (vectorised); NaN where there is no droplet.

    Parameters
    ----------
    phi : array_like, shape (..., N)
    dx : float
    threshold : float or array_like of shape phi.shape[:-1], optional
        Default: each profile's spatial mean.
    interpolate : bool
        Interpolated interface positions (default) or whole grid cells.
    depth : float
        Minimum droplet depth, see :func:`droplet_count`.

    Returns
    -------
    ndarray, shape phi.shape[:-1]
    """
    count, total = _droplet_statistics(_profiles(phi), dx, threshold, interpolate, depth)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def pattern_length(count: ArrayLike, L: float) -> NDArray[np.float64]:
    """Pattern length ``L_patt = L / droplet_count``; NaN where the count is 0.

    Parameters
    ----------
    count : array_like
        Droplet counts (integers, or ensemble means).
    L : float
        Domain length.

    Returns
    -------
    ndarray, same shape as ``count``
    """
    count = np.asarray(count, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(count > 0, L / np.where(count > 0, count, 1.0), np.nan)


# --------------------------------------------------------------------------- structure factor
def structure_factor(phi: ArrayLike, dx: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Structure factor ``S(q) = |FFT(phi - <phi>)|^2 / N`` of periodic profile(s).

    Parameters
    ----------
    phi : array_like, shape (..., N)
        Periodic profile(s), the last axis is space.
    dx : float
        Grid spacing.

    Returns
    -------
    q : ndarray, shape (N // 2 + 1,)
        Wavenumbers ``2 pi n / L``, ``n = 0 .. N // 2``.
    S : ndarray, shape (..., N // 2 + 1)
        Structure factor; ``S[..., 0] = 0``. Uncorrelated noise of variance ``v`` has ``<S> = v``.
    """
    phi = _profiles(phi)
    n = phi.shape[-1]
    amplitude = np.fft.rfft(phi - phi.mean(axis=-1, keepdims=True), axis=-1)
    S = (amplitude.real**2 + amplitude.imag**2) / n
    S[..., 0] = 0.0
    q = 2.0 * np.pi * np.fft.rfftfreq(n, d=dx)
    return q, S


def _peak_mode(S: NDArray[np.float64], refine: PeakRefinement) -> NDArray[np.float64]:
    """Fractional mode number of the maximum of S over n >= 1 (NaN where S vanishes)."""
    n_modes = S.shape[-1]
    n = np.argmax(S[..., 1:], axis=-1)[..., np.newaxis] + 1
    centre = np.take_along_axis(S, n, axis=-1)[..., 0]
    mode = n[..., 0].astype(float)
    if refine != "none" and n_modes > 3:
        # neighbours; refinement is skipped at n = 1 (S(0) = 0 is artificial) and at the last mode
        inner = (n[..., 0] > 1) & (n[..., 0] < n_modes - 1)
        lo = np.take_along_axis(S, np.clip(n - 1, 0, n_modes - 1), axis=-1)[..., 0]
        hi = np.take_along_axis(S, np.clip(n + 1, 0, n_modes - 1), axis=-1)[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            if refine == "parabolic":
                curvature = lo - 2.0 * centre + hi
                shift = np.where(curvature < 0, 0.5 * (lo - hi) / curvature, 0.0)
            elif refine == "sinc":
                # |FFT| of a sinusoid falls off as |sin(pi d)/(pi d)|: the ratio r of the larger
                # neighbour's magnitude to the peak's gives the offset r / (1 + r) exactly
                bigger = np.maximum(lo, hi)
                r = np.sqrt(bigger / centre)
                shift = np.where(hi >= lo, 1.0, -1.0) * r / (1.0 + r)
            else:
                raise ValueError(f"refine = {refine!r}: choose 'parabolic', 'sinc' or 'none'")
        shift = np.where(inner & np.isfinite(shift), np.clip(shift, -0.5, 0.5), 0.0)
        mode = mode + shift
    elif refine not in ("parabolic", "sinc", "none"):
        raise ValueError(f"refine = {refine!r}: choose 'parabolic', 'sinc' or 'none'")
    return np.where(centre > 0, mode, np.nan)


def peak_wavenumber(
    phi: ArrayLike, dx: float, refine: PeakRefinement = "parabolic"
) -> NDArray[np.float64]:
    """Wavenumber q* of the maximum of the structure factor (q = 0 excluded), vectorised.

    Parameters
    ----------
    phi : array_like, shape (..., N)
        Periodic profile(s).
    dx : float
        Grid spacing.
    refine : {"parabolic", "sinc", "none"}
        Sub-bin refinement of the peak position from the two neighbouring modes (never by more
        than half a bin, and not at the first or last mode):

        - ``"parabolic"`` (default): vertex of the parabola through ``S`` at the three modes;
          accurate for broad peaks spanning several modes, as produced by coarsening droplet
          patterns, but biased towards the central mode for a single sharp line.
        - ``"sinc"``: the ratio ``r`` of the neighbouring to the central ``|FFT|`` gives the
          offset ``r / (1 + r)``, exact for one sinusoid whose number of periods over ``L`` is not
          an integer (spectral leakage); error of order ``1/m`` bins for ``m`` periods, from the
          mirror line at ``-q``.
        - ``"none"``: the mode number itself.

        A sinusoid with an integer number of periods is found exactly by all three.

    Returns
    -------
    ndarray, shape phi.shape[:-1]
        ``2 pi n* / L`` with fractional mode number ``n*``; NaN for a spatially uniform profile.
    """
    phi = _profiles(phi)
    _, S = structure_factor(phi, dx)
    uniform = np.ptp(phi, axis=-1) == 0
    mode = _peak_mode(S, refine)
    return np.where(uniform, np.nan, 2.0 * np.pi * mode / (phi.shape[-1] * dx))


def peak_wavelength(
    phi: ArrayLike, dx: float, refine: PeakRefinement = "parabolic"
) -> NDArray[np.float64]:
    """Wavelength ``2 pi / q*`` of the structure-factor peak; see :func:`peak_wavenumber`.

    Returns
    -------
    ndarray, shape phi.shape[:-1]
        ``L / n*``; NaN for a spatially uniform profile.
    """
    return 2.0 * np.pi / peak_wavenumber(phi, dx, refine)


# --------------------------------------------------------------------------- arrest
def arrest_time(
    times: ArrayLike,
    counts: ArrayLike,
    *,
    tolerance: float = 0.0,
    min_intervals: int = 1,
) -> NDArray[np.float64] | float:
    """Earliest output time from which the droplet count keeps its final value.

    The count series is arrested at ``times[k]`` for the smallest ``k`` with
    ``|counts[k:] - counts[-1]| <= tolerance``, provided at least ``min_intervals`` output
    intervals follow ``times[k]``; otherwise (in particular when the count changed over the last
    output interval) the run is not arrested and the result is NaN. A series that never changes
    is arrested from ``times[0]``.

    Parameters
    ----------
    times : array_like, shape (T,)
        Output times, increasing.
    counts : array_like, shape (..., T)
        Droplet count series (integers, or ensemble means with a ``tolerance``); several series
        along leading axes are treated independently. NaN entries count as changes.
    tolerance : float
        Largest deviation from the final count that is not a change (default 0: exact).
    min_intervals : int
        Number of unchanged output intervals needed at the end of the run (default 1).

    Returns
    -------
    float or ndarray of shape counts.shape[:-1]
    """
    times = np.asarray(times, dtype=float)
    counts = np.asarray(counts, dtype=float)
    if counts.shape[-1:] != times.shape or times.ndim != 1:
        raise ValueError(
            f"counts (shape {counts.shape}) must have the length of times (shape {times.shape}) "
            "along its last axis"
        )
    if min_intervals < 1:
        raise ValueError(f"min_intervals = {min_intervals} must be >= 1")
    n = times.size
    changed = ~(np.abs(counts - counts[..., -1:]) <= tolerance)
    # index of the last changed entry, -1 if none
    last_changed = n - 1 - np.argmax(changed[..., ::-1], axis=-1)
    last_changed = np.where(changed.any(axis=-1), last_changed, -1)
    first_steady = last_changed + 1
    arrested = (n - 1 - first_steady) >= min_intervals
    result = np.where(arrested, times[np.clip(first_steady, 0, n - 1)], np.nan)
    return float(result) if result.ndim == 0 else result


def final_intervals(times: ArrayLike, decades: float = 1.0) -> int:
    """Number of output intervals in the last ``decades`` decades of a run's output times.

    The intervals from the last output time at or before ``times[-1] / 10**decades`` to the
    last one (all of them when the run is shorter; at least 1). As ``min_intervals`` of
    :func:`arrest_time` it makes a count arrested only if it did not change over that stretch,
    so that a slowly coarsening run that happened not to lose a domain over its last output
    interval is not called arrested.

    Parameters
    ----------
    times : array_like, shape (T,)
        Output times, increasing, ``T >= 2``.
    decades : float
        Length of the final stretch in decades of time (default 1), > 0.

    Returns
    -------
    int
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size < 2:
        raise ValueError(f"times (shape {times.shape}) must be a series of at least 2 output times")
    if not (math.isfinite(decades) and decades > 0):
        raise ValueError(f"decades = {decades} is out of range: it must be > 0")
    start = times[-1] / 10.0**decades
    i0 = max(0, int(np.searchsorted(times, start * (1 + 1e-9), side="right")) - 1)
    return max(1, times.size - 1 - i0)


def is_arrested(
    times: ArrayLike, counts: ArrayLike, *, tolerance: float = 0.0, min_intervals: int = 1
) -> NDArray[np.bool_] | bool:
    """True where :func:`arrest_time` finds an arrest (same parameters)."""
    t = np.isfinite(arrest_time(times, counts, tolerance=tolerance, min_intervals=min_intervals))
    return bool(t) if np.ndim(t) == 0 else t


def coarsening_exponent(
    times: ArrayLike,
    values: ArrayLike,
    t_min: float | None = None,
    t_max: float | None = None,
) -> float:
    """Exponent alpha of a power law ``values ~ times^alpha`` by least squares in log-log.

    Only points with ``t_min <= t <= t_max`` (bounds optional) and positive finite ``t`` and
    ``values`` are used; e.g. ``alpha`` of the mean droplet size R(t), or minus that of the count.

    Parameters
    ----------
    times, values : array_like, shape (T,)
    t_min, t_max : float, optional

    Returns
    -------
    float
        NaN with fewer than two usable points.
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    use = np.isfinite(t) & np.isfinite(v) & (t > 0) & (v > 0)
    if t_min is not None:
        use &= t >= t_min
    if t_max is not None:
        use &= t <= t_max
    if np.count_nonzero(use) < 2 or np.ptp(t[use]) == 0:
        return float("nan")
    slope, _ = np.polyfit(np.log(t[use]), np.log(v[use]), 1)
    return float(slope)


# --------------------------------------------------------------------------- datasets
def grid_spacing(ds: xr.Dataset) -> float:
    """Grid spacing of a run: attribute ``dx``, else the spacing of coordinate ``x``."""
    if "dx" in ds.attrs:
        return float(ds.attrs["dx"])
    x = np.asarray(ds["x"], dtype=float)
    if x.size < 2:
        raise ValueError("cannot infer dx: no 'dx' attribute and fewer than two x points")
    return float(x[1] - x[0])


def domain_length(ds: xr.Dataset) -> float:
    """Domain length of a run: attribute ``L``, else ``N dx``."""
    if "L" in ds.attrs:
        return float(ds.attrs["L"])
    return ds.sizes["x"] * grid_spacing(ds)


def default_threshold(ds: xr.Dataset) -> float | NDArray[np.float64]:
    """Droplet threshold of a run: attribute ``phi_mean``, else the spatial mean at each time."""
    if "phi_mean" in ds.attrs:
        return float(ds.attrs["phi_mean"])
    return np.asarray(ds["phi"].mean("x"), dtype=float)


def analyse(
    ds: xr.Dataset,
    threshold: float | None = None,
    refine: PeakRefinement = "parabolic",
    *,
    depth: float = DROPLET_DEPTH,
) -> xr.Dataset:
    """Observables of a simulation at every output time.

    Parameters
    ----------
    ds : xarray.Dataset
        A run: ``phi(time, x)`` on the periodic grid, attributes ``L``, ``dx`` and the model
        parameters (``dx`` and ``L`` are inferred from ``x`` when missing).
    threshold : float, optional
        Droplet threshold; default ``ds.attrs["phi_mean"]`` (else the spatial mean of ``phi``).
    refine : {"parabolic", "sinc", "none"}
        Refinement of the structure-factor peak, see :func:`peak_wavenumber`.
    depth : float
        Minimum droplet depth, see :func:`droplet_count` (default :data:`DROPLET_DEPTH`).

    Returns
    -------
    xarray.Dataset
        On dimension ``time``: ``droplet_count`` (int), ``mean_droplet_size`` (R, lab frame, NaN
        without droplets), ``pattern_length`` (L / count, NaN without droplets),
        ``peak_wavenumber`` and ``peak_wavelength`` (structure factor, NaN for a uniform
        profile), and ``free_energy`` and ``mass`` copied from ``ds`` when present. Attributes of
        ``ds`` are carried over, with ``threshold``, ``droplet_depth`` and ``peak_refinement``
        added.
    """
    phi_da = ds["phi"].transpose("time", "x")
    phi = np.asarray(phi_da.values, dtype=float)
    dx = grid_spacing(ds)
    L = domain_length(ds)
    thr = default_threshold(ds) if threshold is None else float(threshold)
    depth = _check_depth(depth)

    # blocks of output times bound the memory of the temporaries (~ 2e6 values per array)
    n_time = phi.shape[0]
    count = np.zeros(n_time, dtype=np.int64)
    total = np.zeros(n_time)
    q_peak = np.zeros(n_time)
    block = max(1, 2_000_000 // phi.shape[1])
    thr_rows = np.broadcast_to(np.asarray(thr, dtype=float), (n_time,))
    for start in range(0, n_time, block):
        rows = slice(start, start + block)
        count[rows], total[rows] = _droplet_statistics(phi[rows], dx, thr_rows[rows], True, depth)
        q_peak[rows] = peak_wavenumber(phi[rows], dx, refine)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean_size = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    out = xr.Dataset(
        {
            "droplet_count": ("time", count),
            "mean_droplet_size": ("time", mean_size),
            "pattern_length": ("time", pattern_length(count, L)),
            "peak_wavenumber": ("time", q_peak),
            "peak_wavelength": ("time", 2.0 * np.pi / q_peak),
        },
        coords={"time": ds["time"].values},
        attrs=dict(ds.attrs),
    )
    for name in ("free_energy", "mass"):
        if name in ds:
            out[name] = ds[name]
    descriptions = {
        "droplet_count": "number of droplets (phase-separated domains below the threshold)",
        "mean_droplet_size": "mean droplet length R in the lab frame (interpolated interfaces)",
        "pattern_length": "L / droplet_count",
        "peak_wavenumber": "wavenumber of the structure-factor maximum (q > 0)",
        "peak_wavelength": "2 pi / peak_wavenumber",
    }
    for name, text in descriptions.items():
        out[name].attrs["long_name"] = text
    out.attrs["threshold"] = float(thr) if np.ndim(thr) == 0 else "spatial mean of phi"
    out.attrs["droplet_depth"] = depth
    out.attrs["peak_refinement"] = refine
    return out
