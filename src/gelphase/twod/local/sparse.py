r"""The sparse Newton matrix of the local 2D scheme, assembled by coloured complex-step derivatives.

An unknown of field ``f`` of the extended system
(:meth:`~gelphase.twod.local.scheme.LocalDiscretisation2D.extended_residual`) enters only the
equations at nodes at most ``r_f`` grid steps away along each axis (periodic distance;
:data:`~gelphase.twod.local.scheme.FIELD_REACH`: 3 for the displacement, 1 for the pressure and
the auxiliary fields). Unknowns of one field at nodes more than ``2 r_f`` steps apart therefore
never enter the same equation: one complex-step derivative of the residual along the sum of their
unit vectors gives all their columns at once. The nodes of field ``f`` are coloured by
``(i mod s1, j mod s2)`` with periods ``s_a > 2 r_f`` chosen so that the periodic wrap keeps equal
colours that far apart (:func:`colour_period`); the matrix takes ``sum_f s1_f s2_f`` residual
evaluations (240 on grids with ``N_a`` divisible by 8 and 4, against 576 with the largest reach
for every field), independently of the grid size.

Gauge: constant ``u1``, ``u2`` (a translation, together with ``ut``) and constant ``p`` are null
directions, and correspondingly the equations ``r_u1``, ``r_u2`` (translation invariance) and
``r_J`` (the exact volume and the conservative Darcy term) each have rows that sum to a constant.
:func:`newton_matrix` with ``gauge=True`` replaces the rows of ``r_J, r_u1, r_u2`` at node 0 by
``dp = 0``, ``du1 = 0``, ``du2 = 0`` at node 0; for a residual whose ``r_J`` sums to zero (a
history ``b`` of the exact mean swelling) the result is the Newton correction in that gauge.
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .scheme import COMPLEX_STEP, FIELD_REACH, N_EXTENDED, REACH

__all__ = ["colour_period", "newton_matrix", "darcy_matrix", "newton_correction", "NewtonPattern",
           "GAUGE_ROWS", "PIVOT_RATIO", "DARCY_REACH", "DERIVATIVES", "DIFFERENCE_STEP",
           "STENCIL_GRID"]

#: (equation, unknown) pinned at node 0 in the gauged matrix: r_J -> p, r_u1 -> u1, r_u2 -> u2
GAUGE_ROWS = ((0, 2), (1, 0), (2, 1))
#: a factorisation whose smallest pivot is below this fraction of its largest is reported as
#: singular (regular Newton matrices of the tests have ratios above 1e-3; singular ones 1e-16)
PIVOT_RATIO = 1e-12
#: the Darcy term at a node depends on the displacement and pressure of its neighbours only
#: (the triangles around it)
DARCY_REACH = 1
#: how :func:`newton_matrix` differentiates: complex step (exact) or difference quotients
DERIVATIVES = ("complex-step", "difference")
#: relative step of the difference quotients (square root of the float64 epsilon)
DIFFERENCE_STEP = float(np.sqrt(np.finfo(float).eps))
#: points per axis of the grid on which :class:`NewtonPattern` measures the stencils (fewer if the
#: grid has fewer): the couplings are translation invariant and reach at most 3 steps
STENCIL_GRID = 16


def colour_period(n: int, reach: int = REACH) -> int:
    """The smallest period ``s > 2 reach`` such that nodes ``i, i'`` with ``i = i' mod s`` on a
    periodic axis of ``n`` points are more than ``2 reach`` apart (``n`` itself if none)."""
    need = 2 * reach + 1
    for s in range(need, n + 1):
        rem = n % s
        if rem == 0 or rem >= need:
            return s
    return n


def _owner(n: int, s: int, c: int, reach: int) -> np.ndarray:
    """For every index on an axis of ``n`` points: the probed index of colour ``c`` (period
    ``s``) within ``reach`` of it, or -1."""
    own = np.full(n, -1)
    for q in range(c, n, s):
        for d in range(-reach, reach + 1):
            own[(q + d) % n] = q
    return own


def _colours(n1: int, n2: int, reach: int):
    """Per colour of a field with this reach: ``(c1, s1, c2, s2, seen, col_node)``, the probed
    nodes being ``[c1::s1, c2::s2]``; ``seen`` marks the equation nodes within reach of a probe,
    ``col_node`` that probe's node index (-1 elsewhere)."""
    s1, s2 = colour_period(n1, reach), colour_period(n2, reach)
    for c1 in range(s1):
        own1 = _owner(n1, s1, c1, reach)
        for c2 in range(s2):
            own2 = _owner(n2, s2, c2, reach)
            seen = (own1[:, None] >= 0) & (own2[None, :] >= 0)
            yield c1, s1, c2, s2, seen, np.where(seen, own1[:, None] * n2 + own2[None, :], -1)


