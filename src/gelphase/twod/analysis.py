r"""Observables of 2D fields: domains, percolation, topology, structure factor and morphology.

A 2D run stores the network volume fraction ``phi(time, X, Y)`` on the periodic **reference**
grid :math:`X_{ij} = (i h_1, j h_2)`, ``i = 0 .. N1-1``, ``j = 0 .. N2-1``, of the cell
:math:`[0, L_1)\times[0, L_2)`; the network deforms as :math:`x = \bar F X + u`, with
:math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)` (:func:`~gelphase.twod.model.principal_stretches`).
This module turns such fields into the quantities of :mod:`gelphase.analysis` (the 1D analysis)
and into measures of the 2D pattern. Array axis ``-2`` is reference axis 1 (``X``), axis ``-1``
is reference axis 2 (``Y``).

Phases and threshold
    The *solvent-rich* phase is ``phi < threshold``, the *network-rich* phase
    ``phi >= threshold`` (a point at the threshold belongs to the network-rich phase, as in 1D).
    The default threshold of a field is the midpoint ``(min phi + max phi) / 2``
    (:func:`default_threshold`), the level half-way between the two coexisting phases; the 1D
    analysis uses the mean instead, which in 2D lies close to the majority phase when the phase
    areas are unequal.

Domains
    A *domain* of a phase is a connected component of its points on the periodic grid: the
    components of :func:`scipy.ndimage.label` (edge neighbours, ``connectivity=4``, or edge and
    corner neighbours, ``connectivity=8``) merged across the periodic edges with
    :func:`scipy.sparse.csgraph.connected_components` (:func:`label_periodic`). As in 1D, a domain
    must be phase separated, not a fluctuation: a solvent-rich domain must reach
    ``phi < threshold - depth`` somewhere and a network-rich domain ``phi >= threshold + depth``
    (default ``depth`` :data:`~gelphase.analysis.DROPLET_DEPTH` = 0.05). A component of either
    phase that is not that deep (noise at an interface, a shallow dip) is given to the other
    phase before the domains are labelled (:func:`phase_mask`), so the two phase masks stay
    complementary. A field without a point below ``threshold - depth`` or without one at or
    above ``threshold + depth`` is not phase separated and has no domain of either phase (for
    the default threshold: its range ``max phi - min phi`` is below ``2 depth``). ``depth=0``
    gives the plain components of ``phi < threshold`` and ``phi >= threshold``.

Areas and radii
    A grid point stands for the reference cell area :math:`h_1 h_2`. The reference area of a
    domain is its number of points times :math:`h_1 h_2`; its current (lab-frame) area is
    :math:`\sum J\, h_1 h_2` over its points with the local swelling :math:`J = \det F =
    \phi_0/\phi` (the incompressibility of the mixture, ``docs/model2d.md``). This uses ``phi``
    alone, is exact for the grid's cell areas, and sums to the lab cell area :math:`\bar J L_1 L_2`
    over the whole grid. The equivalent radius is :math:`\sqrt{A/\pi}`.

Percolation
    While merging the components across the periodic edges, each component of
    :func:`scipy.ndimage.label` gets an integer offset (in periods along each axis) that places it
    next to its neighbours in the unwrapped plane, along a spanning tree of the merge graph. An edge
    of the graph that closes a cycle with a non-zero sum of offsets connects the domain to its
    own periodic image shifted by that *winding* :math:`(w_1, w_2)`: the domain wraps around the
    cell. It percolates along axis ``a`` when one of its windings has :math:`w_a \ne 0`; a droplet
    cut by an edge has only zero windings and does not percolate; a diagonal stripe has the
    winding ``(1, 1)`` (or ``(1, -1)``) and percolates along both axes, but only in one
    direction: the *rank* of its windings is 1. A phase that wraps in two independent directions
    (rank 2) cuts the torus into discs, so the other phase cannot percolate at all (with
    ``connectivity=4`` for both); two phases that both percolate therefore wrap along one common
    direction.

Euler characteristic
    :math:`\chi = V - E + F` of the pixel complex of a phase on the torus (periodic neighbours):
    for ``connectivity=4`` the vertices are the points, the edges the pairs of edge neighbours and
    the faces the complete 2 x 2 blocks; for ``connectivity=8`` the points are closed squares,
    and vertices and edges are the grid corners and sides they touch. ``chi`` = (number of
    domains) - (number of holes) for domains that do not wrap: ``n`` discs give ``n``; an annulus
    that wraps around the torus (a stripe) gives 0, as does the whole torus.

Structure factor
    ``S(k) = |sum_j (phi_j - <phi>) exp(-i kappa . X_j)|^2 / (N1 N2)`` over the reference
    wavevectors :math:`\kappa = (2\pi m_1/L_1, 2\pi m_2/L_2)` (the 1D normalisation: noise of
    variance ``v`` has ``<S> = v``), expressed in the lab frame through the mean deformation:
    :math:`k = \bar F^{-T}\kappa = (\kappa_1/\mu_1, \kappa_2/\mu_2)`, so that a pattern of lab
    wavelength :math:`\lambda` peaks at :math:`|k| = 2\pi/\lambda` in either base state. The
    radial average bins the modes by :math:`|k|` in rings of width
    :math:`\Delta k = \min_a 2\pi/(\mu_a L_a)`; the characteristic length is
    :math:`2\pi/k_\mathrm{peak}` with :math:`k_\mathrm{peak}` the ``S``-weighted mean of
    :math:`|k|` over the modes of the ring where the radial average is largest (exact for a pattern
    made of wavevectors of one length, such as stripes or a hexagonal pattern that fit the cell).

Anisotropy
    The second-moment tensor :math:`Q = \sum_k k k^T S(k) / \sum_k S(k)` (lab frame; by Parseval
    :math:`Q \propto \langle \nabla\phi\,\nabla\phi^T\rangle` with gradients along the mean
    deformation). The ratio of its eigenvalues :math:`\lambda_+/\lambda_- \ge 1` is 1 for an
    isotropic pattern (hexagonal: exactly) and infinite for perfect stripes; the eigenvector of
    :math:`\lambda_+` is the dominant wavevector direction (normal to stripes). Modes on a Nyquist
    line (index ``N/2`` of an even axis) have no definite sign and are left out of :math:`Q`.

Morphology
    :func:`classify`, with the thresholds :data:`STRIPE_ANISOTROPY` and :data:`DROPLET_FILL`; see
    its docstring and ``docs/twod.md``.

:func:`analyse` applies the measurements to a 2D run at every output time, with the arrest of
coarsening detected by :func:`gelphase.analysis.arrest_time` on the domain count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph

from ..analysis import DROPLET_DEPTH, arrest_time, is_arrested
from ..parameters import ParameterError
from .model import principal_stretches
from .grid import grid_scale_fraction

__all__ = [
    "PHASES",
    "CONNECTIVITIES",
    "MORPHOLOGIES",
    "STRIPE_ANISOTROPY",
    "DROPLET_FILL",
    "PeriodicLabels",
    "Domain",
    "PhaseTopology",
    "Anisotropy",
    "Morphology",
    "default_threshold",
    "phase_mask",
    "label_periodic",
    "find_domains",
    "domain_count",
    "domain_areas",
    "domain_radii",
    "euler_characteristic",
    "phase_topology",
    "structure_factor",
    "radial_structure_factor",
    "peak_wavenumber",
    "peak_wavelength",
    "anisotropy",
    "classify",
    "cell_sized",
    "grid_spacings",
    "mean_stretches",
    "analyse",
]

#: the two phases: ``"solvent"`` (``phi < threshold``) and ``"network"`` (``phi >= threshold``)
PHASES: tuple[str, ...] = ("solvent", "network")
#: neighbourhoods of a grid point: 4 (edge neighbours) or 8 (edge and corner neighbours)
CONNECTIVITIES: tuple[int, ...] = (4, 8)
#: the morphologies of :func:`classify`; the position is the code stored by :func:`analyse`
MORPHOLOGIES: tuple[str, ...] = (
    "uniform", "droplets", "inverse droplets", "stripes", "bicontinuous",
)
#: smallest eigenvalue ratio of the structure-factor second-moment tensor of a stripe pattern
STRIPE_ANISOTROPY = 3.0
#: smallest area-weighted mean ellipse fill ratio of the isolated domains of droplets
DROPLET_FILL = 0.7

#: smallest number of grid points per axis
_MIN_POINTS = 3
_PHASE_TEXT = "choose 'solvent' (phi < threshold) or 'network' (phi >= threshold)"


# --------------------------------------------------------------------------- validation
def _fields(phi: ArrayLike, name: str = "phi") -> NDArray[np.float64]:
    """``phi`` as a float array of shape ``(..., N1, N2)``, finite, ``N1, N2 >= 3``."""
    try:
        arr = np.asarray(phi, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} is not an array of numbers") from None
    if arr.ndim < 2 or min(arr.shape[-2:]) < _MIN_POINTS:
        raise ParameterError(
            f"{name} has shape {arr.shape}: it must have two spatial axes, shape (..., N1, N2) "
            f"with N1, N2 >= {_MIN_POINTS}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ParameterError(
            f"{name} has {int(bad.sum())} non-finite value(s) (NaN or inf), the first at index "
            f"{first}: every value must be finite"
        )
    return arr


def _field(phi: ArrayLike, name: str = "phi") -> NDArray[np.float64]:
    """One field of shape ``(N1, N2)``."""
    arr = _fields(phi, name)
    if arr.ndim != 2:
        raise ParameterError(
            f"{name} has shape {arr.shape}: this function takes one field of shape (N1, N2)"
        )
    return arr


def _positive(name: str, value: Any, text: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not a number: {text}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"{name} = {value!r} is out of range: {text}")
    return v


def _pair(name: str, value: Any, text: str) -> tuple[float, float]:
    """A positive number or a pair of positive numbers, as a pair."""
    if np.ndim(value) == 0:
        v = _positive(name, value, text)
        return v, v
    values = list(np.asarray(value, dtype=object).ravel())
    if len(values) != 2:
        raise ParameterError(f"{name} = {value!r} is not a pair: {text}")
    try:
        return _positive(name, values[0], text), _positive(name, values[1], text)
    except ParameterError:
        raise ParameterError(f"{name} = {value!r} is out of range: {text}") from None


def _spacings(dx: Any) -> tuple[float, float]:
    return _pair("dx", dx, "give one grid spacing > 0 or a pair (dx1, dx2) of spacings > 0")


def _stretch_pair(stretches: Any) -> tuple[float, float]:
    return _pair(
        "stretches", stretches,
        "give the principal stretches (mu1, mu2) of the mean deformation Fbar, each finite and > 0",
    )


def _check_phi0(phi0: Any) -> float:
    v = _positive("phi0", phi0, "the relaxed network fraction must satisfy 0 < phi0 <= 1")
    if v > 1.0:
        raise ParameterError(
            f"phi0 = {phi0!r} is out of range: the relaxed network fraction must satisfy "
            "0 < phi0 <= 1"
        )
    return v


def _check_phase(phase: Any) -> str:
    if not isinstance(phase, str) or phase not in PHASES:
        raise ParameterError(f"phase = {phase!r} is not a phase: {_PHASE_TEXT}")
    return phase


def _check_connectivity(connectivity: Any) -> int:
    if isinstance(connectivity, bool) or connectivity not in CONNECTIVITIES:
        raise ParameterError(
            f"connectivity = {connectivity!r} is not valid: choose 4 (edge neighbours) or 8 "
            "(edge and corner neighbours)"
        )
    return int(connectivity)


def _check_depth(depth: Any) -> float:
    try:
        v = float(depth)
    except (TypeError, ValueError):
        raise ParameterError(
            f"depth = {depth!r} is not a number: it must be finite and >= 0"
        ) from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ParameterError(f"depth = {depth!r} is out of range: it must be finite and >= 0")
    return v


def _field_threshold(field: NDArray[np.float64], threshold: Any) -> float:
    """The threshold of one field: its midpoint, or ``threshold`` within ``[min, max]``."""
    lo, hi = float(field.min()), float(field.max())
    if threshold is None:
        return 0.5 * (lo + hi)
    try:
        thr = float(threshold)
    except (TypeError, ValueError):
        raise ParameterError(f"threshold = {threshold!r} is not a number") from None
    if not (math.isfinite(thr) and lo <= thr <= hi):
        raise ParameterError(
            f"threshold = {threshold!r} is out of range: it must lie within the range of phi, "
            f"[{lo:.6g}, {hi:.6g}]"
        )
    return thr


def _thresholds(phi: NDArray[np.float64], threshold: Any) -> list[Any]:
    """One threshold (or None) per field of a stack ``(..., N1, N2)``, flattened."""
    n = int(np.prod(phi.shape[:-2], dtype=int))
    if threshold is None:
        return [None] * n
    thr = np.asarray(threshold, dtype=object)
    try:
        thr = np.broadcast_to(thr, phi.shape[:-2])
    except ValueError:
        raise ParameterError(
            f"threshold has shape {thr.shape}: give one number or one per field, shape "
            f"{phi.shape[:-2]}"
        ) from None
    return list(thr.ravel())


# --------------------------------------------------------------------------- labelling
class PeriodicLabels(NamedTuple):
    """Connected components of a mask on the periodic grid (see :func:`label_periodic`).

    Attributes
    ----------
    labels : ndarray of int, shape (N1, N2)
        0 outside the mask, ``1 .. count`` on its components (ordered by their first point in
        row-major order).
    count : int
        Number of components.
    shift : ndarray of int, shape (2, N1, N2)
        Offsets in periods: point ``(i, j)`` of a component lies at ``(i + shift[0] N1,
        j + shift[1] N2)`` in the unwrapped plane, next to the other points of its component.
        Consistent along an axis the component does not percolate along; 0 outside the mask.
    windings : tuple of ndarray of int, shape (m, 2)
        Per component, the non-zero windings ``(w1, w2)`` of the cycles closed across the
        periodic edges (possibly repeated); empty for a component that does not wrap.
    """

    labels: NDArray[np.int64]
    count: int
    shift: NDArray[np.int64]
    windings: tuple[NDArray[np.int64], ...]

    def percolates(self) -> NDArray[np.bool_]:
        """Shape ``(count, 2)``: whether each component wraps along reference axis 1, 2."""
        out = np.zeros((self.count, 2), dtype=bool)
        for k, w in enumerate(self.windings):
            if len(w):
                out[k] = (w != 0).any(axis=0)
        return out

    def winding_rank(self) -> NDArray[np.int64]:
        """Shape ``(count,)``: 0 (does not wrap), 1 (wraps in one direction) or 2."""
        return np.array([_winding_rank(w) for w in self.windings], dtype=np.int64)


def _winding_rank(windings: NDArray[np.int64]) -> int:
    if len(windings) == 0:
        return 0
    return int(np.linalg.matrix_rank(np.asarray(windings, dtype=float)))


def _winding_direction(windings: NDArray[np.int64]) -> tuple[int, int] | None:
    """The primitive direction ``(w1, w2)`` of rank-1 windings (first non-zero entry > 0)."""
    if _winding_rank(windings) != 1:
        return None
    w = np.asarray(windings)[np.flatnonzero((np.asarray(windings) != 0).any(axis=1))[0]]
    g = math.gcd(int(abs(w[0])), int(abs(w[1])))
    w1, w2 = int(w[0]) // g, int(w[1]) // g
    if w1 < 0 or (w1 == 0 and w2 < 0):
        w1, w2 = -w1, -w2
    return w1, w2


def _check_mask(mask: Any) -> NDArray[np.bool_]:
    arr = np.asarray(mask)
    if arr.dtype != bool:
        raise ParameterError(f"mask has dtype {arr.dtype}: it must be a boolean array")
    if arr.ndim != 2 or min(arr.shape) < _MIN_POINTS:
        raise ParameterError(
            f"mask has shape {arr.shape}: it must have shape (N1, N2) with N1, N2 >= {_MIN_POINTS}"
        )
    return arr


def label_periodic(mask: ArrayLike, connectivity: int = 4) -> PeriodicLabels:
    """Connected components of a boolean mask on the periodic grid, with their windings.

    The components of :func:`scipy.ndimage.label` on the grid without wrap-around are the nodes
    of a graph whose edges are the pairs of neighbouring points across a periodic edge, each
    carrying the winding ``(w1, w2)`` in ``{-1, 0, 1}^2`` of the step; the periodic components are
    the connected components of this graph (:func:`scipy.sparse.csgraph.connected_components`).
    Offsets along a breadth-first spanning tree place every node in the unwrapped plane; an edge
    whose step does not match the offsets of its two ends closes a cycle with the winding
    ``offset(a) + w - offset(b)`` (module notes, *Percolation*).

    Parameters
    ----------
    mask : array_like of bool, shape (N1, N2)
        The points of one phase.
    connectivity : {4, 8}
        Neighbours of a point: the 4 edge neighbours (default) or also the 4 corner neighbours.

    Returns
    -------
    PeriodicLabels
    """
    mask = _check_mask(mask)
    connectivity = _check_connectivity(connectivity)
    N1, N2 = mask.shape
    structure = ndimage.generate_binary_structure(2, 1 if connectivity == 4 else 2)
    sub, n_sub = ndimage.label(mask, structure=structure)
    shift = np.zeros((2, N1, N2), dtype=np.int64)
    if n_sub == 0:
        return PeriodicLabels(sub.astype(np.int64), 0, shift, ())

    # the steps to the neighbours that cross a periodic edge
    steps = [(1, 0), (0, 1)] + ([(1, 1), (1, -1)] if connectivity == 8 else [])
    i = np.arange(N1)[:, np.newaxis]
    j = np.arange(N2)[np.newaxis, :]
    heads, tails, turns = [], [], []
    for d1, d2 in steps:
        q1, q2 = i + d1, j + d2
        w1 = np.broadcast_to(q1 // N1, (N1, N2))
        w2 = np.broadcast_to(q2 // N2, (N1, N2))
        target = sub[q1 % N1, q2 % N2]
        across = ((w1 != 0) | (w2 != 0)) & (sub > 0) & (target > 0)
        heads.append(sub[across] - 1)
        tails.append(target[across] - 1)
        turns.append(np.stack([w1[across], w2[across]], axis=1))
    a = np.concatenate(heads)
    b = np.concatenate(tails)
    w = np.concatenate(turns).astype(np.int64)

    graph = sparse.coo_matrix((np.ones(a.size), (a, b)), shape=(n_sub, n_sub)).tocsr()
    n_comp, comp = csgraph.connected_components(graph, directed=False)
    offsets = np.zeros((n_sub, 2), dtype=np.int64)
    windings: list[list[NDArray[np.int64]]] = [[] for _ in range(n_comp)]
    if a.size:
        # a spanning tree of the nodes that touch a periodic edge, from a virtual root joined
        # to one node per component; offsets follow the tree
        touched = np.unique(np.concatenate([a, b]))
        local = np.full(n_sub, -1, dtype=np.int64)
        local[touched] = np.arange(touched.size)
        n_t = touched.size
        _, first = np.unique(comp[touched], return_index=True)
        roots = first  # local indices of one node per component
        la, lb = local[a], local[b]
        rows = np.concatenate([la, np.full(roots.size, n_t)])
        cols = np.concatenate([lb, roots])
        tree_graph = sparse.coo_matrix(
            (np.ones(rows.size), (rows, cols)), shape=(n_t + 1, n_t + 1)
        ).tocsr()
        order, pred = csgraph.breadth_first_order(
            tree_graph, n_t, directed=False, return_predecessors=True
        )
        step: dict[tuple[int, int], NDArray[np.int64]] = {}
        for x, y, s in zip(la.tolist(), lb.tolist(), w):
            step.setdefault((x, y), s)
            step.setdefault((y, x), -s)
        local_offsets = np.zeros((n_t + 1, 2), dtype=np.int64)
        for node in order[1:].tolist():
            parent = int(pred[node])
            if parent == n_t:
                continue  # a root: offset 0
            local_offsets[node] = local_offsets[parent] + step[(parent, node)]
        offsets[touched] = local_offsets[:n_t]
        cycles = offsets[a] + w - offsets[b]
        closing = np.flatnonzero((cycles != 0).any(axis=1))
        for e in closing.tolist():
            windings[comp[a[e]]].append(cycles[e])

    labels = np.where(sub > 0, comp[np.maximum(sub, 1) - 1] + 1, 0).astype(np.int64)
    inside = sub > 0
    shift[0][inside] = offsets[sub[inside] - 1, 0]
    shift[1][inside] = offsets[sub[inside] - 1, 1]
    wind = tuple(
        np.array(v, dtype=np.int64).reshape(-1, 2) if v else np.zeros((0, 2), dtype=np.int64)
        for v in windings
    )
    return PeriodicLabels(labels, int(n_comp), shift, wind)


# --------------------------------------------------------------------------- phases
def default_threshold(phi: ArrayLike | xr.Dataset) -> float | NDArray[np.float64]:
    """Default threshold between the phases: the midpoint ``(min phi + max phi) / 2``.

    Parameters
    ----------
    phi : array_like of shape (..., N1, N2), or xarray.Dataset
        Field(s), or a 2D run (its ``phi(time, X, Y)``).

    Returns
    -------
    float or ndarray of shape phi.shape[:-2]
        The midpoint of each field (for a run: at each output time).
    """
    if isinstance(phi, xr.Dataset):
        phi = _run_fields(phi)
    arr = _fields(phi)
    mid = 0.5 * (arr.min(axis=(-2, -1)) + arr.max(axis=(-2, -1)))
    return float(mid) if mid.ndim == 0 else mid


def _solvent_mask(
    field: NDArray[np.float64], thr: float, depth: float, connectivity: int
) -> NDArray[np.bool_]:
    """The cleaned solvent-rich mask of one field; all False if not phase separated."""
    below = field < thr
    deep = field < thr - depth
    high = field >= thr + depth
    if not (deep.any() and high.any()):
        return np.zeros(field.shape, dtype=bool)
    if depth == 0.0:
        return below
    solvent = below.copy()
    for phase_mask_, decisive, value in ((below, deep, False), (~below, high, True)):
        lab = label_periodic(phase_mask_, connectivity)
        if lab.count == 0:
            continue
        has_decisive = np.bincount(lab.labels[decisive], minlength=lab.count + 1)[1:] > 0
        shallow = np.flatnonzero(~has_decisive) + 1
        if shallow.size:
            solvent[np.isin(lab.labels, shallow)] = value
    return solvent


def phase_mask(
    phi: ArrayLike,
    phase: str = "solvent",
    threshold: float | None = None,
    *,
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
) -> NDArray[np.bool_]:
    """The points of one phase of a field, without its shallow components.

    The solvent-rich points are ``phi < threshold``, the network-rich ones ``phi >= threshold``;
    then every connected component (:func:`label_periodic`) of either set that is not deep
    (solvent-rich: no point ``phi < threshold - depth``; network-rich: no point
    ``phi >= threshold + depth``) is given to the other phase. The masks of the two phases are
    complementary, except for a field that is not phase separated: both are empty.

    Parameters
    ----------
    phi : array_like, shape (N1, N2)
        Network volume fraction on the periodic reference grid.
    phase : {"solvent", "network"}
        Solvent-rich (``phi < threshold``, default) or network-rich phase.
    threshold : float, optional
        Level between the phases, within ``[min phi, max phi]``; default the midpoint
        (:func:`default_threshold`).
    connectivity : {4, 8}
        Neighbourhood of the components (default 4: edge neighbours).
    depth : float
        Minimum depth of a domain beyond the threshold (default
        :data:`~gelphase.analysis.DROPLET_DEPTH`); 0 keeps every component.

    Returns
    -------
    ndarray of bool, shape (N1, N2)
    """
    field = _field(phi)
    phase = _check_phase(phase)
    connectivity = _check_connectivity(connectivity)
    depth = _check_depth(depth)
    thr = _field_threshold(field, threshold)
    solvent = _solvent_mask(field, thr, depth, connectivity)
    if phase == "solvent" or not solvent.any():
        return solvent
    return ~solvent


# --------------------------------------------------------------------------- domains
class Domain(NamedTuple):
    """One domain of a phase on the periodic grid (see :func:`find_domains`).

    Attributes
    ----------
    label : int
        Its label in the :class:`PeriodicLabels` of the phase.
    n_points : int
        Number of grid points.
    area : float
        Reference-frame area ``n_points h1 h2``.
    area_current : float
        Lab-frame area ``sum J h1 h2``, ``J = phi0 / phi``.
    radius : float
        Lab-frame equivalent radius ``sqrt(area_current / pi)``.
    radius_reference : float
        Reference-frame equivalent radius ``sqrt(area / pi)``.
    centroid : tuple of float
        Centre of its points in reference coordinates ``(X, Y)``, in ``[0, L1) x [0, L2)``,
        computed in the unwrapped plane (right for a domain cut by an edge); NaN along an axis
        it percolates along.
    percolates : tuple of bool
        Whether it wraps around the cell along reference axis 1, 2.
    winding_rank : int
        0 (does not wrap), 1 (wraps in one direction) or 2 (in two).
    fill : float
        Ellipse fill ratio ``area / (4 pi sqrt(det M))``, ``M`` the second moments of its points
        (each a uniformly filled cell) about the centroid: 1 for a disc or an ellipse, 0.955 for
        a rectangle, 0.89 for two touching discs, small for a ramified domain; invariant under
        linear maps (the same in both frames). NaN for a domain that wraps.
    extreme : float
        Its smallest (solvent-rich) or largest (network-rich) ``phi``.
    """

    label: int
    n_points: int
    area: float
    area_current: float
    radius: float
    radius_reference: float
    centroid: tuple[float, float]
    percolates: tuple[bool, bool]
    winding_rank: int
    fill: float
    extreme: float


def _domains(
    field: NDArray[np.float64],
    labels: PeriodicLabels,
    dx: tuple[float, float],
    phi0: float,
    phase: str,
) -> list[Domain]:
    """The :class:`Domain` records of the components of ``labels``."""
    n = labels.count
    if n == 0:
        return []
    N1, N2 = field.shape
    dx1, dx2 = dx
    cell = dx1 * dx2
    lab = labels.labels.ravel()
    idx = np.arange(1, n + 1)

    def total(weights: NDArray | None = None) -> NDArray[np.float64]:
        w = None if weights is None else np.asarray(weights, dtype=float).ravel()
        return np.bincount(lab, weights=w, minlength=n + 1)[1:]

    count = total()
    J = phi0 / field
    area_current = total(J) * cell
    area = count * cell
    i = np.arange(N1, dtype=float)[:, np.newaxis]
    j = np.arange(N2, dtype=float)[np.newaxis, :]
    U1 = (i + N1 * labels.shift[0]) * dx1
    U2 = (j + N2 * labels.shift[1]) * dx2
    m1, m2 = total(U1) / count, total(U2) / count
    c11 = total(U1 * U1) / count - m1 * m1 + dx1 * dx1 / 12.0
    c22 = total(U2 * U2) / count - m2 * m2 + dx2 * dx2 / 12.0
    c12 = total(U1 * U2) / count - m1 * m2
    det = np.maximum(c11 * c22 - c12 * c12, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        fill = area / (4.0 * np.pi * np.sqrt(det))
    percolates = labels.percolates()
    ranks = labels.winding_rank()
    if phase == "solvent":
        extreme = ndimage.minimum(field, labels.labels, idx)
    else:
        extreme = ndimage.maximum(field, labels.labels, idx)
    L1, L2 = N1 * dx1, N2 * dx2
    out = []
    for k in range(n):
        c1 = float("nan") if percolates[k, 0] else float(np.mod(m1[k], L1))
        c2 = float("nan") if percolates[k, 1] else float(np.mod(m2[k], L2))
        out.append(
            Domain(
                label=k + 1,
                n_points=int(count[k]),
                area=float(area[k]),
                area_current=float(area_current[k]),
                radius=float(np.sqrt(area_current[k] / np.pi)),
                radius_reference=float(np.sqrt(area[k] / np.pi)),
                centroid=(c1, c2),
                percolates=(bool(percolates[k, 0]), bool(percolates[k, 1])),
                winding_rank=int(ranks[k]),
                fill=float(fill[k]) if ranks[k] == 0 else float("nan"),
                extreme=float(np.asarray(extreme)[k]),
            )
        )
    return out


def find_domains(
    phi: ArrayLike,
    dx: float | Sequence[float],
    threshold: float | None = None,
    *,
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    phi0: float = 1.0,
) -> list[Domain]:
    """All domains of one phase of a field on the periodic reference grid (the 2D droplets).

    Parameters
    ----------
    phi : array_like, shape (N1, N2)
        Network volume fraction at ``(i dx1, j dx2)`` on the periodic reference cell.
    dx : float or (float, float)
        Grid spacing(s) ``dx1, dx2`` of the reference grid.
    threshold : float, optional
        Level between the phases, within ``[min phi, max phi]``; default the midpoint.
    phase : {"solvent", "network"}
        Domains of the solvent-rich phase (default; droplets) or of the network-rich phase.
    connectivity : {4, 8}
        Neighbourhood (default 4).
    depth : float
        Minimum depth of a domain (default :data:`~gelphase.analysis.DROPLET_DEPTH`), see
        :func:`phase_mask`.
    phi0 : float
        Relaxed network fraction of the run (``J = phi0 / phi``), for the current areas;
        default 1, the default of :class:`~gelphase.Parameters`.

    Returns
    -------
    list of Domain
        Ordered by label; empty for a field that is not phase separated. A domain cut by the
        periodic edges (or corner) appears once, with its whole area.
    """
    field = _field(phi)
    spacing = _spacings(dx)
    phi0 = _check_phi0(phi0)
    mask = phase_mask(field, phase, threshold, connectivity=connectivity, depth=depth)
    return _domains(field, label_periodic(mask, connectivity), spacing, phi0, phase)


def domain_count(
    phi: ArrayLike,
    threshold: ArrayLike | None = None,
    *,
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
) -> NDArray[np.int64] | int:
    """Number of domains of one phase of each field (loops over the leading axes).

    Parameters
    ----------
    phi : array_like, shape (..., N1, N2)
        Field(s) on the periodic reference grid.
    threshold : float or array_like of shape phi.shape[:-2], optional
        Default: each field's midpoint.
    phase, connectivity, depth
        As in :func:`find_domains`.

    Returns
    -------
    int or ndarray of int, shape phi.shape[:-2]
        0 for a field that is not phase separated.
    """
    arr = _fields(phi)
    _check_phase(phase)
    connectivity = _check_connectivity(connectivity)
    depth = _check_depth(depth)
    flat = arr.reshape((-1,) + arr.shape[-2:])
    counts = np.array(
        [
            label_periodic(phase_mask(f, phase, t, connectivity=connectivity, depth=depth),
                           connectivity).count
            for f, t in zip(flat, _thresholds(arr, threshold))
        ],
        dtype=np.int64,
    ).reshape(arr.shape[:-2])
    return int(counts) if counts.ndim == 0 else counts


def _frame(frame: Any) -> str:
    if frame not in ("current", "reference"):
        raise ParameterError(f"frame = {frame!r} is not a frame: choose 'current' or 'reference'")
    return frame


def domain_areas(
    phi: ArrayLike,
    dx: float | Sequence[float],
    threshold: float | None = None,
    *,
    frame: str = "current",
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    phi0: float = 1.0,
) -> NDArray[np.float64]:
    """Areas of the domains of one field, in the current (lab, default) or reference frame.

    Parameters are those of :func:`find_domains`, and ``frame``: ``"current"`` (``sum J dA``)
    or ``"reference"`` (number of points times ``dx1 dx2``).

    Returns
    -------
    ndarray, shape (number of domains,)
        Ordered by label.
    """
    frame = _frame(frame)
    domains = find_domains(phi, dx, threshold, phase=phase, connectivity=connectivity,
                           depth=depth, phi0=phi0)
    key = "area_current" if frame == "current" else "area"
    return np.array([getattr(d, key) for d in domains], dtype=float)


def domain_radii(
    phi: ArrayLike,
    dx: float | Sequence[float],
    threshold: float | None = None,
    *,
    frame: str = "current",
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    phi0: float = 1.0,
) -> NDArray[np.float64]:
    """Equivalent radii ``sqrt(area / pi)`` of the domains of a field; see :func:`domain_areas`."""
    return np.sqrt(domain_areas(phi, dx, threshold, frame=frame, phase=phase,
                                connectivity=connectivity, depth=depth, phi0=phi0) / np.pi)


# --------------------------------------------------------------------------- topology
def euler_characteristic(mask: ArrayLike, connectivity: int = 4) -> int:
    """Euler characteristic ``V - E + F`` of a boolean mask on the periodic grid (a torus).

    Parameters
    ----------
    mask : array_like of bool, shape (N1, N2)
        The points of one phase (e.g. :func:`phase_mask`).
    connectivity : {4, 8}
        4: vertices = points, edges = pairs of edge neighbours, faces = complete 2 x 2 blocks.
        8: the points are closed unit squares; ``F`` = points, ``E`` = grid sides and ``V`` =
        grid corners that touch one. Both are the pixel complexes whose connected components are
        the components of that connectivity; the Euler characteristic of a mask with one
        connectivity is minus that of its complement with the other.

    Returns
    -------
    int
        (components) - (holes) for components that do not wrap; 0 for an annulus that wraps
        (a stripe) and for the whole torus; 0 for an empty mask.
    """
    m = _check_mask(mask)
    connectivity = _check_connectivity(connectivity)
    r1 = np.roll(m, -1, axis=0)
    r2 = np.roll(m, -1, axis=1)
    r12 = np.roll(r1, -1, axis=1)
    points = int(m.sum())
    if connectivity == 4:
        # vertices: the points; edges: pairs of edge neighbours; faces: complete 2 x 2 blocks
        pairs = int((m & r1).sum() + (m & r2).sum())
        blocks = int((m & r1 & r2 & r12).sum())
        return points - pairs + blocks
    # faces: the points as closed squares; edges and vertices: the sides and corners they touch
    sides = int((m | r1).sum() + (m | r2).sum())
    corners = int((m | r1 | r2 | r12).sum())
    return corners - sides + points


@dataclass(frozen=True)
class PhaseTopology:
    """Domains, percolation and topology of one phase of a field (see :func:`phase_topology`).

    Attributes
    ----------
    phase : str
        ``"solvent"`` or ``"network"``.
    area_fraction : float
        Lab-frame area fraction ``sum J dA / sum J dA`` over the phase and the cell.
    area_fraction_reference : float
        Reference-frame area fraction: the fraction of the grid points in the phase.
    domain_count : int
        Number of domains.
    mean_radius : float
        Mean lab-frame equivalent radius of its domains; NaN without domain.
    percolates : tuple of bool
        Whether one of its domains wraps along reference axis 1, 2.
    winding_rank : int
        Rank of the windings of all its domains: 0 (no domain wraps), 1 (they wrap along one
        direction) or 2.
    direction : tuple of int or None
        The primitive winding ``(w1, w2)`` of a rank-1 phase (e.g. ``(1, 0)``: along axis 1;
        ``(1, 1)``: diagonal), else None.
    euler : int
        Euler characteristic of the phase (:func:`euler_characteristic`).
    fill : float
        Area-weighted mean ellipse fill ratio (:class:`Domain`) of its domains that do not wrap;
        NaN if there are none.
    """

    phase: str
    area_fraction: float
    area_fraction_reference: float
    domain_count: int
    mean_radius: float
    percolates: tuple[bool, bool]
    winding_rank: int
    direction: tuple[int, int] | None
    euler: int
    fill: float


def _topology(
    field: NDArray[np.float64],
    mask: NDArray[np.bool_],
    phase: str,
    dx: tuple[float, float],
    phi0: float,
    connectivity: int,
) -> tuple[PhaseTopology, list[Domain]]:
    labels = label_periodic(mask, connectivity)
    domains = _domains(field, labels, dx, phi0, phase)
    J = phi0 / field
    fraction = float(J[mask].sum() / J.sum())
    windings = (np.concatenate(labels.windings) if labels.count
                else np.zeros((0, 2), dtype=np.int64))
    wraps = (windings != 0).any(axis=0) if len(windings) else np.zeros(2, dtype=bool)
    isolated = [d for d in domains if d.winding_rank == 0]
    weights = np.array([d.area for d in isolated])
    fill = (float(np.sum(weights * np.array([d.fill for d in isolated])) / weights.sum())
            if isolated else float("nan"))
    topo = PhaseTopology(
        phase=phase,
        area_fraction=fraction,
        area_fraction_reference=float(mask.mean()),
        domain_count=labels.count,
        mean_radius=float(np.mean([d.radius for d in domains])) if domains else float("nan"),
        percolates=(bool(wraps[0]), bool(wraps[1])),
        winding_rank=_winding_rank(windings),
        direction=_winding_direction(windings),
        euler=euler_characteristic(mask, connectivity),
        fill=fill,
    )
    return topo, domains


def phase_topology(
    phi: ArrayLike,
    dx: float | Sequence[float],
    threshold: float | None = None,
    *,
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    phi0: float = 1.0,
) -> PhaseTopology:
    """Percolation, Euler characteristic and domains of one phase of a field.

    Parameters are those of :func:`find_domains`.

    Returns
    -------
    PhaseTopology
    """
    field = _field(phi)
    spacing = _spacings(dx)
    phi0 = _check_phi0(phi0)
    mask = phase_mask(field, phase, threshold, connectivity=connectivity, depth=depth)
    return _topology(field, mask, phase, spacing, phi0, connectivity)[0]


# --------------------------------------------------------------------------- structure factor
def _wavevectors(
    shape: tuple[int, int], dx: tuple[float, float], stretches: tuple[float, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    (N1, N2), (dx1, dx2), (mu1, mu2) = shape, dx, stretches
    k1 = 2.0 * np.pi * np.fft.fftfreq(N1, d=dx1) / mu1
    k2 = 2.0 * np.pi * np.fft.fftfreq(N2, d=dx2) / mu2
    return k1, k2


def structure_factor(
    phi: ArrayLike, dx: float | Sequence[float], stretches: ArrayLike = (1.0, 1.0)
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Structure factor ``S(k) = |FFT2(phi - <phi>)|^2 / (N1 N2)`` on the lab wavevectors.

    Parameters
    ----------
    phi : array_like, shape (..., N1, N2)
        Field(s) on the periodic reference grid (vectorised over the leading axes).
    dx : float or (float, float)
        Reference grid spacing(s).
    stretches : (float, float)
        Principal stretches ``(mu1, mu2)`` of the mean deformation ``Fbar = diag(mu1, mu2)``
        (:func:`mean_stretches` of a run); default ``(1, 1)``: the lab frame is the reference
        frame.

    Returns
    -------
    k1 : ndarray, shape (N1,)
        Lab wavenumbers ``2 pi m1 / (mu1 L1)`` in FFT order (``numpy.fft.fftfreq``).
    k2 : ndarray, shape (N2,)
        Lab wavenumbers ``2 pi m2 / (mu2 L2)``.
    S : ndarray, shape (..., N1, N2)
        ``S[..., 0, 0] = 0``; noise of variance ``v`` has ``<S> = v``.
    """
    arr = _fields(phi)
    spacing = _spacings(dx)
    mu = _stretch_pair(stretches)
    amplitude = np.fft.fft2(arr - arr.mean(axis=(-2, -1), keepdims=True), axes=(-2, -1))
    S = (amplitude.real**2 + amplitude.imag**2) / (arr.shape[-2] * arr.shape[-1])
    S[..., 0, 0] = 0.0
    k1, k2 = _wavevectors(arr.shape[-2:], spacing, mu)
    return k1, k2, S


