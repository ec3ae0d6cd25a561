r"""MKL PARDISO factorisations of a sequence of matrices with one sparsity pattern.

The local scheme refactorises its Newton matrix hundreds of times in a run (``problem.py``), and
the pattern of that matrix is the same every time. PARDISO's work splits into the analysis
(phase 11: the nested-dissection ordering, and the scaling and weighted matching, which also
use the values), the numerical factorisation (phase 22) and the solve (phase 33).
:class:`PardisoLU` keeps the analysis of its first matrix and refactorises later matrices of the
same pattern with phase 22 alone; a matrix with another pattern is analysed afresh. On the
separated 64 x 64 state an ordering made at a nearly homogeneous state (t = 1) preconditions the
Newton matrix of t = 1e5 as well as a fresh one, and phase 22 costs 0.57-0.85 of phase 12
(``benchmarks/RESULTS.md``, "Local P1 scheme", part 5).

The index arrays of the pattern are converted once, zero-based (``iparm(35) = 1``), so a solve
passes the stored arrays straight to PARDISO. The library is MKL's ``mkl_rt``, found and loaded
by the optional package pypardiso (``gelphase[pardiso]``); the binding itself is here.

Precision: ``float64`` factors (PARDISO's defaults for real unsymmetric matrices: nested
dissection, scaling and matching, pivot perturbation ``1e-13``) or ``float32`` factors
(``iparm(28) = 1``, pivot perturbation ``1e-6``). Right-hand sides and solutions are float64
arrays to the caller.

Reproducibility: the factors of a matrix depend on the matrix the analysis was made on.
:attr:`PardisoLU.analyses` counts the analyses; a caller that must rebuild the same factors
later (a resumed run) repeats the analysis on the same matrix first (:meth:`PardisoLU.factorise`
with ``analyse=True``).
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["PardisoLU"]

_MTYPE_REAL_UNSYMMETRIC = 11
#: PARDISO's error codes (``error`` argument), for the messages
_ERRORS = {
    -1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
    -4: "zero pivot, numerical factorisation or iterative refinement problem",
    -5: "unclassified (internal) error", -6: "reordering failed", -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow problem", -9: "not enough memory for out-of-core solver",
    -10: "error opening out-of-core files", -11: "read/write error with out-of-core files",
    -12: "wrong phase 22 call (analysis with another matrix type)",
}
_LIBRARY: list[Any] = []


def _pardiso() -> Any:
    """MKL's ``pardiso`` function with its argument types, loaded once per process."""
    if not _LIBRARY:
        import pypardiso

        # pypardiso finds and loads mkl_rt and declares pardiso's argument types; keep the
        # solver object so that the library stays loaded
        loader = pypardiso.PyPardisoSolver(mtype=_MTYPE_REAL_UNSYMMETRIC)
        _LIBRARY.extend((loader, loader._mkl_pardiso))
    return _LIBRARY[1]