def newton_matrix(disc, w, b, c, *, gauge: bool = True, derivative: str = "complex-step",
                  pattern: NewtonPattern | None = None) -> sp.csr_matrix:
    """The Newton matrix of the extended system at ``disc.extend(w)`` (CSR, size ``9 N``).

    ``derivative``: ``"complex-step"`` (exact to round-off; the default) or ``"difference"``,
    one-sided difference quotients of the real residual with the step ``sqrt(eps) (1 + max|W_f|)``
    per field: about half the cost (real instead of complex arithmetic), entries to about 1e-7
    relative, enough for a preconditioner (:data:`DERIVATIVES`).

    ``pattern``: a :class:`NewtonPattern` of ``disc`` (gauged). The matrix then has exactly that
    pattern, entries that vanish at this state included (a factorisation can keep its analysis,
    :mod:`gelphase.twod.local.pardiso`). Without it the matrix holds the nonzero entries only."""
    if derivative not in DERIVATIVES:
        raise ValueError(f"derivative = {derivative!r}: choose one of {DERIVATIVES}")
    if pattern is not None:
        if not gauge:
            raise ValueError("newton_matrix with a pattern: the pattern is of the gauged matrix (gauge=True)")
        return pattern.assemble(disc, w, b, c, derivative)
    W0 = disc.extend(w)
    n1, n2 = disc.shape
    N = n1 * n2
    if derivative == "complex-step":
        b = np.asarray(b, dtype=complex)
        h = COMPLEX_STEP
    else:
        b = np.asarray(b, dtype=float)
        R0 = disc.extended_residual(W0, b, c)
    rows, cols, vals = [], [], []
    node = np.arange(N).reshape(n1, n2)
    for f in range(N_EXTENDED):
        if derivative == "difference":
            h = DIFFERENCE_STEP * (1.0 + float(np.max(np.abs(W0[f]))))
        for c1, s1, c2, s2, seen, col_node in _colours(n1, n2, FIELD_REACH[f]):
            V = np.zeros((N_EXTENDED, n1, n2))
            V[f, c1::s1, c2::s2] = 1.0
            if derivative == "complex-step":
                D = disc.extended_residual(W0 + (1j * h) * V, b, c).imag / h
            else:
                D = (disc.extended_residual(W0 + h * V, b, c) - R0) / h
            for e in range(N_EXTENDED):
                block = D[e]
                nz = seen & (block != 0.0)
                rows.append(e * N + node[nz])
                cols.append(f * N + col_node[nz])
                vals.append(block[nz])
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    vals = np.concatenate(vals)
    if gauge:
        drop = np.zeros(rows.shape, dtype=bool)
        for e, f in GAUGE_ROWS:
            drop |= rows == e * N
        rows, cols, vals = rows[~drop], cols[~drop], vals[~drop]
        rows = np.concatenate((rows, [e * N for e, _ in GAUGE_ROWS]))
        cols = np.concatenate((cols, [f * N for _, f in GAUGE_ROWS]))
        vals = np.concatenate((vals, np.ones(len(GAUGE_ROWS))))
    M = sp.coo_matrix((vals, (rows, cols)), shape=(N_EXTENDED * N, N_EXTENDED * N)).tocsr()
    M.sum_duplicates()
    return M


