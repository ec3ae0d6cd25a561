r"""Direct solver for cyclic block-banded matrices (the Newton matrices of the integrator).

Matrix structure and storage
----------------------------
A matrix with ``n`` block rows of size ``b`` and block half-bandwidth ``p`` couples block
row ``i`` to the block columns ``(i + d) mod n`` for ``d = -p .. p``. It is stored as a
float64 array ``blocks`` of shape ``(n, 2p+1, b, b)``::

    A[i*b + r, ((i + d) mod n)*b + q] = blocks[i, d + p, r, q]

so that unknown ``f`` of grid point ``i`` has the global index ``i*b + f``. Distinct
offsets must map to distinct block columns, hence ``n >= 2p + 1``. In scalar terms ``A``
has order ``N = n b``, lower and upper bandwidth ``kl = ku = p b + b - 1`` (8 for
``b = 3, p = 2``), plus two dense ``p b x p b`` corner blocks from the periodic wrap.

Algorithm: frontal Gaussian elimination with partial pivoting
-------------------------------------------------------------
The factorisation is ordinary Gaussian elimination with row partial pivoting (GEPP) of
the whole matrix in its natural column order, organised so that only a small, fixed
amount of data is live at any time:

* The last ``kr = p b`` rows (the *border rows*, the rows of the bottom-left corner) and
  the last ``kc = 2 p b`` columns (the *tail columns*) are treated as dense. Every other
  row and column is banded: row ``r`` has nonzeros only in columns ``r - kl .. r + ku``,
  apart from the top-right corner entries of the first ``p`` block rows, which lie in
  the tail columns, and the border rows, whose entries outside the tail lie in the first
  ``p b`` columns.
* Elimination step ``j`` (column ``j``) only involves the *front*: the ``kl + 1``
  not-yet-pivoted rows that have entered the band so far plus the ``kr`` border rows,
  ``F = kl + 1 + kr`` rows in total (15 for ``b = 3, p = 2``). Each front row is held as
  a window of ``W = kl + ku + 1`` columns ``j .. j + W - 1`` (a circular buffer, so the
  window slides without copying) plus its ``kc`` tail columns. The pivot is the entry of
  largest modulus in column ``j`` among *all* front rows, border rows included, so the
  elimination is true partial pivoting of the full cyclic matrix, with the usual
  backward stability of GEPP; no special property of the matrix (diagonal dominance,
  definiteness, nonsingular interior) is assumed.
* After the rank-one update of the front with the pivot row, the pivot row is written
  out as row ``j`` of ``U`` (``W`` window entries and ``kc`` tail entries), the
  ``F`` multipliers as row ``j`` of ``L``, and the freed front slot receives the next band
  row. Fill-in is confined to the window (pivoting widens ``U`` to ``kl + ku``, as in
  LAPACK's banded LU) and to the tail columns and border rows (the spike of the periodic
  wrap), so the storage is exactly ``N (F + W + kc)`` numbers and the work is
  ``O(N F (W + kc))``, linear in ``n``.
* When the window reaches the tail columns, the remaining ``W + kc`` rows and columns
  form a small dense matrix, factorised by dense GEPP. Matrices too small for a
  frontal phase (``N < W + kc``) are factorised densely altogether.

Handling the periodic corners inside the elimination (an *arrow* ordering with the
border rows kept in the pivot search) costs about as much as a Schur-complement or
Woodbury correction of a banded factorisation - both need the same dense spike of width
``p b`` along the whole band - but, unlike those, it never depends on the non-periodic
band part being well conditioned, which for these operators it need not be.

Rows are equilibrated before elimination: each row is multiplied by the power of two that
brings its largest entry into ``[0.5, 1)``. Powers of two scale without rounding error;
the scaling makes the pivot choice independent of the very different row scales of the
Newton matrices (phi rows ``~ c``, algebraic rows ``~ 1..1e3``).

A pivot is rejected as numerically zero when ``|u_jj| <= pivot_tol * max_i |a_ij|`` (the
maximum over the original, row-equilibrated column ``j``); the factorisation then raises
:class:`SingularMatrixError` naming the pivot. ``pivot_tol = 0`` only rejects exact zeros.

The solve replays the elimination on the right-hand side (forward, ``F`` multipliers per
row) and back-substitutes with ``U`` (``W - 1 + kc`` entries per row); both are compiled
loops over the rows, for one or several right-hand sides at once.

All kernels are compiled with numba (``cache=True``); the first call of a kernel in a
fresh environment compiles it (a few seconds), later processes load the cache.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CyclicBlockBandedLU",
    "SingularMatrixError",
    "DEFAULT_PIVOT_TOL",
    "factorize",
    "matvec",
    "to_sparse",
    "check_blocks",
]

#: default relative pivot tolerance (see :class:`CyclicBlockBandedLU`)
DEFAULT_PIVOT_TOL: float = 1e3 * np.finfo(float).eps

_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: entries of the row-equilibrated front below this modulus (2**-500, about 3e-151) are
#: flushed to zero: the spike of the periodic wrap decays exponentially along the band and
#: would otherwise run through the (very slow) subnormal range
_DROP = 2.0**-500

# status codes returned by the factorisation kernel
_OK, _SINGULAR, _NONFINITE, _ZERO_ROW, _OVERFLOW = 0, 1, 2, 3, 4


class SingularMatrixError(np.linalg.LinAlgError):
    """The matrix is singular to working precision.

    Attributes
    ----------
    pivot : int or None
        Global index (column of the natural ordering) of the rejected pivot, or None when
        the matrix has an identically zero row.
    row : int or None
        Global index of the zero row, if that was the cause.
    ratio : float
        ``|u_jj| / max_i |a_ij|`` of the rejected pivot (0 for an exact zero).
    """

    def __init__(self, message: str, *, pivot: int | None = None, row: int | None = None,
                 ratio: float = 0.0) -> None:
        super().__init__(message)
        self.pivot = pivot
        self.row = row
        self.ratio = ratio


# --------------------------------------------------------------------------- validation
def check_blocks(blocks: ArrayLike) -> tuple[NDArray[np.float64], int, int, int]:
    """Validate cyclic block-banded storage and return it as a C-contiguous float64 array.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        Block storage, ``A[i*b + r, ((i+d) mod n)*b + q] = blocks[i, d+p, r, q]``.

    Returns
    -------
    blocks : ndarray of float64
        The same data, C-contiguous (a copy only if needed).
    n, p, b : int
        Number of block rows, block half-bandwidth and block size.

    Raises
    ------
    TypeError
        For complex input.
    ValueError
        For a wrong shape or ``n < 2p + 1``.
    """
    arr = np.asarray(blocks)
    if np.iscomplexobj(arr):
        raise TypeError("blocks must be real: complex matrices are not supported")
    if arr.ndim != 4:
        raise ValueError(f"blocks must have shape (n, 2p+1, b, b), got shape {arr.shape}")
    n, w, b1, b2 = arr.shape
    if b1 != b2:
        raise ValueError(f"blocks must hold square b x b blocks, got {b1} x {b2} (shape {arr.shape})")
    if b1 < 1:
        raise ValueError(f"block size b must be >= 1, got b = {b1}")
    if w < 3 or w % 2 == 0:
        raise ValueError(
            f"blocks.shape[1] must be 2p+1 with p >= 1 (odd, >= 3), got {w}"
        )
    p = (w - 1) // 2
    if n < 2 * p + 1:
        raise ValueError(
            f"n = {n} block rows is too small for block half-bandwidth p = {p}: "
            f"need n >= 2p+1 = {2 * p + 1}"
        )
    return np.ascontiguousarray(arr, dtype=np.float64), n, p, b1


# --------------------------------------------------------------------------- kernels
_BIG = np.finfo(np.float64).max


@numba.njit(**_JIT)
def _block_scales(blocks, i, equilibrate, rs, colmax, wrap, mx):
    """Row scales of block row i (into rs) and their columns' contribution to colmax.

    ``mx`` is scratch of length b. Returns -1, or ``r`` for the first row with a non-finite entry, or ``b + r`` for the
    first identically zero row of the block.
    """
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    for r in range(b):
        mx[r] = 0.0
    bad = -1
    for d in range(w):
        for r in range(b):
            m = mx[r]
            for q in range(b):
                a = abs(blocks[i, d, r, q])
                if not a <= _BIG:  # inf or NaN
                    bad = r
                m = max(m, a)
            mx[r] = m
    if bad >= 0:
        return bad
    for r in range(b):
        if mx[r] == 0.0:
            return b + r
        rs[i * b + r] = math.ldexp(1.0, -math.frexp(mx[r])[1]) if equilibrate else 1.0
    for d in range(w):
        jb = i + d - p
        if wrap:
            if jb < 0:
                jb += n
            elif jb >= n:
                jb -= n
        for r in range(b):
            s = rs[i * b + r]
            for q in range(b):
                a = abs(blocks[i, d, r, q]) * s
                col = jb * b + q
                colmax[col] = max(colmax[col], a)
    return -1


@numba.njit(**_JIT)
def _dense_lu(T, m, tpiv, colmax, c0, tol):
    """In-place dense GEPP of T[:m, :m] (row-major); returns (status, column, ratio, minratio).

    ``colmax[c0 + k]`` is the reference size of column k for the pivot test.
    """
    minratio = np.inf
    for k in range(m):
        best = -1.0
        ip = k
        for i in range(k, m):
            a = abs(T[i, k])
            if a > best:
                best = a
                ip = i
        ref = colmax[c0 + k]
        ratio = best / ref if ref > 0.0 else 0.0
        if not (best > tol * ref) or ref == 0.0:
            return _SINGULAR, c0 + k, ratio, minratio
        if best == np.inf:
            return _OVERFLOW, c0 + k, ratio, minratio
        if ratio < minratio:
            minratio = ratio
        tpiv[k] = ip
        if ip != k:
            for c in range(m):
                t = T[k, c]
                T[k, c] = T[ip, c]
                T[ip, c] = t
        inv = 1.0 / T[k, k]
        for i in range(k + 1, m):
            T[i, k] *= inv
        for i in range(k + 1, m):
            lik = T[i, k]
            if lik != 0.0:
                for c in range(k + 1, m):
                    T[i, c] -= lik * T[k, c]
    return _OK, -1, 0.0, minratio


@numba.njit(**_JIT)
def _scale_status(code, i, b):
    """Translate a _block_scales code into (status, row)."""
    if code < b:
        return _NONFINITE, i * b + code
    return _ZERO_ROW, i * b + code - b


@numba.njit(**_JIT)
def _factor_kernel(blocks, equilibrate, tol, dense, J0, kl, kr, kc, W, F,
                   rs, colmax, fr, L, U, ipiv, T, tpiv):
    """Factorise; see the module docstring. Returns (status, index, ratio, minratio)."""
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    N = n * b
    Fp = fr.shape[1]
    mxb = np.empty(b)
    for c in range(N):
        colmax[c] = 0.0

    if dense:
        m = N
        for i in range(m):
            for c in range(m):
                T[i, c] = 0.0
        for i in range(n):
            code = _block_scales(blocks, i, equilibrate, rs, colmax, True, mxb)
            if code >= 0:
                st, row = _scale_status(code, i, b)
                return st, row, 0.0, 0.0
            for r in range(b):
                row = i * b + r
                s = rs[row]
                for d in range(w):
                    jb = i + d - p
                    if jb < 0:
                        jb += n
                    elif jb >= n:
                        jb -= n
                    for q in range(b):
                        T[row, jb * b + q] += blocks[i, d, r, q] * s
        return _dense_lu(T, m, tpiv, colmax, 0, tol)

    # ---------------------------------------------------------------- initial front
    tail0 = N - kc
    for pos in range(W + kc):
        for s in range(Fp):
            fr[pos, s] = 0.0
    # band rows 0..kl (block rows 0..p) in slots 0..kl, border rows (block rows n-p..n-1)
    # in slots kl+1..F-1
    for ii in range(2 * p + 1):
        i = ii if ii <= p else n - p + (ii - p - 1)
        code = _block_scales(blocks, i, equilibrate, rs, colmax, True, mxb)
        if code >= 0:
            st, row = _scale_status(code, i, b)
            return st, row, 0.0, 0.0
        for r in range(b):
            s = ii * b + r
            sc = rs[i * b + r]
            for d in range(w):
                jb = i + d - p
                if jb < 0:
                    jb += n
                elif jb >= n:
                    jb -= n
                for q in range(b):
                    col = jb * b + q
                    pos = col if col < W else W + (col - tail0)
                    fr[pos, s] += blocks[i, d, r, q] * sc
    # block row p+1 supplies the first entering rows; every later band block row is scaled
    # (and enters colmax) one block ahead of its first row entering the front
    code = _block_scales(blocks, p + 1, equilibrate, rs, colmax, False, mxb)
    if code >= 0:
        st, row = _scale_status(code, p + 1, b)
        return st, row, 0.0, 0.0
    nscaled = p + 1

    # ---------------------------------------------------------------- frontal phase
    minratio = np.inf
    lrow = np.zeros(Fp)
    # pivot search for column 0
    best = -1.0
    piv = 0
    for s in range(F):
        a = abs(fr[0, s])
        if a > best:
            best = a
            piv = s
    nb = p + 1  # block row and row-in-block of the next entering row, kl + 1
    nr = 0
    jpos = 0
    for j in range(J0):
        ref = colmax[j]
        ratio = best / ref if ref > 0.0 else 0.0
        if not (best > tol * ref) or ref == 0.0:
            return _SINGULAR, j, ratio, minratio
        if best == np.inf:
            return _OVERFLOW, j, ratio, minratio
        if ratio < minratio:
            minratio = ratio
        inv = 1.0 / fr[jpos, piv]
        for s in range(Fp):
            lv = fr[jpos, s] * inv
            lrow[s] = lv if abs(lv) >= _DROP else 0.0
        lrow[piv] = 0.0
        for s in range(Fp):
            L[j, s] = lrow[s]
        ipiv[j] = piv
        U[j, 0] = inv
        # pivot row -> row j of U (entries below _DROP flushed to zero)
        pos = jpos
        for k in range(1, W):
            pos += 1
            if pos == W:
                pos = 0
            u = fr[pos, piv]
            U[j, k] = u if abs(u) >= _DROP else 0.0
        for t in range(kc):
            u = fr[W + t, piv]
            U[j, W + t] = u if abs(u) >= _DROP else 0.0
        # column j + 1 first: it decides the next pivot
        npos = jpos + 1
        if npos == W:
            npos = 0
        u = U[j, 1]
        if u != 0.0:
            for s in range(Fp):
                fr[npos, s] -= lrow[s] * u
        # column j leaves the window, column j + W takes its place; the freed slot
        # receives band row j + kl + 1 (no wrap, no tail entries)
        for s in range(Fp):
            fr[jpos, s] = 0.0
        for pp in range(W + kc):
            fr[pp, piv] = 0.0
        if nr == 0 and nb + 1 <= n - p - 1:
            code = _block_scales(blocks, nb + 1, equilibrate, rs, colmax, False, mxb)
            if code >= 0:
                st, row = _scale_status(code, nb + 1, b)
                return st, row, 0.0, 0.0
            nscaled = nb + 1
        sc = rs[nb * b + nr]
        pos = jpos + ((nb - p) * b - j)
        if pos >= W:
            pos -= W
        for d in range(w):
            for q in range(b):
                fr[pos, piv] = blocks[nb, d, nr, q] * sc
                pos += 1
                if pos == W:
                    pos = 0
        nr += 1
        if nr == b:
            nr = 0
            nb += 1
        # look-ahead: pivot search for column j + 1 before the bulk of the update
        if j + 1 < J0:
            best = -1.0
            pnext = 0
            for s in range(F):
                a = abs(fr[npos, s])
                if a > best:
                    best = a
                    pnext = s
        else:
            pnext = 0
        # rank-one update of the rest of the front
        pos = npos
        for k in range(2, W):
            pos += 1
            if pos == W:
                pos = 0
            u = U[j, k]
            if u != 0.0:
                for s in range(Fp):
                    fr[pos, s] -= lrow[s] * u
        for t in range(kc):
            u = U[j, W + t]
            if u != 0.0:
                for s in range(Fp):
                    fr[W + t, s] -= lrow[s] * u
        piv = pnext
        jpos = npos

    # ---------------------------------------------------------------- dense tail
    m = W + kc
    for i in range(m):
        for c in range(m):
            T[i, c] = 0.0
    for s in range(F):
        pos = J0 % W
        for k in range(W):
            T[s, k] = fr[pos, s]
            pos += 1
            if pos == W:
                pos = 0
        for t in range(kc):
            T[s, W + t] = fr[W + t, s]
    r0 = J0 + kl + 1  # first row not yet used
    for row in range(r0, N - kr):
        i = row // b
        r = row - i * b
        if i > nscaled:
            code = _block_scales(blocks, i, equilibrate, rs, colmax, False, mxb)
            if code >= 0:
                st, rr = _scale_status(code, i, b)
                return st, rr, 0.0, 0.0
            nscaled = i
        ti = F + row - r0
        sc = rs[row]
        col = (i - p) * b
        for d in range(w):
            for q in range(b):
                T[ti, col - J0] = blocks[i, d, r, q] * sc
                col += 1
    st, idx, ratio, mr = _dense_lu(T, m, tpiv, colmax, J0, tol)
    if mr < minratio:
        minratio = mr
    return st, idx, ratio, minratio


@numba.njit(inline="always", **_JIT)
def _dense_solve1(T, m, tpiv, z):
    for k in range(m):
        ip = tpiv[k]
        if ip != k:
            t = z[k]
            z[k] = z[ip]
            z[ip] = t
    for i in range(1, m):
        acc = z[i]
        for k in range(i):
            acc -= T[i, k] * z[k]
        z[i] = acc
    for i in range(m - 1, -1, -1):
        acc = z[i]
        for k in range(i + 1, m):
            acc -= T[i, k] * z[k]
        z[i] = acc / T[i, i]


@numba.njit(**_JIT)
def _solve1_kernel(dense, J0, kl, kr, kc, W, F, rs, L, U, ipiv, T, tpiv, rhs, x):
    """Solve for one right-hand side: x = A^{-1} rhs (rhs and x may be the same array)."""
    N = rs.shape[0]
    if dense:
        z = np.empty(N)
        for i in range(N):
            z[i] = rhs[i] * rs[i]
        _dense_solve1(T, N, tpiv, z)
        for i in range(N):
            x[i] = z[i]
        return
    Fp = L.shape[1]
    m = W + kc
    f = np.zeros(Fp)
    for s in range(F):
        row = s if s <= kl else N - kr + (s - kl - 1)
        f[s] = rhs[row] * rs[row]
    z = np.empty(m)
    zr0 = J0 + kl + 1
    for row in range(zr0, N - kr):  # rows not touched by the frontal phase
        z[F + row - zr0] = rhs[row] * rs[row]
    # forward: replay the elimination; y_j is kept in x[j]
    for j in range(J0):
        piv = ipiv[j]
        yj = f[piv]
        x[j] = yj
        for s in range(Fp):
            f[s] -= L[j, s] * yj
        row = j + kl + 1
        f[piv] = rhs[row] * rs[row]
    for s in range(F):
        z[s] = f[s]
    _dense_solve1(T, m, tpiv, z)
    for k in range(m):
        x[J0 + k] = z[k]
    # backward substitution with the rows of U
    xt = np.empty(kc)
    for t in range(kc):
        xt[t] = x[N - kc + t]
    for j in range(J0 - 1, -1, -1):
        acc = x[j]
        for t in range(kc):
            acc -= U[j, W + t] * xt[t]
        for k in range(W - 1, 1, -1):
            acc -= U[j, k] * x[j + k]
        acc -= U[j, 1] * x[j + 1]
        x[j] = acc * U[j, 0]


@numba.njit(**_JIT)
def _solvem_kernel(dense, J0, kl, kr, kc, W, F, rs, L, U, ipiv, T, tpiv, rhs, x):
    """Solve for several right-hand sides (columns of the C-contiguous rhs (N, nr))."""
    N = rs.shape[0]
    nr = rhs.shape[1]
    if dense:
        z = np.empty(N)
        for c in range(nr):
            for i in range(N):
                z[i] = rhs[i, c] * rs[i]
            _dense_solve1(T, N, tpiv, z)
            for i in range(N):
                x[i, c] = z[i]
        return
    Fp = L.shape[1]
    m = W + kc
    f = np.zeros((Fp, nr))
    for s in range(F):
        row = s if s <= kl else N - kr + (s - kl - 1)
        for c in range(nr):
            f[s, c] = rhs[row, c] * rs[row]
    z = np.empty(m)
    zt = np.empty((m, nr))
    zr0 = J0 + kl + 1
    for row in range(zr0, N - kr):
        for c in range(nr):
            zt[F + row - zr0, c] = rhs[row, c] * rs[row]
    yj = np.empty(nr)
    for j in range(J0):
        piv = ipiv[j]
        for c in range(nr):
            yj[c] = f[piv, c]
            x[j, c] = yj[c]
        for s in range(Fp):
            l = L[j, s]
            if l != 0.0:
                for c in range(nr):
                    f[s, c] -= l * yj[c]
        row = j + kl + 1
        sc = rs[row]
        for c in range(nr):
            f[piv, c] = rhs[row, c] * sc
    for s in range(F):
        for c in range(nr):
            zt[s, c] = f[s, c]
    for c in range(nr):
        for k in range(m):
            z[k] = zt[k, c]
        _dense_solve1(T, m, tpiv, z)
        for k in range(m):
            x[J0 + k, c] = z[k]
    acc = np.empty(nr)
    for j in range(J0 - 1, -1, -1):
        for c in range(nr):
            acc[c] = x[j, c]
        for t in range(kc):
            u = U[j, W + t]
            if u != 0.0:
                for c in range(nr):
                    acc[c] -= u * x[N - kc + t, c]
        for k in range(1, W):
            u = U[j, k]
            if u != 0.0:
                for c in range(nr):
                    acc[c] -= u * x[j + k, c]
        inv = U[j, 0]
        for c in range(nr):
            x[j, c] = acc[c] * inv


@numba.njit(**_JIT)
def _matvec1_kernel(blocks, x, y):
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    for i in range(n):
        for r in range(b):
            acc = 0.0
            for d in range(w):
                jb = i + d - p
                if jb < 0:
                    jb += n
                elif jb >= n:
                    jb -= n
                for q in range(b):
                    acc += blocks[i, d, r, q] * x[jb * b + q]
            y[i * b + r] = acc


@numba.njit(**_JIT)
def _matvecm_kernel(blocks, x, y):
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    nr = x.shape[1]
    for i in range(n):
        for r in range(b):
            for c in range(nr):
                y[i * b + r, c] = 0.0
        for d in range(w):
            jb = i + d - p
            if jb < 0:
                jb += n
            elif jb >= n:
                jb -= n
            for r in range(b):
                for q in range(b):
                    a = blocks[i, d, r, q]
                    for c in range(nr):
                        y[i * b + r, c] += a * x[jb * b + q, c]


# --------------------------------------------------------------------------- public API
def matvec(blocks: ArrayLike, x: ArrayLike, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Product ``A @ x`` of a cyclic block-banded matrix with a vector or matrix.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        The matrix in block storage (see the module docstring).
    x : array_like, shape (n*b,) or (n*b, m)
        Vector or matrix of column vectors.
    out : ndarray, optional
        C-contiguous float64 array of the shape of ``x`` to receive the result (must not
        share memory with ``x``).

    Returns
    -------
    ndarray
        ``A @ x``, of the shape of ``x``.
    """
    blocks, n, p, b = check_blocks(blocks)
    N = n * b
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim not in (1, 2) or x.shape[0] != N:
        raise ValueError(f"x must have shape ({N},) or ({N}, m), got shape {x.shape}")
    if out is None:
        out = np.empty_like(x)
    elif out.shape != x.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {x.shape}")
    elif np.shares_memory(out, x):
        raise ValueError("out must not share memory with x")
    if x.ndim == 1:
        _matvec1_kernel(blocks, x, out)
    else:
        _matvecm_kernel(blocks, x, out)
    return out


