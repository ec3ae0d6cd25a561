"""MKL PARDISO factorisations that keep their analysis (gelphase.twod.local.pardiso): solves
against a dense solve, the kept analysis against a fresh one, the reproducibility a resumed run
relies on, and failures (skipped without the optional package pypardiso)."""

import numpy as np
import pytest
import scipy.sparse as sp

pytest.importorskip("pypardiso")

from gelphase.twod.local.pardiso import PardisoLU  # noqa: E402


def _matrix(seed, n=300, density=0.02):
    """A sparse nonsymmetric matrix with a fixed pattern (seed 0) and values from ``seed``."""
    pattern = sp.random(n, n, density=density, random_state=0, format="csr")
    pattern = (pattern + sp.eye(n, format="csr")).tocsr()
    pattern.sort_indices()
    rng = np.random.default_rng(seed)
    A = pattern.copy()
    A.data = rng.standard_normal(A.nnz)
    A.setdiag(4.0 + rng.random(n))
    A.sort_indices()
    return A


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-12), (np.float32, 1e-4)])
def test_refactorisation_keeps_the_analysis_and_solves(dtype, tol):
    A1, A2 = _matrix(1), _matrix(2)
    assert np.array_equal(A1.indices, A2.indices)
    rhs = np.random.default_rng(3).standard_normal(A1.shape[0])
    lu = PardisoLU(dtype)
    lu.factorise(A1)
    lu.factorise(A2)
    assert (lu.analyses, lu.factorisations) == (1, 2)
    x = lu.solve(rhs)
    assert x.dtype == np.float64
    exact = np.linalg.solve(A2.toarray(), rhs)
    assert np.max(np.abs(x - exact)) <= tol * np.max(np.abs(exact))
    fresh = PardisoLU(dtype)
    fresh.factorise(A2)
    assert np.max(np.abs(fresh.solve(rhs) - x)) <= tol * np.max(np.abs(exact))
    # what a resumed run does: the analysis on the first matrix again, then the current one
    again = PardisoLU(dtype)
    again.factorise(A1, analyse=True)
    again.factorise(A2)
    np.testing.assert_array_equal(again.solve(rhs), x)
    for solver in (lu, fresh, again):
        solver.close()


def test_a_new_pattern_is_analysed_afresh():
    A = _matrix(1)
    B = (A + sp.random(A.shape[0], A.shape[0], density=0.005, random_state=9, format="csr")).tocsr()
    assert B.nnz > A.nnz
    lu = PardisoLU()
    lu.factorise(A)
    lu.factorise(B)
    assert lu.analyses == 2
    rhs = np.ones(A.shape[0])
    np.testing.assert_allclose(B @ lu.solve(rhs), rhs, atol=1e-10)
    lu.factorise(B, analyse=True)
    assert lu.analyses == 3


def test_failures_are_clear():
    with pytest.raises(ValueError, match=r"dtype = <class 'numpy.float16'>: PardisoLU factors in float64 or float32"):
        PardisoLU(np.float16)
    lu = PardisoLU()
    with pytest.raises(RuntimeError, match=r"PardisoLU.solve before a successful factorise"):
        lu.solve(np.ones(3))
    with pytest.raises(ValueError, match=r"PardisoLU needs a square matrix, not shape \(3, 4\)"):
        lu.factorise(sp.csr_matrix(np.ones((3, 4))))
    empty_row = sp.csr_matrix(np.array([[1.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(np.linalg.LinAlgError, match=r"the matrix has an empty row: it is singular"):
        lu.factorise(empty_row)
    lu.factorise(_matrix(1))
    with pytest.raises(ValueError, match=r"the right-hand side has shape \(5,\), not \(300,\)"):
        lu.solve(np.ones(5))