def darcy_matrix(disc, w, *, gauge: bool = True, pattern: NewtonPattern | None = None) -> sp.csr_matrix:
    r"""The coefficient of ``c`` in the Newton matrix of the extended system at ``w``: minus the
    derivative of the Darcy term with respect to ``u1, u2, p`` in the rows of ``r_J`` (CSR, size
    ``9 N``; with ``gauge`` the gauge row of ``r_J`` is zero). The residual is affine in ``c``
    (:math:`r_J = J_i - b - c\,\mathrm{Darcy}`), so the matrix at another ``c'`` is
    ``newton_matrix(w, b, c) + (c' - c) darcy_matrix(w)``. Coloured complex-step derivatives of the
    Darcy term alone, reach :data:`DARCY_REACH`. With a (gauged) ``pattern`` the matrix has that
    pattern, as :func:`newton_matrix` with it."""
    if pattern is not None:
        if not gauge:
            raise ValueError("darcy_matrix with a pattern: the pattern is of the gauged matrix (gauge=True)")
        return pattern.assemble_darcy(disc, w)
    w = np.asarray(w, dtype=float)
    n1, n2 = disc.shape
    N = n1 * n2
    h = COMPLEX_STEP
    node = np.arange(N).reshape(n1, n2)
    rows, cols, vals = [], [], []
    for f in range(3):
        for c1, s1, c2, s2, seen, col_node in _colours(n1, n2, DARCY_REACH):
            Z = w.astype(complex)
            Z[f, c1::s1, c2::s2] += 1j * h
            D = -disc.darcy(Z[0], Z[1], Z[2]).imag / h
            nz = seen & (D != 0.0)
            if gauge:
                nz[0, 0] = False
            rows.append(node[nz])
            cols.append(f * N + col_node[nz])
            vals.append(D[nz])
    M = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(N_EXTENDED * N, N_EXTENDED * N)).tocsr()
    M.sum_duplicates()
    return M


def newton_correction(disc, w, b, c) -> np.ndarray:
    """The Newton correction of ``disc.residual`` at ``w`` (shape ``(3, N1, N2)``) from a SuperLU
    factorisation of the gauged extended Newton matrix; ``numpy.linalg.LinAlgError`` if the
    matrix is singular (smallest pivot below :data:`~gelphase.twod.local.sparse.PIVOT_RATIO` of the largest)."""
    n1, n2 = disc.shape
    N = n1 * n2
    r = disc.residual(w, b, c)
    rhs = np.zeros(N_EXTENDED * N)
    rhs[:3 * N] = -r.reshape(-1)
    for e, _ in GAUGE_ROWS:
        rhs[e * N] = 0.0
    M = newton_matrix(disc, w, b, c, gauge=True).tocsc()
    try:
        lu = splu(M)
    except RuntimeError as err:  # SuperLU: "Factor is exactly singular"
        raise np.linalg.LinAlgError(f"the Newton matrix is singular at c = {c!r} ({err})") from err
    pivots = np.abs(lu.U.diagonal())
    ratio = float(pivots.min() / pivots.max())
    if not ratio > PIVOT_RATIO:
        raise np.linalg.LinAlgError(
            f"the Newton matrix is singular at c = {c!r}: smallest/largest pivot = {ratio:.1e}. "
            "With c = 0 the pressure modes that the nodal swelling does not see are undetermined "
            "(the Nyquist modes at the homogeneous state; on a grid divisible by 3 the modes of "
            "period three along the mesh diagonal at every state; docs/model2d.md section 11): "
            "use c > 0"
        )
    x = lu.solve(rhs)
    return x[:3 * N].reshape(3, n1, n2)


