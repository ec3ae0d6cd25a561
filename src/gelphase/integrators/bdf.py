"""Variable-order, variable-step BDF/NDF integrator for ``M y' = f(y)``.

The method is the quasi-constant step-size formulation of the numerical differentiation
formulas (NDF) of Shampine & Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18
(1997) -- the family behind MATLAB's ``ode15s`` that the paper used -- with orders 1 to 5,
extended to semi-explicit index-1 DAEs by the singular mass matrix ``M``. The solution
history is kept as scaled backward differences ``D``; a change of step size rescales them.

What makes it fast on the gel problem:

* the Newton matrix ``M - c J`` is cyclic block-banded and factorised by the compiled
  solver of :mod:`gelphase.linalg` (block half-bandwidth 2, one block per grid point);
* the factorisation is reused while the coefficient ``c = h / alpha_k`` stays within
  ``refactor_threshold`` of the value it was factorised with (the strategy of CVODE/IDA);
  every factorisation starts from a Jacobian evaluated at the step's predictor (as IDA
  does: the Jacobian costs a fraction of the factorisation), and between factorisations
  the Jacobian is re-evaluated when Newton fails to converge with it or after
  ``jacobian_max_age`` steps; algebraic rows are scaled with the factorised coefficient so
  that their Newton step is exact; a retry after an error-test failure whose Newton fails
  with the rejected attempt's matrix gets a Jacobian and factorisation of its own before the
  step is cut, and while the previous step's Jacobian keeps failing (late in an arrested run)
  steps start with a fresh one (``refactor_on_failure``, ``reuse_backoff``);
* mixed precision (``mixed_precision=True``): the factors are computed and stored in
  float32, the residual and the Newton corrections stay float64, so the iteration converges
  to the float64 solution of the step; only the iteration matrix is perturbed, at the
  level of the approximations it makes anyway (stale Jacobian, stale ``c``). When Newton
  fails to converge with a fresh Jacobian and float32 factors (or the float32 elimination
  meets a pivot it cannot resolve) the same matrix is refactorised in float64 and the
  attempt repeated; when that helps, the next ``FLOAT64_HOLD`` factorisations stay in
  float64 (:attr:`BDFStats.float64_fallbacks` counts these events). After each float32 solve
  the volume identity of the Newton matrix is restored (:func:`_conserve`), so the network
  volume stays conserved to round-off;
* the predictor, the Newton iteration (with the compiled residual of the discretisation
  called through a function pointer) and the error estimate of a step attempt run in one
  compiled kernel, the bookkeeping of an accepted step (differences, order and step-size
  choice, rescaling) in another: two or three compiled calls per step;
* the local error test and the step-size control use the differential unknowns (phi)
  only; the algebraic fields follow from phi exactly.

Output at requested times is interpolated from the BDF polynomial, so the sequence of steps
does not depend on the output times, and a checkpoint taken between steps
(:meth:`BDFIntegrator.checkpoint_state`, :meth:`BDFIntegrator.restore`) continues
bit-identically.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any, ClassVar

import numba
import numpy as np
from numba import types as nbtypes
from numpy.typing import NDArray

from ..discretisation import Discretisation
from ..linalg import CyclicBlockBandedLU, solve_kernel, to_sparse
from .base import IntegrationError, Integrator, IntegratorStats, StateCheck

__all__ = ["BDFIntegrator", "BDFStats"]

MAX_ORDER = 5
NEWTON_MAXITER = 4
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
SAFETY = 0.9
#: factorisations kept in float64 after a fallback from float32 factors
FLOAT64_HOLD = 20
#: first Newton iterate with a fresh factorisation: accepted when its correction times this
#: factor times the contraction rate observed at the last fresh factorisation is below the
#: Newton tolerance
FRESH_RATE_SAFETY = 10.0
#: the stored rate grows by this factor with every first iterate accepted unverified
FRESH_RATE_GROWTH = 2.0
#: largest number of steps started with a fresh Jacobian after consecutive steps in which
#: Newton failed with the Jacobian of an earlier step (``reuse_backoff``)
REUSE_BACKOFF = 8
#: pivot tolerance of the float32 factorisations (relative to the row-equilibrated column):
#: pivots this small leave float32 factors unable to resolve the matrix (fallback to float64)
FLOAT32_PIVOT_TOL = 1e-6

# outcomes of a Newton iteration (compiled kernel and Python loop)
_CONVERGED, _PREDICTOR_OUT, _ITERATE_OUT, _NOT_CONVERGED, _SINGULAR = 0, 1, 2, 3, 4
_FAILURES = {
    _PREDICTOR_OUT: "the predicted phi left (0, 1)",
    _ITERATE_OUT: "a Newton iterate left 0 < phi < 1 or was not finite",
    _NOT_CONVERGED: "Newton iterations did not converge",
    _SINGULAR: "the Newton matrix was singular or not finite",
}

_JIT = dict(cache=True, error_model="numpy")

# NDF coefficients (Shampine & Reichelt 1997, table 1); kappa = 0 gives the classical BDF
_KAPPA_NDF = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
_GAMMA = np.hstack((0.0, np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))


def interpolate(D: NDArray, order: int, t_now: float, h: float, t: float) -> NDArray:
    """The state at ``t`` (within the last step) from the BDF polynomial of the differences ``D``
    of an integrator at ``t_now`` with step size ``h``."""
    if t == t_now:
        return D[0].copy()
    x = (t - (t_now - h * np.arange(order))) / (h * (1 + np.arange(order)))
    return D[0] + D[1 : order + 1].T @ np.cumprod(x)


@dataclasses.dataclass
class BDFStats(IntegratorStats):
    """The common counters plus ``float64_fallbacks``: Newton attempts with float32 factors
    that failed (or float32 factorisations that met an unresolvable pivot) and were repeated
    with float64 factors of the same matrix."""

    float64_fallbacks: int = 0


def _coefficients(kappa: NDArray) -> tuple[NDArray, NDArray]:
    alpha = (1.0 - kappa) * _GAMMA
    error_const = kappa * _GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)
    return alpha, error_const


# --------------------------------------------------------------------------- compiled pieces
@numba.njit(**_JIT)
def _rescale_matrix(order, factor):
    """Matrix R with ``D_new = (R U)^T D`` for a step-size change by ``factor`` (S&R eq. 2.8)."""
    m = np.zeros((order + 1, order + 1))
    for j in range(order + 1):
        m[0, j] = 1.0
    for i in range(1, order + 1):
        for j in range(1, order + 1):
            m[i, j] = m[i - 1, j] * ((i - 1 - factor * j) / i)
    return m


@numba.njit(**_JIT)
def _change_step(D, order, factor):
    """Rescale the differences ``D[:order+1]`` for a step size multiplied by ``factor``."""
    r = _rescale_matrix(order, factor)
    u = _rescale_matrix(order, 1.0)
    k = order + 1
    m = np.zeros((k, k))  # m = (r @ u).T
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for q in range(k):
                acc += r[j, q] * u[q, i]
            m[i, j] = acc
    n = D.shape[1]
    new = np.zeros((k, n))
    for i in range(k):
        for q in range(k):
            w = m[i, q]
            for j in range(n):
                new[i, j] += w * D[q, j]
    D[:k] = new


@numba.njit(**_JIT)
def _predict(D, order, weights, atol, rtol, y_pred, psi, scale):
    """Predictor ``y_pred = sum D[:order+1]``, ``psi = sum_i weights[i] D[i]``, error weights."""
    n = D.shape[1]
    for j in range(n):
        y_pred[j] = D[0, j]
        psi[j] = 0.0
    for i in range(1, order + 1):
        w = weights[i]
        for j in range(n):
            y_pred[j] += D[i, j]
            psi[j] += w * D[i, j]
    for j in range(n):
        scale[j] = atol + rtol * abs(y_pred[j])


@numba.njit(**_JIT)
def _scaled_norm(v, y, atol, rtol, const, b):
    """RMS over the phi rows of ``const v / (atol + rtol |y|)``."""
    acc = 0.0
    count = 0
    for j in range(0, v.size, b):
        e = const * v[j] / (atol + rtol * abs(y[j]))
        acc += e * e
        count += 1
    return np.sqrt(acc / count)


@numba.njit(**_JIT)
def _update_differences(D, order, d):
    """Backward differences after an accepted step with correction ``d``."""
    n = D.shape[1]
    for j in range(n):
        D[order + 2, j] = d[j] - D[order + 1, j]
        D[order + 1, j] = d[j]
    for i in range(order, -1, -1):
        for j in range(n):
            D[i, j] += D[i + 1, j]


@numba.njit(**_JIT)
def _newton_residual(f, psi, d, b, c, c_lu, out):
    """Newton right-hand side: ``c f - psi - d`` on phi rows, ``c_lu f`` on algebraic rows."""
    for j0 in range(0, f.size, b):
        out[j0] = c * f[j0] - psi[j0] - d[j0]
        for j in range(j0 + 1, j0 + b):
            out[j] = c_lu * f[j]


@numba.njit(**_JIT)
def _apply_correction(y, d, dy, scale, b, factor):
    """y += dy, d += dy (phi rows damped by ``factor``); returns (norm of dy, phi admissible)."""
    acc = 0.0
    ok = True
    for j0 in range(0, y.size, b):
        step = dy[j0] * factor
        y[j0] += step
        d[j0] += step
        acc += (step / scale[j0]) ** 2
        if not (0.0 < y[j0] < 1.0):
            ok = False
        for j in range(j0 + 1, j0 + b):
            step = dy[j]
            y[j] += step
            d[j] += step
            acc += (step / scale[j]) ** 2
    norm = np.sqrt(acc / y.size)
    if not np.isfinite(norm):
        ok = False
    return norm, ok


@numba.njit(**_JIT)
def _conserve(r, dy, b):
    """Restore ``sum(dy_phi) = sum(r_phi)`` after a solve with float32 factors.

    The phi rows of the Newton matrix sum to the mass row (the residual is in conservative
    form, so every column of the phi rows of ``J`` sums to zero), hence an exact solve
    satisfies this identity and the Newton corrections conserve the network volume to
    round-off. A float32 solve misses it by about its rounding error; a constant shift of the
    phi rows, of that size, restores it.
    """
    acc = 0.0
    count = 0
    for j in range(0, r.size, b):
        acc += r[j] - dy[j]
        count += 1
    shift = acc / count
    for j in range(0, r.size, b):
        dy[j] += shift


@numba.njit(**_JIT)
def _start_newton(y_pred, y, d, b):
    """y = y_pred, d = 0; True when the predicted phi lies in (0, 1)."""
    ok = True
    for j in range(y.size):
        y[j] = y_pred[j]
        d[j] = 0.0
    for j in range(0, y.size, b):
        if not (0.0 < y[j] < 1.0):
            ok = False
    return ok


@numba.njit(**_JIT)
def _rate_update(k, rate, dy_norm, dy_norm_old, newton_tol, maxiter):
    """Convergence test after iteration ``k`` (CVODE's rate estimate, ode15s's divergence test).

    Returns ``(outcome, rate)`` with outcome 0 (converged), 1 (continue) or 2 (give up).
    The rate carried in from earlier iterations and steps is kept at least at 0.3 times its
    value, so that one lucky contraction does not end the iteration too early; with a rate
    below 1 a small first correction converges in one iteration.
    """
    if k > 0:
        rate = max(0.3 * rate, dy_norm / dy_norm_old)
    if dy_norm * min(1.0, rate) <= newton_tol:
        return 0, rate
    if k > 0:
        observed = dy_norm / dy_norm_old
        if observed >= 1.0:
            return 2, rate  # diverging
        # predicted not to converge in the iterations left
        left = 1.0
        for _ in range(maxiter - 1 - k):
            left *= observed
        if dy_norm * left / (1.0 - observed) > newton_tol * 10.0:
            return 2, rate
    return 1, rate


@numba.njit(**_JIT)
def _newton_kernel(rhs, rhs_args, lu, conserve, y_pred, psi, scale, c, c_lu, rate, newton_tol,
                   maxiter, y, d, f, r, dy):
    """Modified Newton for ``M (psi + d) = c f(y_pred + d)``, everything compiled.

    ``rhs`` is the discretisation's compiled residual (a first-class function, called as
    ``rhs(y, out, *rhs_args)``), ``lu`` the arguments of :func:`gelphase.linalg.solve_kernel`
    for the current factorisation (``conserve``: restore the volume identity after each solve,
    see :func:`_conserve`; for float32 factors). Returns ``(outcome, rate, iterations, first_ratio)``
    (``first_ratio``: the contraction ``|dy_1| / |dy_0|`` of the second iteration, -1 without
    one); the iterate is left in ``y``, its correction from the predictor in ``d``.
    """
    b = rhs_args[0]
    if not _start_newton(y_pred, y, d, b):
        return _PREDICTOR_OUT, rate, 0, -1.0
    factor = 2.0 / (1.0 + c / c_lu)  # the differential correction of a stale c is damped
    dy_norm_old = 0.0
    first_ratio = -1.0
    for k in range(maxiter):
        rhs(y, f, rhs_args[0], rhs_args[1], rhs_args[2], rhs_args[3], rhs_args[4],
            rhs_args[5], rhs_args[6])
        _newton_residual(f, psi, d, b, c, c_lu, r)
        solve_kernel(*lu, r, dy)
        if conserve:
            _conserve(r, dy, b)
        dy_norm, ok = _apply_correction(y, d, dy, scale, b, factor)
        if not ok:
            return _ITERATE_OUT, rate, k + 1, first_ratio
        if k == 1:
            first_ratio = dy_norm / dy_norm_old
        outcome, rate = _rate_update(k, rate, dy_norm, dy_norm_old, newton_tol, maxiter)
        if outcome == 0:
            return _CONVERGED, rate, k + 1, first_ratio
        if outcome == 2:
            return _NOT_CONVERGED, rate, k + 1, first_ratio
        dy_norm_old = dy_norm
    return _NOT_CONVERGED, rate, maxiter, first_ratio


@numba.njit(**_JIT)
def _accept(D, order, d, y, n_equal_steps, error_norm, error_const, max_order, atol, rtol, b,
            factor_limit):
    """Bookkeeping of an accepted step: differences, then order and step size (ode15s).

    Returns ``(order, factor, n_equal_steps)``; when the step size changes (every ``order +
    1`` equal steps) ``D`` is rescaled here, and ``factor`` (at most ``factor_limit``, the
    ratio of the largest step to the current one) multiplies the step size.
    """
    _update_differences(D, order, d)
    n_equal_steps += 1
    if n_equal_steps < order + 1:
        return order, 1.0, n_equal_steps
    err_m = _scaled_norm(D[order], y, atol, rtol, error_const[order - 1], b) if order > 1 else np.inf
    err_p = (_scaled_norm(D[order + 2], y, atol, rtol, error_const[order + 1], b)
             if order < max_order else np.inf)
    # the largest of the factors err ** (-1 / (q + 1)) for q = order - 1, order, order + 1
    # (first one on ties; 0 ** -x = inf)
    best = err_m ** (-1.0 / order)
    delta = -1
    fac = error_norm ** (-1.0 / (order + 1))
    if fac > best:
        best = fac
        delta = 0
    fac = err_p ** (-1.0 / (order + 2))
    if fac > best:
        best = fac
        delta = 1
    factor = min(MAX_FACTOR, SAFETY * best)
    factor = min(factor, factor_limit)
    order += delta
    _change_step(D, order, factor)
    return order, factor, 0


@numba.njit(**_JIT)
def _newton_matrix(jac, c, mass, out):
    """``out = M - c J`` in block storage (M diagonal, one value per field)."""
    n, w, b, _ = jac.shape
    p = (w - 1) // 2
    src = jac.reshape(jac.size)  # C-contiguous: one flat, vectorised pass
    dst = out.reshape(out.size)
    for k in range(src.size):
        dst[k] = -c * src[k]
    for i in range(n):
        for r in range(b):
            out[i, p, r, r] += mass[r]


# --------------------------------------------------------------------------- plumbing
class _CompiledResidual(nbtypes.WrapperAddressProtocol):
    """The discretisation's compiled residual as a first-class function for compiled callers.

    ``disc.kernels.rhs`` is a numba dispatcher; its compiled version for the types of
    ``(y, out, *disc._args())`` is called through the address of its C wrapper (numba's
    wrapper address protocol), so that :func:`_newton_kernel` is compiled (and cached on
    disk) once for every law, treatment and flux form instead of once per kernel.
    """

    def __init__(self, disc: Discretisation) -> None:
        from numba.experimental.function_type import _get_wrapper_address

        self.args = tuple(disc._args())
        vec = nbtypes.Array(nbtypes.float64, 1, "C")
        sig = nbtypes.none(vec, vec, *(numba.typeof(a) for a in self.args))
        self._sig = sig
        self._numba_type_ = nbtypes.FunctionType(sig)
        self._address = _get_wrapper_address(disc.kernels.rhs, sig)

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self):
        return self._sig


class _SparseLU:
    """Fallback factorisation with SuperLU on the cyclic matrix (reference / comparison)."""

    dtype = np.dtype(np.float64)

    def __init__(self, blocks: NDArray):
        import scipy.sparse.linalg as spla

        self._lu = spla.splu(to_sparse(blocks).tocsc())

    def solve(self, rhs: NDArray, out: NDArray | None = None) -> NDArray:
        x = self._lu.solve(rhs)
        if out is None:
            return x
        out[:] = x
        return out


class BDFIntegrator(Integrator):
    """gelphase's own stiff integrator (variable-order NDF/BDF, orders 1-5).

    Parameters
    ----------
    disc, t0, y0, rtol, atol, max_step, first_step, check
        See :class:`~gelphase.integrators.base.Integrator`.
    max_order : int
        Highest order used (1..5).
    ndf : bool
        Use the NDF variant (ode15s default) rather than classical BDF.
    jacobian_max_age : int
        Recompute the Jacobian after this many accepted steps even if Newton converges.
    refactor_threshold : float
        Refactorise when ``|c / c_factorised - 1|`` exceeds this.
    linear_solver : {"block", "splu"}
        Compiled cyclic block-banded LU (default) or SuperLU on the sparse matrix.
    min_step : float
        Step-size floor; below it the integration fails with :class:`IntegrationError`.
    newton_tol : float
        Newton iterations stop when the estimated remaining error, in the norm of the local
        error test (weights ``atol + rtol |y|``), is below this (0.1, as CVODE).
    refactor_jacobian : bool
        Every factorisation starts from a Jacobian at the step's predictor (default; the
        Jacobian costs a fraction of the factorisation). False: a refactorisation for a
        changed ``c`` reuses the current Jacobian.
    fresh_rate_safety : float
        The first Newton iterate with a fresh factorisation (Jacobian and ``c`` of the step)
        is accepted when its correction times ``fresh_rate_safety`` times the contraction
        rate observed at the last fresh factorisation is below ``newton_tol`` (default 10;
        the stored rate doubles with every iterate accepted this way). 0: the rate is 1
        after every factorisation (CVODE), so at least two iterations follow one.
    slow_newton_refresh : int
        After an accepted step whose Newton iteration needed at least this many iterations
        with a Jacobian from an earlier step, the next step starts with a fresh Jacobian and
        factorisation (0: never).
    reuse_backoff : int
        After two consecutive steps in which Newton failed with the Jacobian of an earlier
        step (and converged with a fresh one), the next steps start with a fresh Jacobian and
        factorisation instead of trying the old one first: 1 step, twice as many after each
        further consecutive failure, at most ``reuse_backoff``; a step that converges with an
        earlier Jacobian ends the streak (default 8; 0: never).
    refactor_on_failure : bool
        When Newton fails with the Jacobian and factors of an earlier attempt of the step (the
        retry after an error-test failure reuses them while ``c`` is within
        ``refactor_threshold``), evaluate the Jacobian at the retry's predictor (with
        ``refactor_jacobian``), factorise at its ``c`` and retry before cutting the step by 4
        (default). False: cut the step at once (CVODE's rule).
    mixed_precision : bool
        Factorise the Newton matrix in float32 (the residual and the corrections stay float64),
        falling back to float64 factors where Newton does not converge with them (default;
        False: float64 factors throughout). With ``linear_solver="splu"`` it is ignored
        (SuperLU factorises in float64).
    compiled : bool
        Run the Newton iteration in one compiled kernel (default). False runs the same
        algorithm from Python, one compiled piece at a time (always the case with
        ``linear_solver="splu"``); the results are identical.
    """

    name: ClassVar[str] = "bdf"

    def __init__(
        self,
        disc: Discretisation,
        t0: float,
        y0: NDArray[np.float64],
        *,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        max_step: float = np.inf,
        first_step: float | None = None,
        check: StateCheck | None = None,
        max_order: int = MAX_ORDER,
        ndf: bool = True,
        jacobian_max_age: int = 50,
        refactor_threshold: float = 0.3,
        linear_solver: str = "block",
        min_step: float = 1e-14,
        newton_tol: float = 0.1,
        refactor_jacobian: bool = True,
        fresh_rate_safety: float = FRESH_RATE_SAFETY,
        slow_newton_refresh: int = 3,
        refactor_on_failure: bool = True,
        reuse_backoff: int = REUSE_BACKOFF,
        mixed_precision: bool = True,
        compiled: bool = True,
    ) -> None:
        super().__init__(
            disc, t0, y0, rtol=rtol, atol=atol, max_step=max_step, first_step=first_step, check=check
        )
        if not 1 <= max_order <= MAX_ORDER:
            raise ValueError(f"max_order = {max_order} is out of range: 1 <= max_order <= {MAX_ORDER}")
        if linear_solver not in ("block", "splu"):
            raise ValueError(f"linear_solver = {linear_solver!r}: choose 'block' or 'splu'")
        self.stats = BDFStats()
        self.max_order = int(max_order)
        self.alpha, self.error_const = _coefficients(_KAPPA_NDF if ndf else np.zeros(MAX_ORDER + 1))
        self._weights = [_GAMMA / a if a > 0 else _GAMMA * 0.0 for a in self.alpha]
        self.jacobian_max_age = int(jacobian_max_age)
        self.refactor_threshold = float(refactor_threshold)
        self.linear_solver = linear_solver
        self.min_step = float(min_step)
        self.newton_tol = float(newton_tol)
        self.refactor_jacobian = bool(refactor_jacobian)
        self.fresh_rate_safety = float(fresh_rate_safety)
        if not self.fresh_rate_safety >= 0.0:
            raise ValueError(f"fresh_rate_safety = {fresh_rate_safety} is out of range: it must be >= 0")
        self.slow_newton_refresh = int(slow_newton_refresh)
        self.refactor_on_failure = bool(refactor_on_failure)
        self.reuse_backoff = int(reuse_backoff)
        if self.reuse_backoff < 0:
            raise ValueError(f"reuse_backoff = {reuse_backoff} is out of range: it must be >= 0")
        self.mixed_precision = bool(mixed_precision) and linear_solver == "block"
        self.compiled = bool(compiled) and linear_solver == "block"

        self._mass = disc.mass_diagonal
        self._diff = disc.differential
        self._b = disc.n_fields
        self._residual = _CompiledResidual(disc) if self.compiled else None
        self._rhs_args = tuple(disc._args())

        f0 = self._rhs(self.y)
        ydot0 = np.where(self._diff, f0, 0.0)
        self.h = self._initial_step(self.y, ydot0) if first_step is None else float(first_step)
        self.h = min(self.h, self.max_step)
        self.order = 1
        self.D = np.zeros((MAX_ORDER + 3, self.y.size))
        self.D[0] = self.y
        self.D[1] = ydot0 * self.h
        self.n_equal_steps = 0
        size = self.y.size
        self._y_pred, self._psi, self._scale = (np.empty(size) for _ in range(3))
        self._y_new, self._d, self._f, self._r, self._dy = (np.empty(size) for _ in range(5))
        self.jac = self._jacobian(self.y)
        self.jac_current = True
        self.jac_age = 0
        self.lu = None
        self._lu_kernel_args: tuple | None = None
        self._lu_stores: dict[str, Any] = {}
        self._matrix = None
        self._failure = "none"
        self.c_lu = np.nan
        self._rate = 1.0
        self._hold64 = 0  # factorisations left in float64 after a fallback
        self._fresh_rate = 1.0  # Newton contraction rate at the last fresh factorisation
        self._iterations = 0  # Newton iterations of the last attempt
        self._fresh_newton = True  # ... and whether its Jacobian was evaluated in that step
        self._reuse_failed = False  # Newton failed with an earlier step's Jacobian in this step
        self._reuse_failures = 0  # consecutive steps in which that happened
        self._backoff_left = 0  # steps still to start with a fresh Jacobian

    # ------------------------------------------------------------------ plumbing
    def _rhs(self, y: NDArray) -> NDArray:
        self.stats.rhs_calls += 1
        return self.disc.rhs(y)

    def _jacobian(self, y: NDArray) -> NDArray:
        self.stats.jacobians += 1
        return self.disc.jacobian(y)

    def _refresh_jacobian(self, y: NDArray) -> None:
        self.jac = self.disc.jacobian(y, out=self.jac)
        self.stats.jacobians += 1
        self.jac_current = True
        self.jac_age = 0
        self.lu = None

    def _factor(self, c: float, float32: bool | None = None) -> bool:
        """Factorise ``M - c J``; False when the matrix is singular to working precision.

        ``float32``: the precision of the factors (default: float32 with ``mixed_precision``
        unless a recent fallback holds float64). A float32 factorisation that meets an
        unresolvable pivot is repeated in float64 (a fallback).
        """
        if float32 is None:
            float32 = self.mixed_precision and self._hold64 == 0
            if self._hold64 > 0:
                self._hold64 -= 1
        if self._matrix is None:
            self._matrix = np.empty_like(self.jac)
        _newton_matrix(self.jac, c, self._mass[: self._b], self._matrix)
        self.lu = None
        self._lu_kernel_args = None
        self.stats.factorizations += 1
        try:
            if self.linear_solver == "splu":
                lu = _SparseLU(self._matrix)
            else:
                key = "float32" if float32 else "float64"
                lu = self._lu_stores.get(key)
                if lu is None:
                    pivot_tol = FLOAT32_PIVOT_TOL if float32 else None
                    lu = CyclicBlockBandedLU(self._matrix, dtype=key, pivot_tol=pivot_tol)
                    self._lu_stores[key] = lu
                else:
                    lu.refactor(self._matrix)
        except (np.linalg.LinAlgError, RuntimeError, ValueError) as exc:
            # singular, or non-finite entries (a state the step has driven out of range; a
            # ValueError that is not a LinAlgError: numpy's LinAlgError is a ValueError)
            if float32 and isinstance(exc, np.linalg.LinAlgError):
                self.stats.float64_fallbacks += 1
                self._hold64 = FLOAT64_HOLD
                return self._factor(c, float32=False)
            return False
        self.lu = lu
        if self.compiled:
            self._lu_kernel_args = lu.kernel_args()
        self.c_lu = c
        self._rate = 1.0
        return True

    @property
    def lu_dtype(self) -> np.dtype | None:
        """Precision of the current factors (None: no factorisation)."""
        return None if self.lu is None else self.lu.dtype

    def _norm(self, x: NDArray) -> float:
        return float(np.sqrt(np.mean(x[self._diff] ** 2)))

    def _initial_step(self, y: NDArray, ydot: NDArray) -> float:
        scale = self.atol + self.rtol * np.abs(y)
        d0 = self._norm(y / scale)
        d1 = self._norm(ydot / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        return float(min(h0, 1e-2))

    @property
    def step_size(self) -> float:
        return self.h

    # ------------------------------------------------------------------ stepping
    def _newton(self, c: float) -> int:
        """Solve ``M (psi + d) = c f(y_pred + d)`` by modified Newton with the current factors.

        Convergence test of CVODE/IDA: the iteration stops when ``|dy| min(1, rate)`` is
        below the tolerance, with the convergence rate carried over from earlier steps, so
        a good predictor with a fresh matrix converges in one iteration; iterations that
        diverge or are predicted not to converge in the iterations left are abandoned.
        Returns the outcome; the iterate is in ``self._y_new``, its correction in ``self._d``.
        """
        # a factorisation of this step's Jacobian at this c: Newton converges about as fast
        # as at the last such factorisation, so its first iterate can be accepted
        fresh = self.fresh_rate_safety > 0.0 and self.jac_current and c == self.c_lu
        rate = min(1.0, self.fresh_rate_safety * self._fresh_rate) if fresh else self._rate
        args = (self._y_pred, self._psi, self._scale, c, self.c_lu, rate, self.newton_tol,
                NEWTON_MAXITER, self._y_new, self._d, self._f, self._r, self._dy)
        if self.compiled:
            outcome, rate, iterations, first_ratio = _newton_kernel(
                self._residual, self._rhs_args, self._lu_kernel_args, self.lu.dtype == np.float32,
                *args)
        else:
            outcome, rate, iterations, first_ratio = self._newton_python(*args)
        self.stats.newton_iterations += iterations
        self.stats.rhs_calls += iterations
        if fresh:
            if first_ratio >= 0.0:
                self._fresh_rate = first_ratio
            elif outcome == _CONVERGED:  # accepted unverified: trust the estimate less
                self._fresh_rate = min(1.0, FRESH_RATE_GROWTH * self._fresh_rate)
            # the rate carried into later steps (with an ageing Jacobian) is that of CVODE
            # after a fresh factorisation: at least 0.3
            rate = max(0.3, rate)
        self._rate = rate
        self._iterations = iterations
        return outcome

    def _newton_python(self, y_pred, psi, scale, c, c_lu, rate, newton_tol, maxiter, y, d, f, r, dy):
        """:func:`_newton_kernel` step by step from Python (the same arithmetic)."""
        b = self._b
        if not _start_newton(y_pred, y, d, b):
            return _PREDICTOR_OUT, rate, 0, -1.0
        factor = 2.0 / (1.0 + c / c_lu)
        dy_norm_old = 0.0
        first_ratio = -1.0
        rhs = self.disc.kernels.rhs
        for k in range(maxiter):
            rhs(y, f, *self._rhs_args)
            _newton_residual(f, psi, d, b, c, c_lu, r)
            self.lu.solve(r, out=dy)
            if self.lu.dtype == np.float32:
                _conserve(r, dy, b)
            dy_norm, ok = _apply_correction(y, d, dy, scale, b, factor)
            if not ok:
                return _ITERATE_OUT, rate, k + 1, first_ratio
            if k == 1:
                first_ratio = dy_norm / dy_norm_old
            outcome, rate = _rate_update(k, rate, dy_norm, dy_norm_old, newton_tol, maxiter)
            if outcome == 0:
                return _CONVERGED, rate, k + 1, first_ratio
            if outcome == 2:
                return _NOT_CONVERGED, rate, k + 1, first_ratio
            dy_norm_old = dy_norm
        return _NOT_CONVERGED, rate, maxiter, first_ratio

    def _solve_step(self, c: float) -> int:
        """Newton for the predicted step with coefficient ``c``, refactorising as needed.

        Refactorises (with a Jacobian at the predictor) when ``c`` has moved too far from
        the factorised one; when Newton fails with an older Jacobian, retries with a fresh
        one; when it fails with the Jacobian and factors of an earlier attempt of this step
        (the retry after an error-test failure reuses them while ``c`` is within
        ``refactor_threshold``), retries with a Jacobian at this predictor factorised at this
        ``c`` (``refactor_on_failure``); when it fails with a fresh matrix and float32 factors,
        retries with float64 factors (kept for the next ``FLOAT64_HOLD`` factorisations if they
        converge: the failure was one of precision). Returns the outcome of the last attempt.
        """
        if self.lu is None or abs(c / self.c_lu - 1.0) > self.refactor_threshold:
            if not self.jac_current and (self.refactor_jacobian or self.lu is None):
                self._refresh_jacobian(self._y_pred)
            if not self._factor(c):
                return _SINGULAR
        fallback = False
        while True:
            self._fresh_newton = self.jac_current
            outcome = self._newton(c)
            if fallback:
                # float64 factors helped where float32 ones did not: keep them for a while
                self._hold64 = FLOAT64_HOLD if outcome == _CONVERGED else 0
            if outcome in (_CONVERGED, _PREDICTOR_OUT):
                return outcome  # (a fresh Jacobian cannot help a predictor outside 0 < phi < 1)
            if not self.jac_current:
                self._reuse_failed = True
                self._refresh_jacobian(self._y_pred)
                if not self._factor(c):
                    return _SINGULAR
            elif self.refactor_on_failure and c != self.c_lu:
                # the Jacobian and factors of an earlier attempt of this step (cut by the
                # error test): a Jacobian at this predictor, factorised at this c, before the
                # step is cut
                if self.refactor_jacobian:
                    self._refresh_jacobian(self._y_pred)
                if not self._factor(c):
                    return _SINGULAR
            elif self.lu.dtype == np.float32:
                self.stats.float64_fallbacks += 1
                fallback = True
                if not self._factor(c, float32=False):
                    return _SINGULAR
            else:
                return outcome

    def _reject(self, factor: float) -> None:
        _change_step(self.D, self.order, factor)
        self.h *= factor
        self.n_equal_steps = 0
        self.stats.failed_steps += 1

    def step(self) -> None:
        """Take one accepted step (retrying with smaller steps as needed)."""
        self._reuse_failed = False
        while True:
            if self.h < self.min_step * max(1.0, abs(self.t)):
                raise IntegrationError(
                    self.t, self.h,
                    f"step size underflow after repeated failures (last: {self._failure}); if phi "
                    "approaches 0 or 1, a smaller atol may help",
                )
            order = self.order
            _predict(self.D, order, self._weights[order], self.atol, self.rtol, self._y_pred,
                     self._psi, self._scale)
            outcome = self._solve_step(self.h / self.alpha[order])
            if outcome != _CONVERGED:
                self._failure = _FAILURES[outcome]
                self.stats.newton_failures += 1
                self._reject(0.25)
                continue
            y_new = self._y_new
            message = None if self.check is None else self.check(y_new)
            if message is not None:
                self._failure = message
                self._reject(0.5)
                continue
            error_norm = _scaled_norm(self._d, y_new, self.atol, self.rtol,
                                      self.error_const[order], self._b)
            if error_norm > 1.0:
                factor = max(MIN_FACTOR, SAFETY * error_norm ** (-1.0 / (order + 1)))
                self.stats.error_test_failures += 1
                self._failure = f"local error test failed (error norm {error_norm:.3g})"
                self._reject(factor)
                continue
            break

        # accepted
        self.stats.steps += 1
        self.t += self.h
        self.y[:] = y_new
        self.jac_current = False
        self.jac_age += 1
        self.order, factor, self.n_equal_steps = _accept(
            self.D, order, self._d, y_new, self.n_equal_steps, error_norm, self.error_const,
            self.max_order, self.atol, self.rtol, self._b, self.max_step / self.h,
        )
        self.h *= factor
        if self.jac_age >= self.jacobian_max_age:
            self._refresh_jacobian(y_new)
        elif 0 < self.slow_newton_refresh <= self._iterations and not self._fresh_newton:
            # slow convergence with an old Jacobian: the next step would likely fail with it
            self.lu = None  # refactorised with a Jacobian at the next predictor
        if self.reuse_backoff > 0:
            self._reuse_streak()

    def _reuse_streak(self) -> None:
        """After an accepted step: start the next step with a fresh Jacobian while Newton keeps
        failing with the Jacobian of an earlier step (``reuse_backoff``).

        Late in an arrested run (droplets sliding, steps of ~1e5) the Jacobian of the previous
        step is too far from the current one for Newton to converge with it: every step first
        spends two or three iterations on it, then refreshes it. After the second consecutive
        step that tried and failed, the next 1, 2, 4, ... (at most ``reuse_backoff``) steps skip
        that attempt; the step after them tries the old Jacobian again, and one that converges
        with it ends the streak. (An isolated failure, common while the pattern coarsens, starts
        no streak: there the next step's old Jacobian converges.)
        """
        if self._reuse_failed:
            self._reuse_failures += 1
            k = self._reuse_failures - 2
            self._backoff_left = 0 if k < 0 else min(2 ** min(k, 30), self.reuse_backoff)
        elif not self._fresh_newton:
            self._reuse_failures = self._backoff_left = 0  # an earlier Jacobian converged
        if self._backoff_left > 0:
            self._backoff_left -= 1
            self.lu = None  # refactorised with a Jacobian at the next predictor

    def _interpolate(self, t: float) -> NDArray:
        return interpolate(self.D, self.order, self.t, self.h, t)

    def advance(self, t_out: float) -> NDArray[np.float64]:
        start = time.perf_counter()
        try:
            while self.t < t_out:
                self.step()
        finally:
            self.stats.wall_time += time.perf_counter() - start
        return self._interpolate(t_out)

    # ------------------------------------------------------------------ checkpoints
    exact_restart: ClassVar[bool] = True

    def checkpoint_state(self) -> dict[str, Any]:
        """The complete integrator state between two steps (continues bit-identically).

        Time, step size, order, the difference array ``D`` (``D[0]`` is the state), the
        Jacobian, the coefficient of its factorisation (NaN: none) and its precision, the
        float64 hold after a mixed-precision fallback, the Newton convergence rates carried
        between steps (the current one and that of the last fresh factorisation), the streak
        of steps started with a fresh Jacobian (``reuse_backoff``) and the work counters
        (``stats_<counter>``).
        """
        state: dict[str, Any] = {
            "t": self.t,
            "h": self.h,
            "order": self.order,
            "n_equal_steps": self.n_equal_steps,
            "D": self.D.copy(),
            "jac": self.jac.copy(),
            "jac_current": self.jac_current,
            "jac_age": self.jac_age,
            "c_lu": self.c_lu if self.lu is not None else np.nan,
            "lu_float32": bool(self.lu is not None and self.lu.dtype == np.float32),
            "float64_hold": self._hold64,
            "newton_rate": self._rate,
            "fresh_rate": self._fresh_rate,
            "reuse_failures": self._reuse_failures,
            "reuse_backoff_left": self._backoff_left,
        }
        state.update(self._stats_state())
        return state

    @classmethod
    def restore(cls, disc: Discretisation, state: Mapping[str, Any], **options: Any) -> BDFIntegrator:
        """A BDF integrator continuing bit-identically from :meth:`checkpoint_state` output.

        The Newton matrix is refactorised with the checkpointed Jacobian, coefficient and
        precision, so every later step is the step an uninterrupted integration takes.
        """
        D = np.array(state["D"], dtype=float)
        integ = cls(disc, float(state["t"]), D[0], **options)
        integ.t = float(state["t"])
        integ.h = float(state["h"])
        integ.order = int(state["order"])
        integ.n_equal_steps = int(state["n_equal_steps"])
        integ.D = D
        integ.y = D[0].copy()
        integ.jac = np.array(state["jac"], dtype=float)
        integ.jac_current = bool(state["jac_current"])
        integ.jac_age = int(state["jac_age"])
        c_lu = float(state["c_lu"])
        if np.isfinite(c_lu):
            integ._factor(c_lu, float32=bool(state.get("lu_float32", False)))
        else:
            integ.lu = None
            integ.c_lu = np.nan
        integ._hold64 = int(state.get("float64_hold", 0))
        integ._rate = float(state["newton_rate"])
        integ._fresh_rate = float(state.get("fresh_rate", 1.0))
        integ._reuse_failures = int(state.get("reuse_failures", 0))
        integ._backoff_left = int(state.get("reuse_backoff_left", 0))
        integ.stats = BDFStats.from_dict({k[6:]: v for k, v in state.items() if k.startswith("stats_")})
        return integ
