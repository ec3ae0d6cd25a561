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
``b = 3, p = 2``) and two dense ``p b x p b`` corner blocks from the periodic wrap.

Algorithm: frontal Gaussian elimination with partial pivoting
-------------------------------------------------------------
The factorisation is ordinary Gaussian elimination with row partial pivoting (GEPP) of
the whole cyclic matrix in its natural column order. It is organised so that only a
small, fixed amount of data is live at any time:

* The last ``kr = p b`` rows (the *border rows*: the rows of the bottom-left corner) and
  the last ``kc = 2 p b`` columns (the *tail columns*) are kept dense. Every other row is
  banded, row ``r`` having entries in columns ``r - kl .. r + ku`` only, except the first
  ``p`` block rows, whose top-right corner entries lie in the tail columns. The border
  rows have entries in the first ``p b`` columns and in the tail columns only.
* Step ``j`` eliminates column ``j``. The only rows with entries in column ``j`` are the
  *front*: the ``kl + 1`` band rows that have entered and are not yet pivotal, plus the
  ``kr`` border rows (rows displaced by pivoting simply stay in the front), ``F = kl + 1 +
  kr`` rows in all (15 for ``b = 3, p = 2``). Each front row is stored as a window of
  ``W = kl + ku + 1`` columns ``j .. j + W - 1`` - a circular buffer, so the window slides
  without copying - and its ``kc`` tail columns, column-major, so that the rank-one update
  of a column of the front is one short vector operation.