def _measured_stencils(disc) -> dict[tuple[int, int], np.ndarray]:
    """The offsets ``(d1, d2)`` through which unknown ``f`` enters equation ``e``, per ``(e, f)``:
    the nonzero entries of the exact (complex-step) Newton matrix at ``c = 1`` and a random
    admissible state, on a copy of ``disc`` with at most :data:`STENCIL_GRID` points per axis
    (the couplings are translation invariant)."""
    from ..grid import ReferenceGrid
    from .mesh import TriangleMesh

    n1, n2 = disc.shape
    h1, h2 = disc.grid.spacing
    m1, m2 = min(n1, STENCIL_GRID), min(n2, STENCIL_GRID)
    small = copy.copy(disc)
    small.grid = ReferenceGrid(m1 * h1, m2 * h2, m1, m2, ell=disc.grid.ell)
    small.mesh = TriangleMesh(small.grid)
    rng = np.random.default_rng(20261216)
    w = np.empty((3, m1, m2))
    w[0] = 0.02 * h1 * rng.standard_normal((m1, m2))
    w[1] = 0.02 * h2 * rng.standard_normal((m1, m2))
    w[2] = 0.1 * rng.standard_normal((m1, m2))
    b = small.fields(w[0], w[1]).Jn
    M = newton_matrix(small, w, b, 1.0, gauge=False).tocoo()
    M.eliminate_zeros()
    Ns = m1 * m2
    e, f = M.row // Ns, M.col // Ns
    i, j = M.row % Ns, M.col % Ns
    d1 = (j // m2 - i // m2 + m1 // 2) % m1 - m1 // 2
    d2 = (j % m2 - i % m2 + m2 // 2) % m2 - m2 // 2
    stencils = {}
    for ee in range(N_EXTENDED):
        for ff in range(N_EXTENDED):
            sel = (e == ee) & (f == ff)
            if np.any(sel):
                stencils[ee, ff] = np.unique(np.stack((d1[sel], d2[sel]), axis=1), axis=0)
    return stencils


class NewtonPattern:
    """The fixed sparsity pattern of the gauged extended Newton matrix of a discretisation.

    The couplings of the extended system are translation invariant: unknown ``f`` enters
    equation ``e`` at a node through a fixed set of offsets (its stencil), measured once on a
    small copy of the discretisation (:func:`_measured_stencils`, exact derivatives at a random
    state). The pattern is every such entry at every node, the gauge rows (:data:`GAUGE_ROWS`)
    holding their diagonal entry only. A matrix assembled in it (:meth:`assemble`) keeps entries
    that happen to vanish at its state (an exact zero of a difference quotient, a coupling that
    vanishes at the homogeneous state), so every matrix of a run has the same pattern and its
    factorisations can share one analysis (:class:`gelphase.twod.local.pardiso.PardisoLU`).
    It also saves the sort of a COO assembly: each coloured derivative's entries go to
    precomputed positions.
    """

    def __init__(self, disc):
        n1, n2 = disc.shape
        N = n1 * n2
        self.shape = (n1, n2)
        self.stencils = _measured_stencils(disc)
        node = np.arange(N).reshape(n1, n2)
        gauge_rows = {e * N: f * N for e, f in GAUGE_ROWS}
        rows, cols = [], []
        for (e, f), offsets in self.stencils.items():
            for d1, d2 in offsets:
                rows.append(e * N + node.ravel())
                cols.append(f * N + np.roll(node, (-int(d1), -int(d2)), axis=(0, 1)).ravel())
        rows = np.concatenate(rows)
        cols = np.concatenate(cols)
        keep = ~np.isin(rows, list(gauge_rows))
        rows = np.concatenate((rows[keep], list(gauge_rows)))
        cols = np.concatenate((cols[keep], list(gauge_rows.values())))
        size = N_EXTENDED * N
        keys = np.sort(rows.astype(np.int64) * size + cols)
        keys = keys[np.concatenate(([True], keys[1:] != keys[:-1]))]  # offsets that alias on small grids
        self.size = size
        self._keys = keys
        self.indices = (keys % size).astype(np.int32)
        self.indptr = np.searchsorted(keys // size, np.arange(size + 1)).astype(np.int32)
        self.nnz = int(keys.size)
        self._gauge_positions = self._positions(np.array(list(gauge_rows)), np.array(list(gauge_rows.values())))
        self._probes = self._probe_positions(disc, FIELD_REACH, range(N_EXTENDED), range(N_EXTENDED))
        self._darcy_probes = self._probe_positions(disc, [DARCY_REACH] * N_EXTENDED, range(3), (0,))

    def _positions(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        keys = rows.astype(np.int64) * self.size + cols
        pos = np.searchsorted(self._keys, keys)
        pos = np.minimum(pos, self.nnz - 1)
        if not np.array_equal(self._keys[pos], keys):
            raise RuntimeError("NewtonPattern: an entry of a stencil is missing from the pattern")
        return pos

    def _probe_positions(self, disc, reach, fields, equations):
        """Per field and colour: the probed nodes and, per equation, the equation nodes in that
        colour's reach that the stencil couples, with their positions in the pattern."""
        n1, n2 = self.shape
        N = n1 * n2
        node = np.arange(N).reshape(n1, n2)
        i1, i2 = np.divmod(node, n2)
        gauge_rows = {e for e, _ in GAUGE_ROWS}
        out = []
        for f in fields:
            colours = []
            for c1, s1, c2, s2, seen, col_node in _colours(n1, n2, reach[f]):
                q1, q2 = np.divmod(np.where(seen, col_node, 0), n2)
                d1 = (q1 - i1 + n1 // 2) % n1 - n1 // 2
                d2 = (q2 - i2 + n2 // 2) % n2 - n2 // 2
                code = np.where(seen, (d1 + n1) * (2 * n2 + 1) + (d2 + n2), 0)
                per_equation = []
                for e in equations:
                    offsets = self.stencils.get((e, f))
                    if offsets is None:
                        continue
                    allowed = np.zeros((2 * n1 + 1) * (2 * n2 + 1), dtype=bool)
                    allowed[(offsets[:, 0] + n1) * (2 * n2 + 1) + (offsets[:, 1] + n2)] = True
                    coupled = seen & allowed[code]
                    if e in gauge_rows:
                        coupled[0, 0] = False
                    at = np.flatnonzero(coupled)
                    pos = self._positions(e * N + at, f * N + col_node.ravel()[at])
                    per_equation.append((e, at, pos))
                colours.append((c1, s1, c2, s2, per_equation))
            out.append((f, colours))
        return out

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix of this pattern with entries ``data`` (one per pattern entry)."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))

    def assemble(self, disc, w, b, c, derivative: str = "difference") -> sp.csr_matrix:
        """:func:`newton_matrix` (gauged) in this pattern."""
        n1, n2 = self.shape
        if tuple(disc.shape) != self.shape:
            raise ValueError(f"NewtonPattern of a {self.shape} grid used on a {disc.shape} grid")
        W0 = disc.extend(w)
        if derivative == "complex-step":
            b = np.asarray(b, dtype=complex)
        else:
            b = np.asarray(b, dtype=float)
            R0 = disc.extended_residual(W0, b, c)
        data = np.zeros(self.nnz)
        for f, colours in self._probes:
            if derivative == "difference":
                h = DIFFERENCE_STEP * (1.0 + float(np.max(np.abs(W0[f]))))
            for c1, s1, c2, s2, per_equation in colours:
                if derivative == "complex-step":
                    V = np.zeros((N_EXTENDED, n1, n2), dtype=complex)
                    V[f, c1::s1, c2::s2] = 1j * COMPLEX_STEP
                    D = disc.extended_residual(W0 + V, b, c).imag / COMPLEX_STEP
                else:
                    W = W0.copy()
                    W[f, c1::s1, c2::s2] += h
                    D = (disc.extended_residual(W, b, c) - R0) / h
                for e, at, pos in per_equation:
                    data[pos] = D[e].ravel()[at]
        data[self._gauge_positions] = 1.0
        return self.matrix(data)

    def assemble_darcy(self, disc, w) -> sp.csr_matrix:
        """:func:`darcy_matrix` (gauged) in this pattern."""
        w = np.asarray(w, dtype=float)
        data = np.zeros(self.nnz)
        for f, colours in self._darcy_probes:
            for c1, s1, c2, s2, per_equation in colours:
                Z = w.astype(complex)
                Z[f, c1::s1, c2::s2] += 1j * COMPLEX_STEP
                D = -disc.darcy(Z[0], Z[1], Z[2]).imag / COMPLEX_STEP
                for e, at, pos in per_equation:
                    data[pos] = D.ravel()[at]
        return self.matrix(data)