def _rings(
    k1: NDArray, k2: NDArray, dk: float
) -> tuple[NDArray[np.float64], sparse.csr_matrix, sparse.csr_matrix]:
    """|k| of every mode and the sparse maps mode -> ring (counts and |k| weights)."""
    kk = np.hypot(k1[:, np.newaxis], k2[np.newaxis, :]).ravel()
    ring = np.rint(kk / dk).astype(np.int64)
    n_rings = int(ring.max()) + 1
    rows = np.arange(kk.size)
    ones = sparse.csr_matrix((np.ones(kk.size), (rows, ring)), shape=(kk.size, n_rings))
    weighted = sparse.csr_matrix((kk, (rows, ring)), shape=(kk.size, n_rings))
    return kk, ones, weighted


def radial_structure_factor(
    phi: ArrayLike, dx: float | Sequence[float], stretches: ArrayLike = (1.0, 1.0)
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Radially averaged structure factor ``S(|k|)`` in the lab frame (vectorised).

    The modes of :func:`structure_factor` are binned by ``|k|`` into rings ``n`` with
    ``|k| / dk`` rounding to ``n >= 1``, ``dk = min(2 pi / (mu1 L1), 2 pi / (mu2 L2))`` (the
    smaller lab fundamental), and ``S`` is averaged over each ring.

    Parameters
    ----------
    phi, dx, stretches
        As in :func:`structure_factor`.

    Returns
    -------
    k : ndarray, shape (M,)
        Ring centres ``n dk``, ``n = 1 .. M``.
    S : ndarray, shape (..., M)
        Mean of ``S`` over the modes of each ring; NaN for a ring without modes.
    counts : ndarray of int, shape (M,)
        Number of modes of each ring.
    """
    arr = _fields(phi)
    spacing = _spacings(dx)
    mu = _stretch_pair(stretches)
    k1, k2, S = structure_factor(arr, spacing, mu)
    dk = min(2.0 * np.pi / (mu[0] * arr.shape[-2] * spacing[0]),
             2.0 * np.pi / (mu[1] * arr.shape[-1] * spacing[1]))
    _, ones, _ = _rings(k1, k2, dk)
    counts = np.asarray(ones.sum(axis=0)).ravel().astype(np.int64)
    flat = S.reshape(-1, S.shape[-2] * S.shape[-1])
    sums = np.asarray(ones.T @ flat.T).T
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    mean = mean[:, 1:].reshape(arr.shape[:-2] + (counts.size - 1,))
    k = dk * np.arange(1, counts.size)
    return k, mean, counts[1:]


def peak_wavenumber(
    phi: ArrayLike, dx: float | Sequence[float], stretches: ArrayLike = (1.0, 1.0)
) -> NDArray[np.float64] | float:
    """Lab wavenumber ``k_peak`` of the maximum of the radially averaged structure factor.

    ``k_peak`` is the ``S``-weighted mean of ``|k|`` over the modes of the ring where
    :func:`radial_structure_factor` is largest (the first such ring in a tie); exact for a
    pattern whose wavevectors all have one length that fits the cell.

    Parameters
    ----------
    phi, dx, stretches
        As in :func:`structure_factor`.

    Returns
    -------
    float or ndarray, shape phi.shape[:-2]
        NaN for a spatially uniform field.
    """
    arr = _fields(phi)
    spacing = _spacings(dx)
    mu = _stretch_pair(stretches)
    k1, k2, S = structure_factor(arr, spacing, mu)
    dk = min(2.0 * np.pi / (mu[0] * arr.shape[-2] * spacing[0]),
             2.0 * np.pi / (mu[1] * arr.shape[-1] * spacing[1]))
    _, ones, weighted = _rings(k1, k2, dk)
    counts = np.asarray(ones.sum(axis=0)).ravel()
    flat = S.reshape(-1, S.shape[-2] * S.shape[-1])
    sums = np.asarray(ones.T @ flat.T).T
    ksums = np.asarray(weighted.T @ flat.T).T
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), -1.0)
    mean[:, 0] = -1.0
    ring = np.argmax(mean, axis=1)
    rows = np.arange(flat.shape[0])
    top = sums[rows, ring]
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(top > 0, ksums[rows, ring] / top, np.nan)
    k = k.reshape(arr.shape[:-2])
    return float(k) if k.ndim == 0 else k


def peak_wavelength(
    phi: ArrayLike, dx: float | Sequence[float], stretches: ArrayLike = (1.0, 1.0)
) -> NDArray[np.float64] | float:
    """Characteristic lab length ``2 pi / k_peak`` of a field; see :func:`peak_wavenumber`.

    Returns
    -------
    float or ndarray, shape phi.shape[:-2]
        NaN for a spatially uniform field.
    """
    return 2.0 * np.pi / peak_wavenumber(phi, dx, stretches)


class Anisotropy(NamedTuple):
    """Anisotropy of the structure factor (see :func:`anisotropy`).

    Attributes
    ----------
    ratio : float or ndarray
        Eigenvalue ratio ``lambda_+ / lambda_- >= 1`` of the second-moment tensor of ``S(k)``:
        1 for an isotropic pattern, large for stripes (infinite for perfect ones); NaN for a
        uniform field.
    angle : float or ndarray
        Direction of the dominant wavevector (eigenvector of ``lambda_+``) in the lab frame,
        radians from lab axis 1, in ``[0, pi)``: 0 for stripes that vary along axis 1 only.
    """

    ratio: Any
    angle: Any


def anisotropy(
    phi: ArrayLike, dx: float | Sequence[float], stretches: ArrayLike = (1.0, 1.0)
) -> Anisotropy:
    """Anisotropy and dominant direction of the structure factor in the lab frame (vectorised).

    The tensor is ``Q = sum k k^T S(k) / sum S(k)`` over the lab wavevectors of
    :func:`structure_factor`, without the Nyquist lines (module notes, *Anisotropy*).

    Parameters
    ----------
    phi, dx, stretches
        As in :func:`structure_factor`.

    Returns
    -------
    Anisotropy
        Floats for one field, arrays of shape ``phi.shape[:-2]`` for several.
    """
    arr = _fields(phi)
    k1, k2, S = structure_factor(arr, dx, stretches)
    N1, N2 = arr.shape[-2:]
    weight = np.ones((N1, N2))
    if N1 % 2 == 0:
        weight[N1 // 2, :] = 0.0
    if N2 % 2 == 0:
        weight[:, N2 // 2] = 0.0
    Sw = S * weight
    norm = Sw.sum(axis=(-2, -1))
    K1, K2 = k1[:, np.newaxis], k2[np.newaxis, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        q11 = (Sw * K1 * K1).sum(axis=(-2, -1)) / norm
        q22 = (Sw * K2 * K2).sum(axis=(-2, -1)) / norm
        q12 = (Sw * K1 * K2).sum(axis=(-2, -1)) / norm
        half = 0.5 * (q11 + q22)
        root = np.hypot(0.5 * (q11 - q22), q12)
        lam_max, lam_min = half + root, half - root
        ratio = np.where(lam_min > 0, lam_max / np.where(lam_min > 0, lam_min, 1.0), np.inf)
        ratio = np.where(norm > 0, ratio, np.nan)
        angle = np.mod(0.5 * np.arctan2(2.0 * q12, q11 - q22), np.pi)
        angle = np.where(norm > 0, angle, np.nan)
    if ratio.ndim == 0:
        return Anisotropy(float(ratio), float(angle))
    return Anisotropy(ratio, angle)


# --------------------------------------------------------------------------- morphology
@dataclass(frozen=True)
class Morphology:
    """The morphology of a field and the measurements it was decided from (:func:`classify`).

    Attributes
    ----------
    kind : str
        One of :data:`MORPHOLOGIES`.
    threshold : float
        Level between the phases.
    contrast : float
        ``max phi - min phi``.
    separated : bool
        Whether the field is phase separated (a point below ``threshold - depth`` and one at or
        above ``threshold + depth``).
    solvent, network : PhaseTopology
        The two phases.
    anisotropy : float
        Eigenvalue ratio of the structure-factor second-moment tensor (:func:`anisotropy`).
    orientation : float
        Direction of the dominant lab wavevector, radians in ``[0, pi)``.
    peak_wavelength : float
        Characteristic lab length ``2 pi / k_peak`` (:func:`peak_wavelength`).
    """

    kind: str
    threshold: float
    contrast: float
    separated: bool
    solvent: PhaseTopology
    network: PhaseTopology
    anisotropy: float
    orientation: float
    peak_wavelength: float

    @property
    def code(self) -> int:
        """Position of :attr:`kind` in :data:`MORPHOLOGIES`."""
        return MORPHOLOGIES.index(self.kind)


def cell_sized(domain_count: ArrayLike, network_domain_count: ArrayLike) -> NDArray[np.bool_]:
    """Where a separated pattern has coarsened to the size of its periodic cell: at most one
    domain of each phase (``domain_count`` and ``network_domain_count``, e.g. the means over a
    point's realisations; NaN counts are not cell-sized). Its length is then the cell's, and its
    arrest the cell's, not the network's (``docs/twod.md``, "The morphology map to rest")."""
    solvent = np.asarray(domain_count, dtype=float)
    network = np.asarray(network_domain_count, dtype=float)
    with np.errstate(invalid="ignore"):
        return (solvent <= 1.0) & (network <= 1.0)


def _decide(solvent: PhaseTopology, network: PhaseTopology, ratio: float, separated: bool) -> str:
    if not separated:
        return "uniform"
    if solvent.winding_rank > 0 and network.winding_rank > 0:
        same = (solvent.winding_rank == network.winding_rank == 1
                and solvent.direction == network.direction)
        return "stripes" if same and ratio >= STRIPE_ANISOTROPY else "bicontinuous"
    if solvent.winding_rank > 0:
        dispersed = network
    elif network.winding_rank > 0:
        dispersed = solvent
    else:  # neither wraps (pinches of connectivity 4): the larger phase is the matrix
        dispersed = solvent if solvent.area_fraction < network.area_fraction else network
    if not dispersed.fill >= DROPLET_FILL:
        return "bicontinuous"
    return "droplets" if dispersed.phase == "solvent" else "inverse droplets"


def _measure(
    field: NDArray[np.float64],
    threshold: Any,
    dx: tuple[float, float],
    stretches: tuple[float, float],
    connectivity: int,
    depth: float,
    phi0: float,
) -> tuple[Morphology, dict[str, list[Domain]]]:
    thr = _field_threshold(field, threshold)
    solvent_mask = _solvent_mask(field, thr, depth, connectivity)
    separated = bool(solvent_mask.any())
    network_mask = ~solvent_mask if separated else solvent_mask
    solvent, s_domains = _topology(field, solvent_mask, "solvent", dx, phi0, connectivity)
    network, n_domains = _topology(field, network_mask, "network", dx, phi0, connectivity)
    ratio, angle = anisotropy(field, dx, stretches)
    morph = Morphology(
        kind=_decide(solvent, network, ratio, separated),
        threshold=thr,
        contrast=float(np.ptp(field)),
        separated=separated,
        solvent=solvent,
        network=network,
        anisotropy=float(ratio),
        orientation=float(angle),
        peak_wavelength=float(peak_wavelength(field, dx, stretches)),
    )
    return morph, {"solvent": s_domains, "network": n_domains}


def classify(
    phi: ArrayLike,
    dx: float | Sequence[float],
    threshold: float | None = None,
    *,
    stretches: ArrayLike = (1.0, 1.0),
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    phi0: float = 1.0,
) -> Morphology:
    """Morphology of a field: uniform, droplets, inverse droplets, stripes or bicontinuous.

    The decision, from the measurements returned with it:

    1. ``"uniform"``: the field is not phase separated (no point below ``threshold - depth`` or
       none at or above ``threshold + depth``; for the default threshold: contrast
       ``max phi - min phi < 2 depth``).
    2. Both phases percolate (winding rank >= 1): ``"stripes"`` if both wrap along one and the
       same direction (winding rank 1, equal primitive windings) and the structure factor is
       anisotropic, :func:`anisotropy` ratio ``>=`` :data:`STRIPE_ANISOTROPY` (3); otherwise
       ``"bicontinuous"``. (Each stripe is then an annulus of Euler characteristic 0; the
       Euler characteristic of a phase is its number of isolated domains minus its number of
       holes, 0 without defects; it is reported, not required, so that a stray droplet does
       not change the class.)
    3. One phase percolates (or, if neither does, the one with the larger area): it is the
       matrix, the other phase is dispersed in isolated domains. They are droplets if they are
       compact: the area-weighted mean ellipse fill ratio of the dispersed domains
       (:class:`Domain`) is ``>=`` :data:`DROPLET_FILL` (0.7). Discs and ellipses give 1, two
       touching discs 0.89, the tortuous domains of a labyrinth much less. Then
       ``"droplets"`` if the dispersed phase is the solvent-rich one, ``"inverse droplets"``
       if it is the network-rich one; otherwise ``"bicontinuous"`` (a labyrinth whose minority
       phase happens not to wrap around the cell: on a torus two phases cannot both wrap in
       two directions).

    Parameters
    ----------
    phi : array_like, shape (N1, N2)
        Network volume fraction on the periodic reference grid.
    dx : float or (float, float)
        Reference grid spacing(s).
    threshold : float, optional
        Level between the phases, within ``[min phi, max phi]``; default the midpoint.
    stretches : (float, float)
        Principal stretches of ``Fbar`` for the lab-frame structure factor (default ``(1, 1)``).
    connectivity : {4, 8}
        Neighbourhood of both phases' domains (default 4).
    depth : float
        Minimum depth of a domain (default :data:`~gelphase.analysis.DROPLET_DEPTH`).
    phi0 : float
        Relaxed network fraction (current areas), default 1.

    Returns
    -------
    Morphology
    """
    field = _field(phi)
    spacing = _spacings(dx)
    mu = _stretch_pair(stretches)
    connectivity = _check_connectivity(connectivity)
    depth = _check_depth(depth)
    phi0 = _check_phi0(phi0)
    return _measure(field, threshold, spacing, mu, connectivity, depth, phi0)[0]


# --------------------------------------------------------------------------- datasets
def _run_fields(ds: xr.Dataset) -> NDArray[np.float64]:
    """``phi`` of a 2D run as an array of shape (time, N1, N2)."""
    if not isinstance(ds, xr.Dataset):
        raise ParameterError(f"ds is a {type(ds).__name__}: give the xarray.Dataset of a 2D run")
    if "phi" not in ds:
        raise ParameterError(
            f"ds has no variable 'phi' (variables: {sorted(map(str, ds.data_vars))}): give a 2D run"
        )
    dims = tuple(ds["phi"].dims)
    if set(dims) != {"time", "X", "Y"}:
        raise ParameterError(
            f"ds['phi'] has dims {dims}: a 2D run has phi(time, X, Y) (a 1D run, phi(time, x), "
            "goes to gelphase.analysis.analyse)"
        )
    return _fields(ds["phi"].transpose("time", "X", "Y").values, "ds['phi']")


def grid_spacings(ds: xr.Dataset) -> tuple[float, float]:
    """Reference grid spacings ``(dx1, dx2)`` of a 2D run: attributes, else coordinates X, Y."""
    if "dx1" in ds.attrs and "dx2" in ds.attrs:
        return float(ds.attrs["dx1"]), float(ds.attrs["dx2"])
    out = []
    for name in ("X", "Y"):
        c = np.asarray(ds[name], dtype=float) if name in ds.coords else np.zeros(0)
        if c.size < 2:
            raise ParameterError(
                f"cannot infer the grid spacing along {name}: no 'dx1'/'dx2' attributes and "
                f"fewer than two {name} coordinates"
            )
        out.append(float(c[1] - c[0]))
    return out[0], out[1]


def mean_stretches(ds: xr.Dataset) -> tuple[float, float]:
    """Principal stretches ``(mu1, mu2)`` of ``Fbar`` of a 2D run.

    From the attribute ``Fbar`` (its diagonal), else from ``base`` and ``J_mean``
    (:func:`~gelphase.twod.model.principal_stretches`), else ``(1, 1)``.
    """
    if "Fbar" in ds.attrs:
        F = np.asarray(ds.attrs["Fbar"], dtype=float).ravel()
        if F.size == 2:
            return float(F[0]), float(F[1])
        if F.size == 4:
            return float(F[0]), float(F[3])
    if "base" in ds.attrs and "J_mean" in ds.attrs:
        mu1, mu2 = principal_stretches(str(ds.attrs["base"]), float(ds.attrs["J_mean"]))
        return float(mu1), float(mu2)
    return 1.0, 1.0


def analyse(
    ds: xr.Dataset,
    threshold: float | None = None,
    *,
    phase: str = "solvent",
    connectivity: int = 4,
    depth: float = DROPLET_DEPTH,
    tolerance: float = 0.0,
    min_intervals: int = 1,
) -> xr.Dataset:
    """Observables of a 2D run at every output time.

    Parameters
    ----------
    ds : xarray.Dataset
        A 2D run: ``phi(time, X, Y)`` on the periodic reference grid, attributes ``dx1``, ``dx2``
        (else inferred from ``X``, ``Y``), ``Fbar`` (or ``base`` and ``J_mean``; else the lab
        frame is the reference frame) and ``phi0`` (else 1).
    threshold : float, optional
        Level between the phases at every time; default the midpoint of ``phi`` at each time.
    phase : {"solvent", "network"}
        The phase whose domains are counted (default: solvent-rich droplets).
    connectivity : {4, 8}
        Neighbourhood (default 4).
    depth : float
        Minimum depth of a domain (default :data:`~gelphase.analysis.DROPLET_DEPTH`).
    tolerance, min_intervals
        Arrest criterion on the domain count, passed to :func:`gelphase.analysis.arrest_time`.

    Returns
    -------
    xarray.Dataset
        On dimension ``time``: ``threshold``, ``domain_count`` (int), ``mean_radius`` and
        ``mean_area`` (lab frame, NaN without domains), ``area_fraction`` (lab frame, of
        ``phase``), ``percolates_1``, ``percolates_2`` (0/1, of ``phase``), ``euler`` (of
        ``phase``), ``peak_wavenumber``, ``peak_wavelength`` (the characteristic lab length,
        NaN for a uniform field), ``anisotropy``, ``orientation`` and ``morphology`` (int code,
        the position in :data:`MORPHOLOGIES`, with CF ``flag_values``/``flag_meanings`` and a
        ``legend`` attribute), ``grid_scale_fraction`` (of the swelling ``J = phi0 / phi``,
        :func:`gelphase.twod.grid.grid_scale_fraction`: whether the reference grid resolves the
        pattern); ``free_energy`` copied from ``ds`` when present. Attributes of
        ``ds`` are carried over, with ``threshold``, ``phase``, ``connectivity``,
        ``domain_depth``, ``stripe_anisotropy``, ``droplet_fill``, ``arrest_time`` (NaN if the
        domain count is not arrested) and ``arrested`` (0/1) added.
    """
    phi = _run_fields(ds)
    phase = _check_phase(phase)
    connectivity = _check_connectivity(connectivity)
    depth = _check_depth(depth)
    spacing = grid_spacings(ds)
    mu = mean_stretches(ds)
    phi0 = _check_phi0(ds.attrs.get("phi0", 1.0))
    n = phi.shape[0]
    columns: dict[str, list[Any]] = {name: [] for name in (
        "threshold", "domain_count", "network_domain_count", "mean_radius", "mean_area",
        "area_fraction",
        "percolates_1", "percolates_2", "euler", "peak_wavelength", "anisotropy",
        "orientation", "morphology", "grid_scale_fraction",
    )}
    for k in range(n):
        try:
            morph, domains = _measure(phi[k], threshold, spacing, mu, connectivity, depth, phi0)
        except ParameterError as exc:
            raise ParameterError(f"at time index {k}: {exc}") from None
        topo = morph.solvent if phase == "solvent" else morph.network
        mine = domains[phase]
        columns["threshold"].append(morph.threshold)
        columns["domain_count"].append(topo.domain_count)
        columns["network_domain_count"].append(morph.network.domain_count)
        columns["mean_radius"].append(topo.mean_radius)
        columns["mean_area"].append(
            float(np.mean([d.area_current for d in mine])) if mine else float("nan"))
        columns["area_fraction"].append(topo.area_fraction)
        columns["percolates_1"].append(int(topo.percolates[0]))
        columns["percolates_2"].append(int(topo.percolates[1]))
        columns["euler"].append(topo.euler)
        columns["peak_wavelength"].append(morph.peak_wavelength)
        columns["anisotropy"].append(morph.anisotropy)
        columns["orientation"].append(morph.orientation)
        columns["morphology"].append(morph.code)
        columns["grid_scale_fraction"].append(grid_scale_fraction(1.0 / phi[k]))  # J = phi0 / phi
    ints = {"domain_count": np.int64, "network_domain_count": np.int64, "percolates_1": np.int8, "percolates_2": np.int8,
            "euler": np.int64, "morphology": np.int8}
    data = {name: ("time", np.asarray(values, dtype=ints.get(name, float)))
            for name, values in columns.items()}
    out = xr.Dataset(data, coords={"time": ds["time"].values}, attrs=dict(ds.attrs))
    out["peak_wavenumber"] = 2.0 * np.pi / out["peak_wavelength"]
    if "free_energy" in ds:
        out["free_energy"] = ds["free_energy"]
    descriptions = {
        "threshold": "level between the phases (solvent-rich: phi < threshold)",
        "domain_count": f"number of domains of the {phase}-rich phase",
        "network_domain_count": "number of domains of the network-rich phase",
        "mean_radius": "mean lab-frame equivalent radius sqrt(A / pi) of the domains",
        "mean_area": "mean lab-frame domain area (sum of J dA)",
        "area_fraction": f"lab-frame area fraction of the {phase}-rich phase",
        "percolates_1": f"1 if a {phase}-rich domain wraps along reference axis 1",
        "percolates_2": f"1 if a {phase}-rich domain wraps along reference axis 2",
        "euler": f"Euler characteristic of the {phase}-rich phase on the torus",
        "peak_wavenumber": "lab wavenumber of the radially averaged structure-factor maximum",
        "peak_wavelength": "characteristic lab length 2 pi / peak_wavenumber",
        "anisotropy": "eigenvalue ratio of the second-moment tensor of S(k) (1: isotropic)",
        "orientation": "direction of the dominant lab wavevector (rad, from lab axis 1)",
        "morphology": "morphology code, see flag_meanings",
        "grid_scale_fraction": "share of the swelling's variation in the outer third of the grid's "
                               "wavenumbers (small when the grid resolves the pattern)",
    }
    for name, text in descriptions.items():
        out[name].attrs["long_name"] = text
    out["morphology"].attrs["flag_values"] = np.arange(len(MORPHOLOGIES), dtype=np.int8)
    out["morphology"].attrs["flag_meanings"] = " ".join(m.replace(" ", "_") for m in MORPHOLOGIES)
    out["morphology"].attrs["legend"] = ", ".join(f"{i}: {m}" for i, m in enumerate(MORPHOLOGIES))
    times = np.asarray(ds["time"].values, dtype=float)
    counts = out["domain_count"].values
    out.attrs["threshold"] = ("midpoint of phi at each time" if threshold is None
                              else float(threshold))
    out.attrs["phase"] = phase
    out.attrs["connectivity"] = connectivity
    out.attrs["domain_depth"] = depth
    out.attrs["stripe_anisotropy"] = STRIPE_ANISOTROPY
    out.attrs["droplet_fill"] = DROPLET_FILL
    out.attrs["arrest_time"] = float(arrest_time(times, counts, tolerance=tolerance,
                                                 min_intervals=min_intervals))
    out.attrs["arrested"] = int(is_arrested(times, counts, tolerance=tolerance,
                                            min_intervals=min_intervals))
    return out