class PardisoLU:
    """LU factors by MKL PARDISO of square CSR matrices, keeping the analysis of their pattern.

    Parameters
    ----------
    dtype : float64 or float32
        Precision of the factors.
    """

    def __init__(self, dtype: Any = np.float64):
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"dtype = {dtype!r}: PardisoLU factors in float64 or float32")
        self._function = _pardiso()
        self._pt = np.zeros(64, dtype=np.int64)
        self._iparm = np.zeros(64, dtype=np.int32)
        iparm = self._iparm
        iparm[0] = 1          # the values below, not PARDISO's defaults
        iparm[1] = 2          # nested dissection (METIS)
        iparm[7] = 0          # no iterative refinement (the factors precondition GMRES)
        iparm[9] = 6 if self.dtype == np.float32 else 13   # pivot perturbation 10^-iparm(10)
        iparm[10] = 1         # scaling ...
        iparm[12] = 1         # ... and weighted matching (both made in the analysis)
        iparm[17] = -1        # report the nonzeros of the factors
        iparm[27] = 1 if self.dtype == np.float32 else 0
        iparm[34] = 1         # zero-based indices
        self._perm = np.zeros(1, dtype=np.int32)
        self._n = 0
        self._indptr: NDArray | None = None
        self._indices: NDArray | None = None
        self._data: NDArray | None = None
        self._factorised = False
        #: number of analyses (phase 11) made
        self.analyses = 0
        #: number of numerical factorisations (phase 22) made
        self.factorisations = 0

    # ------------------------------------------------------------------ calls
    def _call(self, phase: int, b: NDArray, x: NDArray) -> None:
        error = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        self._function(
            self._pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
            ctypes.byref(ctypes.c_int32(_MTYPE_REAL_UNSYMMETRIC)), ctypes.byref(ctypes.c_int32(phase)),
            ctypes.byref(ctypes.c_int32(self._n)),
            self._data.ctypes.data_as(ctypes.c_void_p),
            self._indptr.ctypes.data_as(i32), self._indices.ctypes.data_as(i32),
            self._perm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(1)),
            self._iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
            b.ctypes.data_as(ctypes.c_void_p), x.ctypes.data_as(ctypes.c_void_p),
            ctypes.byref(error),
        )
        if error.value != 0:
            raise np.linalg.LinAlgError(
                f"PARDISO phase {phase} failed with error {error.value} "
                f"({_ERRORS.get(error.value, 'unknown error')})"
            )

    def _same_pattern(self, matrix: sp.csr_matrix) -> bool:
        return (self._indptr is not None and matrix.shape[0] == self._n
                and np.array_equal(matrix.indptr, self._indptr)
                and np.array_equal(matrix.indices, self._indices))

    # ------------------------------------------------------------------ public
    def factorise(self, matrix: Any, *, analyse: bool = False) -> None:
        """Factorise ``matrix`` (square, sparse). Phase 22 alone if its pattern is the one
        analysed before and ``analyse`` is false; otherwise the analysis (phase 11) on this
        matrix first. Raises ``numpy.linalg.LinAlgError`` naming PARDISO's error."""
        matrix = sp.csr_matrix(matrix)
        if matrix.shape[0] != matrix.shape[1]:
            raise ValueError(f"PardisoLU needs a square matrix, not shape {matrix.shape}")
        matrix.sort_indices()
        if not np.all(np.diff(matrix.indptr)):
            raise np.linalg.LinAlgError("the matrix has an empty row: it is singular")
        dummy = np.zeros(1, dtype=self.dtype)
        self._factorised = False
        if analyse or not self._same_pattern(matrix):
            self._release()
            self._n = int(matrix.shape[0])
            self._indptr = np.ascontiguousarray(matrix.indptr, dtype=np.int32)
            self._indices = np.ascontiguousarray(matrix.indices, dtype=np.int32)
            self._data = np.ascontiguousarray(matrix.data, dtype=self.dtype)
            self._call(11, dummy, dummy)
            self.analyses += 1
        else:
            self._data = np.ascontiguousarray(matrix.data, dtype=self.dtype)
        self._call(22, dummy, dummy)
        self.factorisations += 1
        self._factorised = True

    @property
    def perturbed_pivots(self) -> int:
        """Pivots PARDISO perturbed in the last factorisation (``iparm(14)``)."""
        return int(self._iparm[13])

    @property
    def factor_nonzeros(self) -> int:
        """Nonzeros of the last factors (``iparm(18)``)."""
        return int(self._iparm[17])

    def solve(self, rhs: NDArray) -> NDArray:
        """The solution of ``A x = rhs`` with the current factors (float64)."""
        if not self._factorised:
            raise RuntimeError("PardisoLU.solve before a successful factorise")
        b = np.ascontiguousarray(rhs, dtype=self.dtype)
        if b.shape != (self._n,):
            raise ValueError(f"the right-hand side has shape {b.shape}, not ({self._n},)")
        x = np.zeros(self._n, dtype=self.dtype)
        self._call(33, b, x)
        return x.astype(float, copy=False)

    def _release(self) -> None:
        if self._indptr is not None:
            dummy = np.zeros(1, dtype=self.dtype)
            self._call(-1, dummy, dummy)
            self._indptr = self._indices = self._data = None
        self._factorised = False

    def close(self) -> None:
        """Release PARDISO's memory (the analysis too)."""
        self._release()

    def __del__(self) -> None:  # pragma: no cover - interpreter shutdown order
        try:
            self._release()
        except Exception:
            pass