def to_sparse(blocks: ArrayLike) -> sp.csr_matrix:
    """The cyclic block-banded matrix as a scipy CSR matrix (reference and tests).

    All ``n (2p+1) b^2`` stored entries become structural entries (explicit zeros are
    kept), so the sparsity pattern depends only on ``(n, p, b)``.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)

    Returns
    -------
    scipy.sparse.csr_matrix
        Matrix of shape ``(n*b, n*b)``.
    """
    blocks, n, p, b = check_blocks(blocks)
    w = 2 * p + 1
    i = np.arange(n).reshape(n, 1, 1, 1)
    d = np.arange(w).reshape(1, w, 1, 1)
    r = np.arange(b).reshape(1, 1, b, 1)
    q = np.arange(b).reshape(1, 1, 1, b)
    rows = np.broadcast_to(i * b + r, blocks.shape).ravel()
    cols = np.broadcast_to(((i + d - p) % n) * b + q, blocks.shape).ravel()
    N = n * b
    return sp.csr_matrix((blocks.ravel(), (rows, cols)), shape=(N, N))


class CyclicBlockBandedLU:
    """LU factorisation with partial pivoting of a cyclic block-banded matrix.

    Factor once, then :meth:`solve` any number of times. See the module docstring for the
    algorithm (frontal Gaussian elimination with partial pivoting over band and border
    rows; linear cost and storage in ``n``).

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        The matrix, ``A[i*b + r, ((i+d) mod n)*b + q] = blocks[i, d+p, r, q]``; requires
        ``n >= 2p + 1``. Not modified and not referenced after the factorisation.
    pivot_tol : float, optional
        Relative pivot tolerance: a pivot with ``|u_jj| <= pivot_tol * max_i |a_ij|`` (the
        largest modulus in column ``j`` of the row-equilibrated matrix) is treated as
        zero and :class:`SingularMatrixError` is raised. ``0`` rejects exact zeros only.
        Default :data:`DEFAULT_PIVOT_TOL` (``1e3`` machine epsilons).
    equilibrate : bool, optional
        Scale every row by a power of two to largest modulus in ``[0.5, 1)`` before the
        elimination (default True; exact in floating point).

    Raises
    ------
    ValueError
        Bad shape, ``n < 2p + 1``, or non-finite entries.
    SingularMatrixError
        The matrix is singular to working precision (a
        :class:`numpy.linalg.LinAlgError`); the message names the pivot.

    Attributes
    ----------
    n, p, b : int
        Block rows, block half-bandwidth, block size.
    shape : tuple of int
        ``(n*b, n*b)``.
    min_pivot_ratio : float
        Smallest ``|u_jj| / max_i |a_ij|`` met (a cheap indicator of near-singularity).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> blocks = rng.standard_normal((50, 5, 3, 3))
    >>> lu = CyclicBlockBandedLU(blocks)
    >>> rhs = rng.standard_normal(150)
    >>> x = lu.solve(rhs)
    >>> bool(np.allclose(matvec(blocks, x), rhs))
    True
    """

    def __init__(self, blocks: ArrayLike, *, pivot_tol: float = DEFAULT_PIVOT_TOL,
                 equilibrate: bool = True) -> None:
        pivot_tol = float(pivot_tol)
        if not (math.isfinite(pivot_tol) and 0.0 <= pivot_tol < 1.0):
            raise ValueError(f"pivot_tol = {pivot_tol} is out of range: 0 <= pivot_tol < 1")
        self.pivot_tol = pivot_tol
        self.equilibrate = bool(equilibrate)
        self._layout: tuple[int, int, int] | None = None
        self._valid = False
        self.refactor(blocks)

    # ------------------------------------------------------------------ storage
    def _allocate(self, n: int, p: int, b: int) -> None:
        N = n * b
        kl = p * b + b - 1
        W = 2 * kl + 1
        kr = p * b
        kc = 2 * p * b
        F = kl + 1 + kr
        Fp = (F + 7) // 8 * 8
        dense = N < W + kc
        J0 = 0 if dense else N - kc - W
        m = N if dense else W + kc
        self.n, self.p, self.b = n, p, b
        self._kl, self._W, self._kr, self._kc, self._F = kl, W, kr, kc, F
        self._dense, self._J0 = dense, J0
        self._rs = np.empty(N)
        self._colmax = np.empty(N)
        self._fr = np.empty((W + kc, Fp))
        self._L = np.empty((J0, Fp))
        self._U = np.empty((J0, W + kc))
        self._ipiv = np.empty(J0, dtype=np.int64)
        self._T = np.empty((m, m))
        self._tpiv = np.empty(m, dtype=np.int64)
        self._layout = (n, p, b)

    def refactor(self, blocks: ArrayLike) -> None:
        """Factorise a new matrix, reusing the storage when ``(n, p, b)`` is unchanged.

        Parameters
        ----------
        blocks : array_like, shape (n, 2p+1, b, b)
            The new matrix.

        Raises
        ------
        ValueError, SingularMatrixError
            As for the constructor; after an error the object holds no factorisation.
        """
        blocks, n, p, b = check_blocks(blocks)
        if self._layout != (n, p, b):
            self._allocate(n, p, b)
        self._valid = False
        st, idx, ratio, minratio = _factor_kernel(
            blocks, self.equilibrate, self.pivot_tol, self._dense, self._J0, self._kl,
            self._kr, self._kc, self._W, self._F, self._rs, self._colmax, self._fr,
            self._L, self._U, self._ipiv, self._T, self._tpiv,
        )
        if st != _OK:
            self._raise(st, int(idx), float(ratio))
        self.min_pivot_ratio = float(minratio)
        self._valid = True

    def _raise(self, st: int, idx: int, ratio: float) -> None:
        b = self.b
        where = f"grid point {idx // b}, unknown {idx % b}"
        if st == _NONFINITE:
            raise ValueError(f"blocks contains non-finite values (row {idx}: {where})")
        if st == _ZERO_ROW:
            raise SingularMatrixError(
                f"matrix is singular: row {idx} ({where}) is identically zero", row=idx
            )
        if st == _OVERFLOW:
            raise SingularMatrixError(
                f"elimination overflowed at pivot {idx} ({where})", pivot=idx, ratio=ratio
            )
        raise SingularMatrixError(
            f"matrix is singular to working precision: pivot {idx} ({where}) has "
            f"|u_jj| = {ratio:.3e} * max|A[:, {idx}]|, not above pivot_tol = {self.pivot_tol:.3e}",
            pivot=idx, ratio=ratio,
        )

    # ------------------------------------------------------------------ use
    @property
    def shape(self) -> tuple[int, int]:
        N = self.n * self.b
        return (N, N)

    @property
    def nbytes(self) -> int:
        """Bytes held by the factorisation."""
        return sum(a.nbytes for a in (self._rs, self._colmax, self._fr, self._L, self._U,
                                      self._ipiv, self._T, self._tpiv))

    def solve(self, rhs: ArrayLike, *, out: NDArray[np.float64] | None = None,
              overwrite_rhs: bool = False) -> NDArray[np.float64]:
        """Solve ``A x = rhs``.

        Parameters
        ----------
        rhs : array_like, shape (n*b,) or (n*b, m)
            One right-hand side, or ``m`` right-hand sides as columns.
        out : ndarray, optional
            C-contiguous float64 array of the shape of ``rhs`` for the solution (may be
            ``rhs`` itself).
        overwrite_rhs : bool, optional
            Write the solution into ``rhs`` if it is a C-contiguous float64 array
            (saves one allocation).

        Returns
        -------
        ndarray
            The solution ``x``, of the shape of ``rhs``.
        """
        if not self._valid:
            raise RuntimeError("no valid factorisation: the last refactor() failed")
        N = self.n * self.b
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        if rhs.ndim not in (1, 2) or rhs.shape[0] != N:
            raise ValueError(f"rhs must have shape ({N},) or ({N}, m), got shape {rhs.shape}")
        if out is None:
            out = rhs if overwrite_rhs else np.empty_like(rhs)
        elif out.shape != rhs.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous float64 array of shape {rhs.shape}")
        if rhs.ndim == 2 and rhs.shape[1] == 0:
            return out
        if out is not rhs and np.shares_memory(out, rhs):
            rhs = rhs.copy()
        args = (self._dense, self._J0, self._kl, self._kr, self._kc, self._W, self._F,
                self._rs, self._L, self._U, self._ipiv, self._T, self._tpiv, rhs, out)
        if rhs.ndim == 1:
            _solve1_kernel(*args)
        else:
            _solvem_kernel(*args)
        return out

    def __repr__(self) -> str:
        return (f"CyclicBlockBandedLU(n={self.n}, p={self.p}, b={self.b}, "
                f"{'dense' if self._dense else 'frontal'}, {self.nbytes / 1e6:.1f} MB)")


def factorize(blocks: ArrayLike, *, pivot_tol: float = DEFAULT_PIVOT_TOL,
              equilibrate: bool = True) -> CyclicBlockBandedLU:
    """Factorise a cyclic block-banded matrix; shorthand for :class:`CyclicBlockBandedLU`."""
    return CyclicBlockBandedLU(blocks, pivot_tol=pivot_tol, equilibrate=equilibrate)
