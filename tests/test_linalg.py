"""Tests of the cyclic block-banded LU solver (:mod:`gelphase.linalg`)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from gelphase.linalg import (
    DEFAULT_PIVOT_TOL,
    DEFAULT_PIVOT_TOL_FLOAT32,
    CyclicBlockBandedLU,
    SingularMatrixError,
    check_blocks,
    factorize,
    matvec,
    solve_kernel,
    to_sparse,
)

EPS = np.finfo(float).eps
EPS32 = float(np.finfo(np.float32).eps)
LAYOUTS = [(b, p) for b in (1, 2, 3, 4) for p in (1, 2)]


# --------------------------------------------------------------------------- helpers
def random_blocks(n: int, p: int, b: int, seed: int = 0, shift: float = 0.0) -> np.ndarray:
    """Random (non-symmetric, indefinite) blocks; ``shift`` adds to the diagonal."""
    rng = np.random.default_rng(seed)
    blocks = rng.standard_normal((n, 2 * p + 1, b, b))
    blocks[:, p] += shift * np.eye(b)
    return blocks


def model_like_blocks(n: int, b: int, c: float, p: int = 2, seed: int = 0) -> np.ndarray:
    """A Newton matrix ``M - c J`` shaped like the gel model's.

    Row 0 of each block (phi, differential): ``phi_t = Dloc d2 phi - d4 phi + g d2 aux``
    with a coefficient ``Dloc`` that changes sign (anti-diffusion); rows 1..b-1
    (algebraic): Helmholtz ``(1 + 2a) u - a (u_{i-1} + u_{i+1}) - h phi = 0``.
    For ``p = 1`` the fourth-order term is left out.
    """
    rng = np.random.default_rng(seed)
    dx = 0.5
    x = np.arange(n) / n
    blocks = np.zeros((n, 2 * p + 1, b, b))
    dloc = 2.0 * np.sin(2 * np.pi * x) + 0.3 * rng.standard_normal(n)
    d2 = np.array([1.0, -2.0, 1.0]) / dx**2
    d4 = np.array([1.0, -4.0, 6.0, -4.0, 1.0]) / dx**4
    jac = np.zeros_like(blocks)
    jac[:, p - 1 : p + 2, 0, 0] += dloc[:, None] * d2
    if p >= 2:
        jac[:, p - 2 : p + 3, 0, 0] -= d4
    a = 16.0 * (1.0 + 0.2 * rng.random(n))  # ell^2 / dx^2
    for f in range(1, b):
        g = 0.05 * (1.0 + rng.random(n))
        jac[:, p - 1 : p + 2, 0, f] += g[:, None] * d2
        jac[:, p, f, f] = -(1.0 + 2.0 * a)
        jac[:, p - 1, f, f] = a
        jac[:, p + 1, f, f] = a
        jac[:, p, f, 0] = 0.1 * (1.0 + rng.random(n))
        if f >= 2:
            jac[:, p, f, f - 1] = 0.3
    blocks = -c * jac
    blocks[:, p, 0, 0] += 1.0
    return blocks


def dense(blocks: np.ndarray) -> np.ndarray:
    return to_sparse(blocks).toarray()


def check_solution(blocks: np.ndarray, x: np.ndarray, rhs: np.ndarray, tol: float = 1e-13) -> None:
    """Normwise backward error and forward error against a dense solve."""
    A = dense(blocks)
    N = A.shape[0]
    res = A @ x - rhs
    anorm = np.linalg.norm(A, np.inf)
    back = np.linalg.norm(res, np.inf) / (anorm * np.linalg.norm(x, np.inf) + np.linalg.norm(rhs, np.inf))
    assert back < tol, f"backward error {back:.2e}"
    xref = np.linalg.solve(A, rhs)
    cond = np.linalg.cond(A, np.inf) if N <= 2000 else 1.0 / EPS
    fwd = np.linalg.norm(x - xref) / np.linalg.norm(xref)
    assert fwd < tol * max(cond, 1.0), f"forward error {fwd:.2e}, cond {cond:.2e}"


# --------------------------------------------------------------------------- storage
@pytest.mark.parametrize("b, p", LAYOUTS)
def test_to_sparse_matches_definition(b, p):
    n = 2 * p + 2
    blocks = random_blocks(n, p, b, seed=b + 10 * p)
    A = dense(blocks)
    ref = np.zeros((n * b, n * b))
    for i in range(n):
        for d in range(-p, p + 1):
            for r in range(b):
                for q in range(b):
                    ref[i * b + r, ((i + d) % n) * b + q] += blocks[i, d + p, r, q]
    np.testing.assert_array_equal(A, ref)


@pytest.mark.parametrize("b, p", LAYOUTS)
@pytest.mark.parametrize("n", ["min", 13])
def test_matvec_matches_sparse(b, p, n):
    n = 2 * p + 1 if n == "min" else n
    blocks = random_blocks(n, p, b, seed=3)
    rng = np.random.default_rng(4)
    A = to_sparse(blocks)
    x = rng.standard_normal(n * b)
    X = rng.standard_normal((n * b, 3))
    np.testing.assert_allclose(matvec(blocks, x), A @ x, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(matvec(blocks, X), A @ X, rtol=1e-13, atol=1e-13)
    out = np.empty(n * b)
    assert matvec(blocks, x, out=out) is out
    np.testing.assert_allclose(out, A @ x, rtol=1e-13, atol=1e-13)


def test_matvec_errors():
    blocks = random_blocks(6, 1, 2)
    with pytest.raises(ValueError, match=re.escape("x must have shape (12,) or (12, m), got shape (11,)")):
        matvec(blocks, np.ones(11))
    x = np.ones(12)
    with pytest.raises(ValueError, match="must not share memory"):
        matvec(blocks, x, out=x)


# --------------------------------------------------------------------------- solving
@pytest.mark.parametrize("b, p", LAYOUTS)
def test_solve_random_all_small_sizes(b, p):
    """Every n from the minimum 2p+1 across the switch from dense to frontal elimination."""
    rng = np.random.default_rng(b * 7 + p)
    for n in range(2 * p + 1, 2 * p + 1 + (4 * p + 2) + 6):
        blocks = random_blocks(n, p, b, seed=n, shift=0.5)
        rhs = rng.standard_normal(n * b)
        lu = CyclicBlockBandedLU(blocks)
        check_solution(blocks, lu.solve(rhs), rhs)


@pytest.mark.parametrize("b, p", LAYOUTS)
@pytest.mark.parametrize("n", [40, 157])
def test_solve_random_medium(b, p, n):
    blocks = random_blocks(n, p, b, seed=n + b)
    rhs = np.random.default_rng(1).standard_normal(n * b)
    lu = factorize(blocks)
    assert lu.shape == (n * b, n * b)
    check_solution(blocks, lu.solve(rhs), rhs)


@pytest.mark.parametrize("b, p", [(1, 3), (2, 4), (3, 3)])
def test_solve_wider_block_bandwidth(b, p):
    rng = np.random.default_rng(p)
    for n in (2 * p + 1, 4 * p + 3, 50):
        blocks = random_blocks(n, p, b, seed=n)
        rhs = rng.standard_normal(n * b)
        check_solution(blocks, CyclicBlockBandedLU(blocks).solve(rhs), rhs)


@pytest.mark.parametrize("b, p", LAYOUTS)
def test_solve_needs_pivoting_zero_diagonal_blocks(b, p):
    """Zero diagonal blocks: elimination without row interchanges breaks down at once."""
    n = 30
    blocks = random_blocks(n, p, b, seed=5)
    blocks[:, p] = 0.0
    rhs = np.random.default_rng(2).standard_normal(n * b)
    check_solution(blocks, CyclicBlockBandedLU(blocks).solve(rhs), rhs)


@pytest.mark.parametrize("b, p", [(1, 1), (3, 2), (4, 2)])
def test_solve_needs_pivoting_tiny_leading_pivot(b, p):
    n = 25
    blocks = random_blocks(n, p, b, seed=6, shift=3.0)
    blocks[0, p] = 1e-14 * np.eye(b)  # tiny leading diagonal block
    blocks[1, p, 0, 0] = 0.0
    rhs = np.random.default_rng(3).standard_normal(n * b)
    check_solution(blocks, CyclicBlockBandedLU(blocks).solve(rhs), rhs)


@pytest.mark.parametrize("b, p", LAYOUTS)
def test_solve_cyclic_shift_needs_border_pivots(b, p):
    """A cyclic shift (a permutation): every pivot of the first columns is a border row."""
    n = 23
    blocks = np.zeros((n, 2 * p + 1, b, b))
    blocks[:, 0] = np.eye(b)  # A[i] couples only to block column i - p
    blocks[:, p] = 1e-3 * np.eye(b)
    rhs = np.random.default_rng(4).standard_normal(n * b)
    check_solution(blocks, CyclicBlockBandedLU(blocks).solve(rhs), rhs)


@pytest.mark.parametrize("b", [1, 2, 3, 4])
@pytest.mark.parametrize("c", [1e-3, 1.0, 1e3, 1e6])
def test_solve_model_like_matrices(b, c):
    """Indefinite fourth-order phi rows, Helmholtz algebraic rows, very different row scales."""
    n = 120
    blocks = model_like_blocks(n, b, c)
    rhs = np.random.default_rng(5).standard_normal(n * b)
    x = CyclicBlockBandedLU(blocks).solve(rhs)
    check_solution(blocks, x, rhs)
    xs = spla.splu(to_sparse(blocks).tocsc()).solve(rhs)
    np.testing.assert_allclose(x, xs, rtol=1e-9, atol=1e-9 * np.abs(xs).max())


def test_solve_gel_discretisation_newton_matrix():
    """The Newton matrix M - c J of the real discretisation (when it is available)."""
    disc_mod = pytest.importorskip("gelphase.discretisation")
    from gelphase import Parameters
    from gelphase.grid import PeriodicGrid

    try:
        par = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
        disc = disc_mod.Discretisation(par, PeriodicGrid(L=150.0, dx=0.5))
        n = disc.grid.N
        x = np.arange(n) / n
        y = disc.consistent_state(0.4 + 0.3 * np.tanh(3 * np.sin(4 * np.pi * x)))
        jac = disc.jacobian(y)
    except Exception as exc:  # pragma: no cover - other module's API changed
        pytest.skip(f"discretisation not usable here: {exc}")
    b = jac.shape[2]
    for c in (0.1, 10.0, 1e4):
        blocks = -c * jac
        blocks[:, jac.shape[1] // 2, np.arange(b), np.arange(b)] += disc.mass_diagonal[:b]
        rhs = np.random.default_rng(6).standard_normal(n * b)
        x = CyclicBlockBandedLU(blocks).solve(rhs)
        check_solution(blocks, x, rhs)


def test_solve_larger_model_residual():
    n, b = 3000, 3
    blocks = model_like_blocks(n, b, 1e2)
    rhs = np.random.default_rng(7).standard_normal(n * b)
    x = CyclicBlockBandedLU(blocks).solve(rhs)
    A = to_sparse(blocks)
    back = np.abs(A @ x - rhs).max() / (abs(A).sum(axis=1).max() * np.abs(x).max())
    assert back < 1e-14
    xs = spla.splu(A.tocsc()).solve(rhs)
    assert np.linalg.norm(x - xs) / np.linalg.norm(xs) < 1e-9


@pytest.mark.parametrize("b, p", [(1, 1), (2, 2), (3, 2), (4, 1)])
@pytest.mark.parametrize("n", ["min", 9, 60])
def test_multiple_right_hand_sides(b, p, n):
    n = 2 * p + 1 if n == "min" else n
    blocks = random_blocks(n, p, b, seed=8, shift=1.0)
    lu = CyclicBlockBandedLU(blocks)
    rng = np.random.default_rng(9)
    A = dense(blocks)
    for m in (1, 3, 4, 5, 9):
        R = rng.standard_normal((n * b, m))
        X = lu.solve(R)
        assert X.shape == R.shape
        for k in range(m):
            np.testing.assert_allclose(X[:, k], lu.solve(R[:, k]), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(A @ X, R, rtol=0, atol=1e-11 * np.abs(R).max())
    R = np.asfortranarray(rng.standard_normal((n * b, 2)))
    np.testing.assert_allclose(lu.solve(R), np.linalg.solve(A, R), rtol=1e-10, atol=1e-12)
    assert lu.solve(np.empty((n * b, 0))).shape == (n * b, 0)


def test_solve_out_and_overwrite():
    blocks = random_blocks(50, 2, 3, seed=10)
    lu = CyclicBlockBandedLU(blocks)
    rhs = np.random.default_rng(11).standard_normal(150)
    x = lu.solve(rhs)
    out = np.empty(150)
    assert lu.solve(rhs, out=out) is out
    np.testing.assert_array_equal(out, x)
    r2 = rhs.copy()
    assert lu.solve(r2, overwrite_rhs=True) is r2
    np.testing.assert_array_equal(r2, x)
    r3 = rhs.copy()
    assert lu.solve(r3, out=r3) is r3
    np.testing.assert_array_equal(r3, x)
    np.testing.assert_array_equal(lu.solve(rhs.tolist()), x)
    R = np.column_stack([rhs, 2 * rhs])
    assert lu.solve(R, overwrite_rhs=True) is R
    np.testing.assert_allclose(R[:, 1], 2 * x, rtol=1e-12)


def test_row_scaling_by_powers_of_two_is_exact():
    """Rows are equilibrated by powers of two, so such a scaling changes nothing."""
    n, p, b = 80, 2, 3
    blocks = model_like_blocks(n, b, 50.0)
    rhs = np.random.default_rng(12).standard_normal(n * b)
    e = np.random.default_rng(13).integers(-40, 40, n * b)
    s = np.ldexp(1.0, e)
    x = CyclicBlockBandedLU(blocks).solve(rhs)
    x2 = CyclicBlockBandedLU(blocks * s.reshape(n, 1, b, 1)).solve(rhs * s)
    np.testing.assert_array_equal(x, x2)


def test_refactor_reuses_and_relayouts():
    lu = CyclicBlockBandedLU(random_blocks(40, 2, 3, seed=14))
    rhs = np.random.default_rng(15).standard_normal(120)
    blocks2 = random_blocks(40, 2, 3, seed=16)
    U = lu._Uf
    lu.refactor(blocks2)
    assert lu._Uf is U  # same storage
    check_solution(blocks2, lu.solve(rhs), rhs)
    blocks3 = random_blocks(11, 1, 2, seed=17)
    lu.refactor(blocks3)
    assert (lu.n, lu.p, lu.b) == (11, 1, 2)
    check_solution(blocks3, lu.solve(rhs[:22]), rhs[:22])
    assert "n=11, p=1, b=2" in repr(lu)
    assert lu.nbytes > 0


def test_integer_input_and_noncontiguous_blocks():
    rng = np.random.default_rng(18)
    blocks = rng.integers(-5, 6, (20, 3, 2, 2)) + 10 * np.eye(2)[None, None] * (np.arange(3) == 1)[None, :, None, None]
    rhs = rng.standard_normal(40)
    x = CyclicBlockBandedLU(blocks.astype(np.int64)).solve(rhs)
    check_solution(blocks.astype(float), x, rhs)
    big = np.zeros((20, 3, 2, 4))
    big[..., ::2] = blocks
    x2 = CyclicBlockBandedLU(big[..., ::2]).solve(rhs)
    np.testing.assert_array_equal(x, x2)


def test_long_band_flushes_decaying_spike():
    """n large enough for the periodic spike to decay below the subnormal range."""
    n, p, b = 2500, 1, 2
    blocks = random_blocks(n, p, b, seed=19, shift=6.0)
    rhs = np.random.default_rng(20).standard_normal(n * b)
    lu = CyclicBlockBandedLU(blocks)
    x = lu.solve(rhs)
    A = to_sparse(blocks)
    assert np.abs(A @ x - rhs).max() < 1e-13 * np.abs(rhs).max() * 10
    used = lu._Uf[: lu._nU]
    tiny = np.abs(used[used != 0])
    assert tiny.size and tiny.min() >= 2.0**-500
    assert lu._nU < 0.8 * lu._J0 * (lu._W + lu._kc)  # the decayed spike is not stored


# --------------------------------------------------------------------------- singular
def test_singular_zero_row_is_reported():
    blocks = random_blocks(12, 2, 3, seed=21)
    blocks[7, :, 1, :] = 0.0  # row 7*3 + 1 = 22
    with pytest.raises(SingularMatrixError, match=re.escape(
        "matrix is singular: row 22 (grid point 7, unknown 1) is identically zero"
    )) as info:
        CyclicBlockBandedLU(blocks)
    assert info.value.row == 22 and info.value.pivot is None
    assert isinstance(info.value, np.linalg.LinAlgError)


@pytest.mark.parametrize("n", [5, 30, 400])
def test_singular_zero_column_names_the_pivot(n):
    blocks = random_blocks(n, 2, 3, seed=22)
    col_block = n // 2
    for d in range(5):  # column col_block*3 + 2 is zero
        blocks[(col_block - (d - 2)) % n, d, :, 2] = 0.0
    with pytest.raises(SingularMatrixError, match=r"singular to working precision: pivot \d+ \(grid point \d+, unknown \d\)") as info:
        CyclicBlockBandedLU(blocks, pivot_tol=0.0)
    assert info.value.pivot is not None
    assert 0 <= info.value.pivot < 3 * n


@pytest.mark.parametrize("n", [3, 10, 1000, 20000])
def test_singular_periodic_laplacian(n):
    """Rank-deficient by one (constants): the last pivot is rounding error, and rejected."""
    blocks = np.zeros((n, 3, 1, 1))
    blocks[:, :, 0, 0] = [-1.0, 2.0, -1.0]
    with pytest.raises(SingularMatrixError, match=re.escape(f"pivot {n - 1} (grid point {n - 1}, unknown 0)")) as info:
        CyclicBlockBandedLU(blocks)
    assert info.value.pivot == n - 1
    assert info.value.ratio <= DEFAULT_PIVOT_TOL
    if n >= 10:  # the last pivot is a rounding residue, not an exact zero
        lu = CyclicBlockBandedLU(blocks, pivot_tol=0.0)  # only exact zeros are rejected
        assert lu.min_pivot < 1e-13


def test_singular_duplicate_block_rows():
    blocks = random_blocks(20, 1, 2, seed=23)
    blocks[9] = 0.0
    blocks[9, :, 0, :] = blocks[4, :, 0, :]  # row 18 couples like row 8, shifted: not dup
    blocks[9, :, 1, :] = 2.0 * blocks[9, :, 0, :]  # rows 18 and 19 are parallel
    with pytest.raises(SingularMatrixError):
        CyclicBlockBandedLU(blocks)


def test_solve_after_failed_refactor_raises():
    lu = CyclicBlockBandedLU(random_blocks(10, 1, 1, seed=24, shift=3.0))
    bad = np.zeros((10, 3, 1, 1))
    bad[:, :, 0, 0] = [-1.0, 2.0, -1.0]
    with pytest.raises(SingularMatrixError):
        lu.refactor(bad)
    with pytest.raises(RuntimeError, match="no valid factorisation"):
        lu.solve(np.ones(10))


def test_nonfinite_entries_raise():
    blocks = random_blocks(9, 1, 2, seed=25)
    blocks[4, 2, 1, 0] = np.nan
    with pytest.raises(ValueError, match=re.escape("blocks contains non-finite values (row 9: grid point 4, unknown 1)")):
        CyclicBlockBandedLU(blocks)
    blocks[4, 2, 1, 0] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        CyclicBlockBandedLU(blocks)


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    "shape, message",
    [
        ((10, 5, 3), "blocks must have shape (n, 2p+1, b, b), got shape (10, 5, 3)"),
        ((10, 5, 3, 2), "blocks must hold square b x b blocks, got 3 x 2 (shape (10, 5, 3, 2))"),
        ((10, 4, 3, 3), "blocks.shape[1] must be 2p+1 with p >= 1 (odd, >= 3), got 4"),
        ((10, 1, 3, 3), "blocks.shape[1] must be 2p+1 with p >= 1 (odd, >= 3), got 1"),
        ((10, 5, 0, 0), "block size b must be >= 1, got b = 0"),
        ((4, 5, 3, 3), "n = 4 block rows is too small for block half-bandwidth p = 2: need n >= 2p+1 = 5"),
        ((2, 3, 1, 1), "n = 2 block rows is too small for block half-bandwidth p = 1: need n >= 2p+1 = 3"),
    ],
)
def test_bad_shapes_raise_value_error(shape, message):
    blocks = np.ones(shape)
    for func in (CyclicBlockBandedLU, matvec, to_sparse, check_blocks):
        with pytest.raises(ValueError, match=re.escape(message)):
            if func is matvec:
                func(blocks, np.ones(1))
            else:
                func(blocks)


def test_other_argument_errors():
    with pytest.raises(TypeError, match="complex"):
        CyclicBlockBandedLU(np.ones((5, 3, 1, 1), dtype=complex))
    blocks = random_blocks(6, 1, 2, seed=26, shift=4.0)
    with pytest.raises(ValueError, match=re.escape("pivot_tol = -1.0 is out of range: 0 <= pivot_tol < 1")):
        CyclicBlockBandedLU(blocks, pivot_tol=-1.0)
    lu = CyclicBlockBandedLU(blocks)
    with pytest.raises(ValueError, match=re.escape("rhs must have shape (12,) or (12, m), got shape (13,)")):
        lu.solve(np.ones(13))
    with pytest.raises(ValueError, match=re.escape("rhs must have shape (12,) or (12, m), got shape (12, 2, 1)")):
        lu.solve(np.ones((12, 2, 1)))
    with pytest.raises(ValueError, match=re.escape("out must be a C-contiguous float64 array of shape (12,)")):
        lu.solve(np.ones(12), out=np.ones(11))


# --------------------------------------------------------------------------- float32 factors
def backward_error(blocks: np.ndarray, x: np.ndarray, rhs: np.ndarray) -> float:
    A = to_sparse(blocks)
    return float(np.abs(A @ x - rhs).max() / (abs(A).sum(axis=1).max() * np.abs(x).max()))


@pytest.mark.parametrize("b, p", LAYOUTS)
def test_float32_solves_to_float32_accuracy_all_small_sizes(b, p):
    """Dense and frontal phases: the float32 factors solve to float32 rounding (times growth)."""
    rng = np.random.default_rng(b * 7 + p + 100)
    for n in list(range(2 * p + 1, 2 * p + 1 + (4 * p + 2) + 6)) + [60]:
        blocks = random_blocks(n, p, b, seed=n, shift=0.5)
        rhs = rng.standard_normal(n * b)
        lu = CyclicBlockBandedLU(blocks, dtype=np.float32)
        assert lu.dtype == np.float32 and lu._Lv.dtype == lu._Uf.dtype == lu._T.dtype == np.float32
        x = lu.solve(rhs)
        assert x.dtype == np.float64
        assert backward_error(blocks, x, rhs) < 50 * EPS32
        A = dense(blocks)
        xref = np.linalg.solve(A, rhs)
        fwd = np.linalg.norm(x - xref) / np.linalg.norm(xref)
        assert fwd < 50 * EPS32 * np.linalg.cond(A, np.inf)
        assert fwd > EPS  # it is a float32 factorisation, not the float64 one


@pytest.mark.parametrize("c", [1e-2, 1.0, 1e2, 1e4])
def test_float32_model_matrix_residual_and_refinement(c):
    """Model-like Newton matrices: a float32-accurate solve, and iterative refinement with the
    residual in float64 (what the mixed-precision Newton iteration does) reaches float64 accuracy."""
    n, b = 3000, 3
    blocks = model_like_blocks(n, b, c)
    rhs = np.random.default_rng(27).standard_normal(n * b)
    lu32 = CyclicBlockBandedLU(blocks, dtype="float32")
    x = lu32.solve(rhs)
    assert backward_error(blocks, x, rhs) < 1e2 * EPS32
    A = to_sparse(blocks)
    x64 = CyclicBlockBandedLU(blocks).solve(rhs)
    for _ in range(6):
        x += lu32.solve(rhs - A @ x)
    assert backward_error(blocks, x, rhs) < 1e-14
    assert backward_error(blocks, x64, rhs) < 1e-14
    # two backward-stable solutions: they differ by at most cond(A) * eps (cond < 1e7 here)
    np.testing.assert_allclose(x, x64, rtol=0, atol=1e-8 * np.abs(x64).max())
    assert lu32.nbytes < 0.6 * CyclicBlockBandedLU(blocks).nbytes


def test_float32_multiple_rhs_out_and_refactor():
    blocks = random_blocks(50, 2, 3, seed=28, shift=2.0)
    lu = CyclicBlockBandedLU(blocks, dtype=np.float32)
    rng = np.random.default_rng(29)
    R = rng.standard_normal((150, 5))
    X = lu.solve(R)
    for k in range(5):
        np.testing.assert_allclose(X[:, k], lu.solve(R[:, k]), rtol=1e-12, atol=1e-14)
    out = np.empty(150)
    assert lu.solve(R[:, 0], out=out) is out
    blocks2 = random_blocks(50, 2, 3, seed=30, shift=2.0)
    U = lu._Uf
    lu.refactor(blocks2)
    assert lu._Uf is U and U.dtype == np.float32
    assert backward_error(blocks2, lu.solve(R[:, 1]), R[:, 1]) < 50 * EPS32
    assert "float32" in repr(lu)


def test_float32_flushes_below_its_own_threshold():
    """Entries of the float32 front below 2**-63 are flushed (products stay normal numbers)."""
    n, p, b = 2500, 1, 2
    blocks = random_blocks(n, p, b, seed=19, shift=6.0)
    rhs = np.random.default_rng(20).standard_normal(n * b)
    lu = CyclicBlockBandedLU(blocks, dtype=np.float32)
    x = lu.solve(rhs)
    assert backward_error(blocks, x, rhs) < 50 * EPS32
    used = lu._Uf[: lu._nU]
    tiny = np.abs(used[used != 0])
    assert tiny.size and tiny.min() >= 2.0**-63
    assert lu._nU < 0.8 * lu._J0 * (lu._W + lu._kc)


def test_float32_pivot_tolerance_and_singular_matrices():
    assert CyclicBlockBandedLU(random_blocks(9, 1, 2, seed=31, shift=3.0), dtype="float32").pivot_tol == DEFAULT_PIVOT_TOL_FLOAT32
    assert DEFAULT_PIVOT_TOL_FLOAT32 == pytest.approx(1e3 * EPS32)
    n = 1000
    lap = np.zeros((n, 3, 1, 1))
    lap[:, :, 0, 0] = [-1.0, 2.0, -1.0]
    with pytest.raises(SingularMatrixError, match=re.escape(f"pivot {n - 1} (grid point {n - 1}, unknown 0)")):
        CyclicBlockBandedLU(lap, dtype=np.float32)
    # nearly singular for float32 (smallest pivot ~1e-6 of its column), fine for float64
    near = lap.copy()
    near[:, 1, 0, 0] += 1e-8
    CyclicBlockBandedLU(near)
    with pytest.raises(SingularMatrixError):
        CyclicBlockBandedLU(near, dtype=np.float32)
    lu = CyclicBlockBandedLU(near, dtype=np.float32, pivot_tol=1e-9)
    assert lu.min_pivot < 1e-4


@pytest.mark.parametrize("dtype", ["float16", np.int64, "complex128", "nonsense"])
def test_unsupported_factor_dtypes(dtype):
    with pytest.raises(ValueError, match=r"dtype = .* is not supported: choose float64 or float32"):
        CyclicBlockBandedLU(random_blocks(6, 1, 2, seed=32, shift=4.0), dtype=dtype)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_solve_kernel_from_compiled_code(dtype):
    """``solve_kernel(*lu.kernel_args(), rhs, x)`` inside numba gives what ``solve`` gives."""
    import numba

    @numba.njit
    def solve_twice(args, rhs, x):
        solve_kernel(*args, rhs, x)
        solve_kernel(*args, x, x)  # in place

    for n, p, b in ((7, 1, 2), (60, 2, 3)):  # dense and frontal
        blocks = random_blocks(n, p, b, seed=33, shift=3.0)
        lu = CyclicBlockBandedLU(blocks, dtype=dtype)
        rhs = np.random.default_rng(34).standard_normal(n * b)
        x = np.empty_like(rhs)
        solve_twice(lu.kernel_args(), rhs, x)
        np.testing.assert_array_equal(x, lu.solve(lu.solve(rhs)))
    bad = np.zeros((10, 3, 1, 1))
    bad[:, :, 0, 0] = [-1.0, 2.0, -1.0]
    with pytest.raises(SingularMatrixError):
        lu.refactor(bad)
    with pytest.raises(RuntimeError, match="no valid factorisation"):
        lu.kernel_args()