* The pivot of column ``j`` is the entry of largest modulus among *all* front rows, border
  rows included. This is exactly GEPP of the full matrix, with its usual backward
  stability; nothing is assumed about the matrix (no diagonal dominance, definiteness or
  nonsingular non-periodic part). Fill is confined to the window (pivoting widens ``U``
  to ``kl + ku`` as in LAPACK's banded LU), to the tail columns and to the border rows
  (the spike of the periodic wrap). Work is ``O(N F (W + kc))`` and storage at most
  ``N (F + 1 + W + kc)`` numbers, both linear in ``n``.
* The next band row enters a spare slot, and the slot of the pivot row becomes the spare
  slot of the next step; column ``j + 1`` is updated and searched for its pivot before
  the rest of the front is updated, which keeps the serial dependence from one step to
  the next short.
* The factors are stored packed, in elimination order, because the solves are limited by
  memory traffic: row ``j`` of ``U`` is ``1 / u_jj``, its window entries up to the last
  nonzero one and, only if one of them is nonzero, its ``kc`` tail entries; column ``j``
  of ``L`` is the list of its nonzero multipliers with their front slots. For the Newton
  matrices this is about half of the dense layout (the spike decays, and where no rows
  are interchanged ``U`` has only ``ku`` entries per row).
* When the window reaches the tail columns, the remaining ``W + kc`` rows and columns
  form a small dense matrix, factorised by dense GEPP. Matrices too small for a frontal
  phase (``N < W + kc``) are factorised densely altogether.

Keeping the border rows in the pivot search (an *arrow* ordering of the periodic corners)
costs about as much as a Schur-complement (bordering) or Woodbury correction of a banded
factorisation - all of them carry the same dense spike along the band - but, unlike them,
it does not need the non-periodic band part to be well conditioned, which for these
operators (e.g. an anti-diffusive fourth-order symbol that changes sign) it need not be.

The spike decays exponentially along the band for most matrices; entries of the
row-equilibrated front below ``2**-500`` (about ``3e-151``) are flushed to zero, which
keeps the arithmetic out of the very slow subnormal range at a perturbation far below
rounding.

Scaling and singularity
-----------------------
Every row is scaled by the power of two that brings its largest modulus into
``[0.5, 1)`` (exact in floating point), so the pivot choice does not depend on the very
different row scales of the Newton matrices (phi rows ``~ c``, algebraic rows
``~ 1 .. 1e3``). A pivot is rejected as numerically zero when ``|u_jj| <= pivot_tol *
max_i |a_ij|``, the maximum over column ``j`` of the scaled matrix; the factorisation then
raises :class:`SingularMatrixError` naming the pivot. Since scaled entries are below 1,
the column maximum is only computed for pivots below ``pivot_tol``.

Solving
-------
The solve replays the elimination on the right-hand side (at most ``F`` multipliers per
row) and back-substitutes with ``U`` (at most ``W - 1 + kc`` entries per row); several
right-hand sides are processed four at a time. All kernels are compiled with numba
(``cache=True``): the first call in a fresh environment compiles them (a few seconds),
later processes load the cache. Compiled callers can call the one-vector solve
:func:`solve_kernel` directly with :meth:`CyclicBlockBandedLU.kernel_args`.

Precision of the factors
------------------------
``CyclicBlockBandedLU(blocks, dtype=np.float32)`` runs the elimination in float32 and
stores the factors (``L``, ``U``, the dense tail) in float32; the row scales stay float64
(they are powers of two up to ``2**1022``). The same kernels serve both precisions: numba
compiles one specialisation per dtype of the front and factor arrays, and the flush
threshold (``2**-500`` for float64, ``2**-63`` for float32: products of two kept entries
stay normal numbers) and the default pivot tolerance (1000 machine epsilons of the
precision) follow the dtype. The solves read the float32 factors but take and return
float64 vectors and accumulate in float64, so a solve is the exact solution of a matrix
within float32 rounding (times the growth of the elimination) of ``A`` and costs half the
memory traffic for the factors. That is what a Newton iteration with its residual in
float64 needs (iterative refinement: :mod:`gelphase.integrators.bdf` uses it with a
fallback to float64 factors where the iteration does not converge).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, DTypeLike, NDArray

__all__ = [
    "CyclicBlockBandedLU",
    "FACTOR_DTYPES",
    "SingularMatrixError",
    "DEFAULT_PIVOT_TOL",
    "DEFAULT_PIVOT_TOL_FLOAT32",
    "check_blocks",
    "factorize",
    "matvec",
    "solve_kernel",
    "to_sparse",
]

#: default relative pivot tolerance (see :class:`CyclicBlockBandedLU`)
DEFAULT_PIVOT_TOL: float = 1e3 * float(np.finfo(np.float64).eps)
#: default relative pivot tolerance of a float32 factorisation (1000 float32 epsilons)
DEFAULT_PIVOT_TOL_FLOAT32: float = 1e3 * float(np.finfo(np.float32).eps)

_JIT = dict(cache=True, nogil=True, error_model="numpy")
# The solves may reassociate the sums of the back substitution (every summation order is
# backward stable), which lets the compiler vectorise them.
_JIT_SOLVE = dict(_JIT, fastmath={"reassoc", "contract"})

_U64 = numba.uint64  # unsigned indices: no negative-index wraparound code in hot loops
_BIG = float(np.finfo(np.float64).max)
#: entries of the row-equilibrated front below this modulus are flushed to zero, per storage
#: precision of the factors: products of two kept entries (``>= drop**2``) stay normal numbers
_DROP = {np.dtype(np.float64): 2.0**-500, np.dtype(np.float32): 2.0**-63}
#: storage precisions of the factors
FACTOR_DTYPES = (np.dtype(np.float64), np.dtype(np.float32))

# status codes of the kernels
_OK, _SINGULAR, _NONFINITE, _ZERO_ROW, _OVERFLOW = 0, 1, 2, 3, 4


class SingularMatrixError(np.linalg.LinAlgError):
    """The matrix is singular to working precision.

    Attributes
    ----------
    pivot : int or None
        Global index of the rejected pivot (the column ``j`` being eliminated, i.e.
        unknown ``j % b`` of grid point ``j // b``), or None for an identically zero row.
    row : int or None
        Global index of the identically zero row, if that was the cause.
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
    """Validate cyclic block-banded storage; return it C-contiguous as float64.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        Block storage, ``A[i*b + r, ((i+d) mod n)*b + q] = blocks[i, d+p, r, q]``.

    Returns
    -------
    blocks : ndarray of float64
        The same data, C-contiguous (copied only if needed).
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
        raise ValueError(
            f"blocks must hold square b x b blocks, got {b1} x {b2} (shape {arr.shape})"
        )
    if b1 < 1:
        raise ValueError(f"block size b must be >= 1, got b = {b1}")
    if w < 3 or w % 2 == 0:
        raise ValueError(f"blocks.shape[1] must be 2p+1 with p >= 1 (odd, >= 3), got {w}")
    p = (w - 1) // 2
    if n < 2 * p + 1:
        raise ValueError(
            f"n = {n} block rows is too small for block half-bandwidth p = {p}: "
            f"need n >= 2p+1 = {2 * p + 1}"
        )
    return np.ascontiguousarray(arr, dtype=np.float64), n, p, b1


# --------------------------------------------------------------------------- kernels
@numba.njit(**_JIT)
def _row_scales(blocks, rs):
    """Power-of-two row scales: ``rs[row] * max_q |A[row, q]|`` lies in [0.5, 1).

    (Below 0.5, but still below 1, only for a row whose largest entry is subnormal.)

    Returns ``(status, row)``: ``_OK``, or ``_NONFINITE`` / ``_ZERO_ROW`` and the first
    offending row.
    """
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    bb = b * b
    flat = blocks.reshape(n, w * bb)
    fb = np.empty(1)
    ib = fb.view(np.int64)
    for i in range(n):
        for r in range(b):
            m = 0.0
            nan = False
            for d in range(w):
                base = d * bb + r * b
                for q in range(b):
                    a = abs(flat[i, base + q])
                    nan |= a != a
                    m = max(m, a)
            row = i * b + r
            if nan or m > _BIG:
                return _NONFINITE, row
            if m == 0.0:
                return _ZERO_ROW, row
            # m in [2^(e-1023), 2^(e-1022)) for the biased exponent e of a normal m; the
            # scale is 2^(1022 - e), subnormal for e >= 2045, 2^1022 for a subnormal m
            fb[0] = m
            e = (ib[0] >> 52) & 0x7FF
            if e == 0:
                ib[0] = 2045 << 52
            elif e <= 2044:
                ib[0] = (2045 - e) << 52
            else:
                ib[0] = 1 << (2096 - e)
            rs[row] = fb[0]
    return _OK, -1


@numba.njit(**_JIT)
def _colmax(blocks, rs, col):
    """Largest modulus in column ``col`` of the row-scaled matrix."""
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    jb = col // b
    q = col - jb * b
    m = 0.0
    for d in range(w):
        i = jb - (d - p)
        if i < 0:
            i += n
        elif i >= n:
            i -= n
        for r in range(b):
            m = max(m, abs(blocks[i, d, r, q]) * rs[i * b + r])
    return m


@numba.njit(inline="always", **_JIT)
def _check_pivot(best, tol, blocks, rs, col):
    """Pivot test; returns (status, ratio). Scaled entries are < 1, so best > tol passes."""
    if best > tol and best <= _BIG:
        return _OK, 1.0
    if best > _BIG:
        return _OVERFLOW, np.inf
    ref = _colmax(blocks, rs, col)
    ratio = best / ref if ref > 0.0 else 0.0
    if ref > 0.0 and best > tol * ref:
        return _OK, ratio
    return _SINGULAR, max(ratio, 0.0)


@numba.njit(**_JIT)
def _dense_lu(T, m, tpiv, blocks, rs, c0, tol):
    """In-place dense GEPP of T[:m, :m] whose column k is global column c0 + k.

    Returns ``(status, column, ratio, min_pivot)``.
    """
    minpiv = np.inf
    for k in range(m):
        best = -1.0
        ip = k
        for i in range(k, m):
            a = abs(T[i, k])
            if a > best:
                best = a
                ip = i
        st, ratio = _check_pivot(best, tol, blocks, rs, c0 + k)
        if st != _OK:
            return st, c0 + k, ratio, minpiv
        minpiv = min(minpiv, best)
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
    for i in range(m):
        for c in range(m):
            if not abs(T[i, c]) <= _BIG:  # inf or NaN: only after an overflow
                return _OVERFLOW, c0 + min(i, c), np.nan, minpiv
    return _OK, -1, 0.0, minpiv


@numba.njit(inline="always", **_JIT)
def _argmax_abs(fr, pos, Fp):
    """Largest ``|fr[pos, s]|`` over the slots and its first slot (two interleaved chains).

    ``pos`` and ``Fp`` (even) are unsigned; the slot is returned unsigned.
    """
    b0 = -1.0
    p0 = _U64(0)
    b1 = -1.0
    p1 = _U64(1)
    for h in range(Fp // _U64(2)):
        s = h + h
        a = abs(fr[pos, s])
        if a > b0:
            b0 = a
            p0 = s
        a = abs(fr[pos, s + _U64(1)])
        if a > b1:
            b1 = a
            p1 = s + _U64(1)
    if b1 > b0 or (b1 == b0 and p1 < p0):
        return b1, p1
    return b0, p0


@numba.njit(**_JIT)
def _factor_kernel(blocks, tol, drop, dense, J0, kl, kr, kc, W, F, rs, fr, Lv, Ls, lcnt, Uf,
                   ulen, ipiv, T, tpiv):
    """Factorise after :func:`_row_scales`; see the module docstring.

    One kernel for both storage precisions: the front ``fr``, the factors ``Lv``, ``Uf`` and
    the dense tail ``T`` are float64 or float32 arrays (numba compiles one specialisation per
    dtype), and so is the elimination arithmetic; ``drop`` is the flush threshold of that
    precision.

    Returns ``(status, index, ratio, min_pivot, spare, nL, nU)``; ``spare`` is the empty
    front slot at the end of the frontal phase, ``nL`` and ``nU`` the used lengths of the
    packed factors.
    """
    n = blocks.shape[0]
    w = blocks.shape[1]
    b = blocks.shape[2]
    p = (w - 1) // 2
    N = n * b
    Fp = fr.shape[1]

    if dense:
        for i in range(N):
            for c in range(N):
                T[i, c] = 0.0
        for i in range(n):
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
        st, idx, ratio, mp = _dense_lu(T, N, tpiv, blocks, rs, J0, tol)  # J0 = 0 here
        return st, idx, ratio, mp, np.int64(0), np.int64(0), np.int64(0)

    # ---------------------------------------------------------------- initial front
    # band rows 0..kl in slots 0..kl, border rows N-kr..N-1 in slots kl+1..F-1; slot F
    # is the spare slot that receives the next entering row
    tail0 = N - kc
    for pos in range(W + kc):
        for s in range(Fp):
            fr[pos, s] = 0.0
    for s in range(F):
        row = s if s <= kl else N - kr + (s - kl - 1)
        i = row // b
        r = row - i * b
        sc = rs[row]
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

    # ---------------------------------------------------------------- frontal phase
    minpiv = np.inf
    lrow = np.zeros(Fp, dtype=fr.dtype)  # multipliers, in the precision of the front
    Fu = _U64(Fp)
    Wu = _U64(W)
    Wku = _U64(W + kc)
    bu = _U64(b)
    wu = _U64(w)
    spare = _U64(F)
    best, piv = _argmax_abs(fr, _U64(0), Fu)
    jpos = _U64(0)
    nb = p + 1  # block row and row in block of the next entering row, j + kl + 1
    nr = 0
    lo = _U64(0)  # used lengths of the packed L and U
    uo = _U64(0)
    for j in range(J0):
        st, ratio = _check_pivot(best, tol, blocks, rs, j)
        if st != _OK:
            return st, j, ratio, minpiv, np.int64(0), np.int64(0), np.int64(0)
        minpiv = min(minpiv, best)
        ju = _U64(j)
        inv = 1.0 / fr[jpos, piv]
        nan = False
        for s in range(Fu):
            lv = fr[jpos, s] * inv
            nan |= lv != lv
            lrow[s] = lv if abs(lv) >= drop else 0.0
        lrow[piv] = 0.0
        l0 = lo
        for s in range(Fu):
            lv = lrow[s]
            Lv[lo] = lv  # packed (slot, multiplier) pairs; zeros are overwritten
            Ls[lo] = s
            lo += _U64(lv != 0.0)
            fr[jpos, s] = 0.0  # column j leaves; its position now holds column j + W
        lcnt[ju] = lo - l0
        ipiv[ju] = piv
        Uf[uo] = inv
        # band row j + kl + 1 enters the spare slot (no wrap, no tail entries)
        sc = rs[nb * b + nr]
        pos = jpos + _U64((nb - p) * b - j)
        if pos >= Wu:
            pos -= Wu
        nbu = _U64(nb)
        nru = _U64(nr)
        for d in range(wu):
            for q in range(bu):
                fr[pos, spare] = blocks[nbu, d, nru, q] * sc
                pos += _U64(1)
                if pos == Wu:
                    pos = _U64(0)
        nr += 1
        if nr == b:
            nr = 0
            nb += 1
        # column j + 1 first, then its pivot search (look-ahead)
        npos = jpos + _U64(1)
        if npos == Wu:
            npos = _U64(0)
        kmax = _U64(0)
        u = fr[npos, piv]
        if abs(u) >= drop:
            Uf[uo + _U64(1)] = u
            kmax = _U64(1)
            for s in range(Fu):
                fr[npos, s] -= lrow[s] * u
        else:
            Uf[uo + _U64(1)] = 0.0
            nan |= u != u
        fr[npos, piv] = 0.0
        if j + 1 < J0:
            nbest, pnext = _argmax_abs(fr, npos, Fu)
        else:
            nbest, pnext = 0.0, _U64(0)
        # rank-one update of the rest of the front with the pivot row
        pos = npos
        for k in range(_U64(2), Wu):
            pos += _U64(1)
            if pos == Wu:
                pos = _U64(0)
            u = fr[pos, piv]
            if abs(u) >= drop:
                Uf[uo + k] = u
                kmax = k
                for s in range(Fu):
                    fr[pos, s] -= lrow[s] * u
            else:
                Uf[uo + k] = 0.0
                nan |= u != u
        # packed row of U: 1/pivot, window entries 1..kmax, tail entries if any nonzero
        tb = uo + _U64(1) + kmax - Wu
        tnz = False
        for t in range(Wu, Wku):
            u = fr[t, piv]
            if abs(u) >= drop:
                Uf[tb + t] = u
                tnz = True
                for s in range(Fu):
                    fr[t, s] -= lrow[s] * u
            else:
                Uf[tb + t] = 0.0
                nan |= u != u
        if nan:  # only after an overflow (inf - inf): the input is finite
            return _OVERFLOW, j, np.nan, minpiv, np.int64(0), np.int64(0), np.int64(0)
        ulen[ju] = kmax + (Wu if tnz else _U64(0))
        uo += _U64(1) + kmax + (_U64(kc) if tnz else _U64(0))
        for pp in range(Wku):
            fr[pp, piv] = 0.0
        spare = piv
        piv = pnext
        best = nbest
        jpos = npos

    # ---------------------------------------------------------------- dense tail
    m = W + kc
    for i in range(m):
        for c in range(m):
            T[i, c] = 0.0
    ti = 0
    for s in range(F + 1):
        if s == spare:
            continue
        pos = J0 % W
        for k in range(W):
            T[ti, k] = fr[pos, s]
            pos += 1
            if pos == W:
                pos = 0
        for t in range(kc):
            T[ti, W + t] = fr[W + t, s]
        ti += 1
    for row in range(J0 + kl + 1, N - kr):
        i = row // b
        r = row - i * b
        sc = rs[row]
        col = (i - p) * b - J0
        for d in range(w):
            for q in range(b):
                T[ti, col] = blocks[i, d, r, q] * sc
                col += 1
        ti += 1
    st, idx, ratio, mp = _dense_lu(T, m, tpiv, blocks, rs, J0, tol)
    return st, idx, ratio, min(minpiv, mp), np.int64(spare), np.int64(lo), np.int64(uo)


@numba.njit(inline="always", **_JIT)
def _dense_solve1(T, m, tpiv, z):
    """Solve in place on z with the dense LU of T[:m, :m] (row interchanges tpiv)."""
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


@numba.njit(**_JIT_SOLVE)
def _solve1_kernel(dense, J0, kl, kr, kc, W, F, spare_end, nU, rs, Lv, Ls, lcnt, Uf, ulen,
                   ipiv, T, tpiv, rhs, x):
    """Solve for one right-hand side: x = A^{-1} rhs (rhs and x may be the same array).

    ``rhs`` and ``x`` are float64 and so is all arithmetic; the factors ``Lv``, ``Uf``, ``T``
    are read in their storage precision (float64 or float32: one specialisation each).
    """
    N = rs.shape[0]
    if dense:
        z = np.empty(N)
        for i in range(N):
            z[i] = rhs[i] * rs[i]
        _dense_solve1(T, N, tpiv, z)
        for i in range(N):
            x[i] = z[i]
        return
    Fp = 8 * ((F + 8) // 8)
    m = W + kc
    f = np.zeros(Fp)
    for s in range(F):
        row = s if s <= kl else N - kr + (s - kl - 1)
        f[s] = rhs[row] * rs[row]
    z = np.empty(m)
    zr0 = J0 + kl + 1
    for row in range(zr0, N - kr):  # rows not touched by the frontal phase
        z[F + row - zr0] = rhs[row] * rs[row]
    # forward: replay the elimination on the right-hand side; y_j is kept in x[j]
    spare = _U64(F)
    row = _U64(kl + 1)
    lo = _U64(0)
    for j in range(_U64(J0)):
        piv = _U64(ipiv[j])
        yj = f[piv]
        x[j] = yj
        for k in range(lo, lo + _U64(lcnt[j])):
            f[_U64(Ls[k])] -= Lv[k] * yj
        lo += _U64(lcnt[j])
        f[spare] = rhs[row] * rs[row]
        f[piv] = 0.0
        spare = piv
        row += _U64(1)
    ti = 0
    for s in range(F + 1):
        if s != spare_end:
            z[ti] = f[s]
            ti += 1
    _dense_solve1(T, m, tpiv, z)
    for k in range(m):
        x[J0 + k] = z[k]
    # backward substitution with the packed rows of U (walked from the end)
    Wu = _U64(W)
    kcu = _U64(kc)
    xt = np.empty(kc)
    for t in range(kc):
        xt[t] = x[N - kc + t]
    j = _U64(J0)
    uo = _U64(nU)
    for _ in range(J0):
        j -= _U64(1)
        code = _U64(ulen[j])
        tail = code >= Wu
        kmax = code - Wu if tail else code
        uo -= _U64(1) + kmax + (kcu if tail else _U64(0))
        acc = 0.0
        if tail:
            tb = uo + _U64(1) + kmax
            for t in range(kcu):
                acc += Uf[tb + t] * xt[t]
        for k in range(_U64(2), kmax + _U64(1)):
            acc += Uf[uo + k] * x[j + k]
        u1 = Uf[uo + _U64(1)] if kmax > _U64(0) else 0.0
        x[j] = (x[j] - acc - u1 * x[j + _U64(1)]) * Uf[uo]


#: the compiled one-vector solve, ``solve_kernel(*lu.kernel_args(), rhs, x)`` (numba callers)
solve_kernel = _solve1_kernel


@numba.njit(**_JIT_SOLVE)
def _solve4_kernel(dense, J0, kl, kr, kc, W, F, spare_end, nU, rs, Lv, Ls, lcnt, Uf, ulen,
                   ipiv, T, tpiv, x):
    """Solve in place for four right-hand sides, the columns of the C-contiguous x (N, 4)."""
    N = rs.shape[0]
    if dense:
        z = np.empty(N)
        for c in range(4):
            for i in range(N):
                z[i] = x[i, c] * rs[i]
            _dense_solve1(T, N, tpiv, z)
            for i in range(N):
                x[i, c] = z[i]
        return
    Fp = 8 * ((F + 8) // 8)
    m = W + kc
    f = np.zeros((Fp, 4))
    for s in range(F):
        row = s if s <= kl else N - kr + (s - kl - 1)
        for c in range(4):
            f[s, c] = x[row, c] * rs[row]
    zt = np.empty((m, 4))
    zr0 = J0 + kl + 1
    for row in range(zr0, N - kr):
        for c in range(4):
            zt[F + row - zr0, c] = x[row, c] * rs[row]
    spare = _U64(F)
    row = _U64(kl + 1)
    lo = _U64(0)
    for j in range(_U64(J0)):
        piv = _U64(ipiv[j])
        y0 = f[piv, 0]
        y1 = f[piv, 1]
        y2 = f[piv, 2]
        y3 = f[piv, 3]
        for k in range(lo, lo + _U64(lcnt[j])):
            s = _U64(Ls[k])
            lv = Lv[k]
            f[s, 0] -= lv * y0
            f[s, 1] -= lv * y1
            f[s, 2] -= lv * y2
            f[s, 3] -= lv * y3
        lo += _U64(lcnt[j])
        sc = rs[row]
        f[spare, 0] = x[row, 0] * sc
        f[spare, 1] = x[row, 1] * sc
        f[spare, 2] = x[row, 2] * sc
        f[spare, 3] = x[row, 3] * sc
        f[piv, 0] = 0.0
        f[piv, 1] = 0.0
        f[piv, 2] = 0.0
        f[piv, 3] = 0.0
        x[j, 0] = y0
        x[j, 1] = y1
        x[j, 2] = y2
        x[j, 3] = y3
        spare = piv
        row += _U64(1)
    ti = 0
    for s in range(F + 1):
        if s != spare_end:
            for c in range(4):
                zt[ti, c] = f[s, c]
            ti += 1
    z = np.empty(m)
    for c in range(4):
        for k in range(m):
            z[k] = zt[k, c]
        _dense_solve1(T, m, tpiv, z)
        for k in range(m):
            x[J0 + k, c] = z[k]
    Wu = _U64(W)
    kcu = _U64(kc)
    t0 = _U64(N - kc)
    j = _U64(J0)
    uo = _U64(nU)
    for _ in range(J0):
        j -= _U64(1)
        code = _U64(ulen[j])
        tail = code >= Wu
        kmax = code - Wu if tail else code
        uo -= _U64(1) + kmax + (kcu if tail else _U64(0))
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        if tail:
            tb = uo + _U64(1) + kmax
            for t in range(kcu):
                u = Uf[tb + t]
                a0 += u * x[t0 + t, 0]
                a1 += u * x[t0 + t, 1]
                a2 += u * x[t0 + t, 2]
                a3 += u * x[t0 + t, 3]
        for k in range(_U64(1), kmax + _U64(1)):
            u = Uf[uo + k]
            a0 += u * x[j + k, 0]
            a1 += u * x[j + k, 1]
            a2 += u * x[j + k, 2]
            a3 += u * x[j + k, 3]
        inv = Uf[uo]
        x[j, 0] = (x[j, 0] - a0) * inv
        x[j, 1] = (x[j, 1] - a1) * inv
        x[j, 2] = (x[j, 2] - a2) * inv
        x[j, 3] = (x[j, 3] - a3) * inv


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
def matvec(
    blocks: ArrayLike, x: ArrayLike, out: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """Product ``A @ x`` of a cyclic block-banded matrix with a vector or a matrix.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        The matrix in block storage (see the module docstring).
    x : array_like, shape (n*b,) or (n*b, m)
        Vector, or matrix of column vectors.
    out : ndarray, optional
        C-contiguous float64 array of the shape of ``x`` for the result (must not share
        memory with ``x``).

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
        The matrix in block storage.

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

    Factor once, then :meth:`solve` any number of times; :meth:`refactor` factorises a new
    matrix of the same layout in the same storage. The algorithm (frontal Gaussian
    elimination with partial pivoting over band and border rows; cost and storage linear
    in ``n``) is described in the module docstring.

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        The matrix, ``A[i*b + r, ((i+d) mod n)*b + q] = blocks[i, d+p, r, q]``, with
        ``n >= 2p + 1``. It is neither modified nor referenced after the factorisation.
    pivot_tol : float, optional
        Relative pivot tolerance, ``0 <= pivot_tol < 1``: a pivot with ``|u_jj| <=
        pivot_tol * max_i |a_ij|`` (largest modulus in column ``j`` of the row-equilibrated
        matrix) counts as zero and :class:`SingularMatrixError` is raised. ``0`` rejects
        exact zeros only. Default: 1000 machine epsilons of ``dtype``,
        :data:`DEFAULT_PIVOT_TOL` (2.2e-13) for float64, :data:`DEFAULT_PIVOT_TOL_FLOAT32`
        (1.2e-4) for float32.
    dtype : {float64, float32}, optional
        Precision in which the elimination runs and the factors are stored. With float32
        the factors take half the memory and half the memory traffic of a solve; the solves
        still take and return float64 vectors and accumulate in float64, so the result is
        the exact solution of a matrix within float32 rounding (times the growth of the
        elimination) of ``A`` - what a Newton iteration with the residual in float64 needs
        (see :mod:`gelphase.integrators.bdf`). Default float64.

    Raises
    ------
    ValueError
        Bad shape, ``n < 2p + 1``, non-finite entries, ``pivot_tol`` out of range or a
        ``dtype`` other than float64 and float32.
    SingularMatrixError
        The matrix is singular to working precision (a :class:`numpy.linalg.LinAlgError`);
        the message names the pivot (or the zero row).

    Attributes
    ----------
    n, p, b : int
        Block rows, block half-bandwidth, block size.
    pivot_tol : float
        The pivot tolerance in use.
    dtype : numpy.dtype
        The precision of the factors.
    min_pivot : float
        Smallest pivot modulus in the elimination of the row-equilibrated matrix (rows
        scaled to largest modulus in [0.5, 1)): a cheap indicator of near-singularity,
        small when the matrix is close to singular relative to its row scales.

    Notes
    -----
    The kernels release the GIL, so independent factorisations can run in threads; one
    object must not be refactorised while another thread solves with it.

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

    def __init__(self, blocks: ArrayLike, *, pivot_tol: float | None = None,
                 dtype: DTypeLike = np.float64) -> None:
        try:
            dt = np.dtype(dtype)
        except (TypeError, KeyError, ValueError):
            dt = None
        if dt is None or dt not in FACTOR_DTYPES:
            raise ValueError(f"dtype = {dtype!r} is not supported: choose float64 or float32")
        if pivot_tol is None:
            pivot_tol = DEFAULT_PIVOT_TOL if dt == np.float64 else DEFAULT_PIVOT_TOL_FLOAT32
        pivot_tol = float(pivot_tol)
        if not (math.isfinite(pivot_tol) and 0.0 <= pivot_tol < 1.0):
            raise ValueError(f"pivot_tol = {pivot_tol} is out of range: 0 <= pivot_tol < 1")
        self.pivot_tol = pivot_tol
        self.dtype = dt
        self._drop = _DROP[dt]
        self._layout: tuple[int, int, int] | None = None
        self._valid = False
        self.min_pivot = math.nan
        self.refactor(blocks)

    # ------------------------------------------------------------------ storage
    def _allocate(self, n: int, p: int, b: int) -> None:
        N = n * b
        kl = p * b + b - 1  # scalar lower (= upper) bandwidth
        W = 2 * kl + 1  # window of a front row
        kr = p * b  # border rows
        kc = 2 * p * b  # tail columns
        F = kl + 1 + kr  # rows in the front
        Fp = (F + 1 + 7) // 8 * 8  # front slots: F rows, one spare, padding
        dense = N < W + kc
        J0 = 0 if dense else N - kc - W  # columns eliminated by the frontal phase
        m = N if dense else W + kc
        self.n, self.p, self.b = n, p, b
        self._kl, self._W, self._kr, self._kc, self._F = kl, W, kr, kc, F
        self._dense, self._J0 = dense, J0
        dt = self.dtype  # precision of the front, the factors and the dense tail
        self._rs = np.empty(N)  # row scales stay float64 (powers of two up to 2**1022)
        self._fr = np.empty((W + kc, Fp), dtype=dt)
        small = np.uint8 if Fp <= 255 else np.uint16  # front slot numbers and counts
        self._Lv = np.empty(J0 * Fp + Fp, dtype=dt)  # packed multipliers ...
        self._Ls = np.empty(J0 * Fp + Fp, dtype=small)  # ... and their slots
        self._lcnt = np.empty(J0, dtype=small)  # multipliers per column
        self._Uf = np.empty(J0 * (W + kc) + 1, dtype=dt)  # packed rows of U
        self._ulen = np.empty(J0, dtype=np.uint32)  # last window entry + W if tail stored
        self._nU = 0
        self._ipiv = np.empty(J0, dtype=small)  # pivot slot per column
        self._T = np.empty((m, m), dtype=dt)
        self._tpiv = np.empty(m, dtype=np.int64)
        self._spare = F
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
            As for the constructor; after an error the object holds no factorisation
            and :meth:`solve` raises until the next successful :meth:`refactor`.
        """
        blocks, n, p, b = check_blocks(blocks)
        if self._layout != (n, p, b):
            self._allocate(n, p, b)
        self._valid = False
        st, idx = _row_scales(blocks, self._rs)
        ratio = 0.0
        if st == _OK:
            st, idx, ratio, minpiv, spare, nL, nU = _factor_kernel(
                blocks, self.pivot_tol, self._drop, self._dense, self._J0, self._kl, self._kr,
                self._kc, self._W, self._F, self._rs, self._fr, self._Lv, self._Ls,
                self._lcnt, self._Uf, self._ulen, self._ipiv, self._T, self._tpiv,
            )
            self._nU = int(nU)
        if st != _OK:
            self._raise(st, int(idx), float(ratio))
        self.min_pivot = float(minpiv)
        self._spare = int(spare)
        self._valid = True

    def _raise(self, st: int, idx: int, ratio: float) -> None:
        where = f"grid point {idx // self.b}, unknown {idx % self.b}"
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
            f"|u_jj| = {ratio:.3e} * max_i |a_ij|, not above pivot_tol = {self.pivot_tol:.3e}",
            pivot=idx, ratio=ratio,
        )

    # ------------------------------------------------------------------ use
    @property
    def shape(self) -> tuple[int, int]:
        """``(n*b, n*b)``."""
        N = self.n * self.b
        return (N, N)

    @property
    def nbytes(self) -> int:
        """Bytes held by the factorisation."""
        return sum(a.nbytes for a in (self._rs, self._fr, self._Lv, self._Ls, self._Uf,
                                      self._ipiv, self._T, self._tpiv))

    def solve(self, rhs: ArrayLike, *, out: NDArray[np.float64] | None = None,
              overwrite_rhs: bool = False) -> NDArray[np.float64]:
        """Solve ``A x = rhs``.

        Parameters
        ----------
        rhs : array_like, shape (n*b,) or (n*b, m)
            One right-hand side, or ``m`` right-hand sides as columns.
        out : ndarray, optional
            C-contiguous float64 array of the shape of ``rhs`` for the solution (it may be
            ``rhs`` itself).
        overwrite_rhs : bool, optional
            Write the solution into ``rhs`` when that is a C-contiguous float64 array
            (saves an allocation).

        Returns
        -------
        ndarray
            The solution, of the shape of ``rhs``.

        Raises
        ------
        ValueError
            ``rhs`` or ``out`` of the wrong shape.
        RuntimeError
            The last :meth:`refactor` failed.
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
        elif out is not rhs and np.shares_memory(out, rhs):
            rhs = rhs.copy()
        args = self.kernel_args()
        if rhs.ndim == 1:
            _solve1_kernel(*args, rhs, out)
            return out
        m = rhs.shape[1]
        buf = np.empty((N, 4))
        for c0 in range(0, m, 4):
            c1 = min(c0 + 4, m)
            buf[:, : c1 - c0] = rhs[:, c0:c1]
            buf[:, c1 - c0 :] = 0.0
            _solve4_kernel(*args, buf)
            out[:, c0:c1] = buf[:, : c1 - c0]
        return out

    def kernel_args(self) -> tuple:
        """The factorisation as the leading arguments of :func:`solve_kernel`.

        For compiled callers (numba): ``solve_kernel(*lu.kernel_args(), rhs, x)`` solves
        ``A x = rhs`` for float64 vectors ``rhs`` and ``x`` (which may be the same array),
        with no checks and no allocation beyond the kernel's small work vectors. The tuple
        refers to the storage of this object: it is valid until the next :meth:`refactor`.

        Raises
        ------
        RuntimeError
            The last :meth:`refactor` failed.
        """
        if not self._valid:
            raise RuntimeError("no valid factorisation: the last refactor() failed")
        return (self._dense, self._J0, self._kl, self._kr, self._kc, self._W, self._F,
                self._spare, self._nU, self._rs, self._Lv, self._Ls, self._lcnt, self._Uf,
                self._ulen, self._ipiv, self._T, self._tpiv)

    def __repr__(self) -> str:
        kind = "dense" if self._dense else "frontal"
        return (f"CyclicBlockBandedLU(n={self.n}, p={self.p}, b={self.b}, {kind}, "
                f"{self.dtype.name}, {self.nbytes / 1e6:.1f} MB)")


def factorize(blocks: ArrayLike, *, pivot_tol: float | None = None,
              dtype: DTypeLike = np.float64) -> CyclicBlockBandedLU:
    """Factorise a cyclic block-banded matrix (shorthand for :class:`CyclicBlockBandedLU`).

    Parameters
    ----------
    blocks : array_like, shape (n, 2p+1, b, b)
        The matrix in block storage.
    pivot_tol : float, optional
        See :class:`CyclicBlockBandedLU` (default: 1000 epsilons of ``dtype``).
    dtype : {float64, float32}, optional
        Precision of the factors, see :class:`CyclicBlockBandedLU`.

    Returns
    -------
    CyclicBlockBandedLU
        The factorisation.
    """
    return CyclicBlockBandedLU(blocks, pivot_tol=pivot_tol, dtype=dtype)
