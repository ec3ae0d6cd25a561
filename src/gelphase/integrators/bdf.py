"""Variable-order, variable-step BDF/NDF integrator for ``M y' = f(y)``.

The method is the quasi-constant step-size formulation of the numerical differentiation
formulas (NDF) of Shampine & Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18
(1997) -- the family behind MATLAB's ``ode15s`` that the paper used -- with orders 1 to 5,
extended to semi-explicit index-1 DAEs by the singular mass matrix ``M``. The solution
history is kept as scaled backward differences ``D``; a change of step size rescales them.

What makes it fast on the gel problem:

* the Newton matrix ``M - c J`` is cyclic block-banded and factorised by the compiled
  solver of :mod:`gelphase.linalg` (block half-bandwidth 2, one block per grid point);
* the Jacobian ``J`` is reused across steps until Newton fails to converge with it or it
  is older than ``jacobian_max_age`` steps, and the factorisation is reused while the
  coefficient ``c = h / alpha_k`` stays within ``refactor_threshold`` of the value it was
  factorised with (the strategy of CVODE/IDA); algebraic rows are scaled with the
  factorised coefficient so that their Newton step is exact;
* the local error test and the step-size control use the differential unknowns (phi)
  only; the algebraic fields follow from phi exactly.

Output at requested times is interpolated from the BDF polynomial, so the sequence of steps
does not depend on the output times, and a checkpoint taken between steps
(:meth:`BDFIntegrator.checkpoint_state`, :meth:`BDFIntegrator.restore`) continues
bit-identically.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any, ClassVar

import numba
import numpy as np
from numpy.typing import NDArray

from ..discretisation import Discretisation
from ..linalg import to_sparse
from .base import IntegrationError, Integrator, StateCheck

__all__ = ["BDFIntegrator"]

MAX_ORDER = 5
NEWTON_MAXITER = 4
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
SAFETY = 0.9
_PREDICTOR_OUT_OF_RANGE = "the predicted phi left (0, 1)"

# NDF coefficients (Shampine & Reichelt 1997, table 1); kappa = 0 gives the classical BDF
_KAPPA_NDF = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
_GAMMA = np.hstack((0.0, np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))


def _coefficients(kappa: NDArray) -> tuple[NDArray, NDArray]:
    alpha = (1.0 - kappa) * _GAMMA
    error_const = kappa * _GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)
    return alpha, error_const


def _rescale_matrix(order: int, factor: float) -> NDArray:
    """Matrix R with ``D_new = (R U)^T D`` for a step-size change by ``factor`` (S&R eq. 2.8)."""
    i = np.arange(1, order + 1)[:, None]
    j = np.arange(1, order + 1)
    m = np.zeros((order + 1, order + 1))
    m[1:, 1:] = (i - 1 - factor * j) / i
    m[0] = 1.0
    return np.cumprod(m, axis=0)


def _change_step(D: NDArray, order: int, factor: float) -> None:
    r = _rescale_matrix(order, factor)
    u = _rescale_matrix(order, 1.0)
    _apply_rescaling(D, order, np.ascontiguousarray((r @ u).T))


@numba.njit(cache=True)
def _apply_rescaling(D, order, m):
    """``D[:order+1] = m @ D[:order+1]`` (row by row, contiguous)."""
    n = D.shape[1]
    new = np.zeros((order + 1, n))
    for i in range(order + 1):
        for k in range(order + 1):
            w = m[i, k]
            for j in range(n):
                new[i, j] += w * D[k, j]
    D[: order + 1] = new


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _scaled_norm(v, y, atol, rtol, const, b):
    """RMS over the phi rows of ``const v / (atol + rtol |y|)``."""
    acc = 0.0
    count = 0
    for j in range(0, v.size, b):
        e = const * v[j] / (atol + rtol * abs(y[j]))
        acc += e * e
        count += 1
    return np.sqrt(acc / count)


@numba.njit(cache=True)
def _update_differences(D, order, d):
    """Backward differences after an accepted step with correction ``d``."""
    n = D.shape[1]
    for j in range(n):
        D[order + 2, j] = d[j] - D[order + 1, j]
        D[order + 1, j] = d[j]
    for i in range(order, -1, -1):
        for j in range(n):
            D[i, j] += D[i + 1, j]


class _SparseLU:
    """Fallback factorisation with SuperLU on the cyclic matrix (reference / comparison)."""

    def __init__(self, blocks: NDArray):
        import scipy.sparse.linalg as spla

        self._lu = spla.splu(to_sparse(blocks).tocsc())

    def solve(self, rhs: NDArray) -> NDArray:
        return self._lu.solve(rhs)


@numba.njit(cache=True)
def _newton_residual(f, psi, d, b, c, c_lu, out):
    """Newton right-hand side: ``c f - psi - d`` on phi rows, ``c_lu f`` on algebraic rows."""
    for j0 in range(0, f.size, b):
        out[j0] = c * f[j0] - psi[j0] - d[j0]
        for j in range(j0 + 1, j0 + b):
            out[j] = c_lu * f[j]


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _phi_in_range(y, b):
    for j in range(0, y.size, b):
        if not (0.0 < y[j] < 1.0):
            return False
    return True


@numba.njit(cache=True)
def _newton_matrix(jac, c, mass, out):
    """``out = M - c J`` in block storage (M diagonal, one value per field)."""
    n, w, b, _ = jac.shape
    p = (w - 1) // 2
    for i in range(n):
        for d in range(w):
            for r in range(b):
                for q in range(b):
                    out[i, d, r, q] = -c * jac[i, d, r, q]
        for r in range(b):
            out[i, p, r, r] += mass[r]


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
    ) -> None:
        super().__init__(
            disc, t0, y0, rtol=rtol, atol=atol, max_step=max_step, first_step=first_step, check=check
        )
        if not 1 <= max_order <= MAX_ORDER:
            raise ValueError(f"max_order = {max_order} is out of range: 1 <= max_order <= {MAX_ORDER}")
        if linear_solver not in ("block", "splu"):
            raise ValueError(f"linear_solver = {linear_solver!r}: choose 'block' or 'splu'")
        self.max_order = int(max_order)
        self.alpha, self.error_const = _coefficients(_KAPPA_NDF if ndf else np.zeros(MAX_ORDER + 1))
        self.jacobian_max_age = int(jacobian_max_age)
        self.refactor_threshold = float(refactor_threshold)
        self.linear_solver = linear_solver
        self.min_step = float(min_step)
        self.newton_tol = float(newton_tol)

        self._mass = disc.mass_diagonal
        self._diff = disc.differential
        self._b = disc.n_fields

        f0 = self._rhs(self.y)
        ydot0 = np.where(self._diff, f0, 0.0)
        self.h = self._initial_step(self.y, ydot0) if first_step is None else float(first_step)
        self.h = min(self.h, self.max_step)
        self.order = 1
        self.D = np.zeros((MAX_ORDER + 3, self.y.size))
        self.D[0] = self.y
        self.D[1] = ydot0 * self.h
        self.n_equal_steps = 0
        self._y_pred = np.empty_like(self.y)
        self._psi = np.empty_like(self.y)
        self._scale = np.empty_like(self.y)
        self.jac = self._jacobian(self.y)
        self.jac_current = True
        self.jac_age = 0
        self.lu = None
        self._lu_store = None
        self._matrix = None
        self._failure = "none"
        self.c_lu = np.nan
        self._rate = 1.0

    # ------------------------------------------------------------------ plumbing
    def _rhs(self, y: NDArray) -> NDArray:
        self.stats.rhs_calls += 1
        return self.disc.rhs(y)

    def _jacobian(self, y: NDArray) -> NDArray:
        self.stats.jacobians += 1
        return self.disc.jacobian(y)

    def _factor(self, c: float) -> bool:
        """Factorise ``M - c J``; False when the matrix is singular to working precision."""
        if self._matrix is None:
            self._matrix = np.empty_like(self.jac)
        _newton_matrix(self.jac, c, self._mass[: self._b], self._matrix)
        self.stats.factorizations += 1
        self.lu = None
        try:
            if self.linear_solver == "splu":
                self._lu_store = _SparseLU(self._matrix)
            elif self._lu_store is None:
                from ..linalg import CyclicBlockBandedLU

                self._lu_store = CyclicBlockBandedLU(self._matrix)
            else:
                self._lu_store.refactor(self._matrix)
        except (np.linalg.LinAlgError, RuntimeError, ValueError):
            # singular, or non-finite entries (a state the step has driven out of range)
            self._lu_store = None
            return False
        self.lu = self._lu_store
        self.c_lu = c
        self._rate = 1.0
        return True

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
    def _newton(self, y_pred: NDArray, c: float, psi: NDArray, scale: NDArray):
        """Solve ``M (psi + d) = c f(y_pred + d)`` by modified Newton; returns (ok, y, d).

        Convergence test of CVODE/IDA: the iteration stops when ``|dy| min(1, rate)`` is
        below the tolerance, with the convergence rate carried over from earlier steps, so
        a good predictor with a fresh matrix converges in one iteration.
        """
        d = np.zeros_like(y_pred)
        y = y_pred.copy()
        r = np.empty_like(y_pred)
        if not _phi_in_range(y, self._b):
            self._failure = _PREDICTOR_OUT_OF_RANGE
            return False, y, d
        # the differential correction of a stale factorisation (c_lu != c) is damped
        factor = 2.0 / (1.0 + c / self.c_lu)
        rate = self._rate
        dy_norm_old = 0.0
        for k in range(NEWTON_MAXITER):
            f = self._rhs(y)
            _newton_residual(f, psi, d, self._b, c, self.c_lu, r)
            dy = self.lu.solve(r)
            self.stats.newton_iterations += 1
            dy_norm, ok = _apply_correction(y, d, dy, scale, self._b, factor)
            if not ok:  # non-finite correction or phi outside (0, 1)
                self._failure = "a Newton iterate left 0 < phi < 1 or was not finite"
                return False, y, d
            if k > 0:
                rate = max(0.3 * rate, dy_norm / dy_norm_old)
            if dy_norm * min(1.0, rate) <= self.newton_tol:
                self._rate = rate
                return True, y, d
            if k > 0:
                observed = dy_norm / dy_norm_old
                remaining = NEWTON_MAXITER - 1 - k
                # diverging, or predicted not to converge in the iterations left
                if observed >= 1.0 or dy_norm * observed**remaining / (1.0 - observed) > self.newton_tol * 10:
                    break
            dy_norm_old = dy_norm
        self._rate = rate
        self._failure = "Newton iterations did not converge"
        return False, y, d

    def _reject(self, factor: float) -> None:
        _change_step(self.D, self.order, factor)
        self.h *= factor
        self.n_equal_steps = 0
        self.stats.failed_steps += 1

    def step(self) -> None:
        """Take one accepted step (retrying with smaller steps as needed)."""
        while True:
            if self.h < self.min_step * max(1.0, abs(self.t)):
                raise IntegrationError(
                    self.t, self.h,
                    f"step size underflow after repeated failures (last: {self._failure}); if phi "
                    "approaches 0 or 1, a smaller atol may help",
                )
            order = self.order
            t_new = self.t + self.h
            D = self.D
            y_pred, psi, scale = self._y_pred, self._psi, self._scale
            _predict(D, order, _GAMMA / self.alpha[order], self.atol, self.rtol, y_pred, psi, scale)
            c = self.h / self.alpha[order]

            converged = False
            while True:
                if (
                    self.lu is None
                    or abs(c / self.c_lu - 1.0) > self.refactor_threshold
                ) and not self._factor(c):
                    converged = False  # singular Newton matrix: retry with a smaller step
                    self._failure = "the Newton matrix was singular or not finite"
                    break
                converged, y_new, d = self._newton(y_pred, c, psi, scale)
                if converged or self.jac_current or self._failure == _PREDICTOR_OUT_OF_RANGE:
                    break  # (a fresh Jacobian cannot help a predictor outside 0 < phi < 1)
                self.jac = self._jacobian(y_pred)
                self.jac_current = True
                self.jac_age = 0
                self.lu = None
            if not converged:
                self.stats.newton_failures += 1
                self._reject(0.25)
                continue

            message = None if self.check is None else self.check(y_new)
            if message is not None:
                self._failure = message
                self._reject(0.5)
                continue

            error_norm = _scaled_norm(d, y_new, self.atol, self.rtol, self.error_const[order], self._b)
            if error_norm > 1.0:
                factor = max(MIN_FACTOR, SAFETY * error_norm ** (-1.0 / (order + 1)))
                self.stats.error_test_failures += 1
                self._failure = f"local error test failed (error norm {error_norm:.3g})"
                self._reject(factor)
                continue
            break

        # accepted
        self.stats.steps += 1
        self.t = t_new
        self.y = y_new
        self.jac_current = False
        self.jac_age += 1
        _update_differences(D, order, d)
        if self.jac_age >= self.jacobian_max_age:
            self.jac = self._jacobian(y_new)
            self.jac_current = True
            self.jac_age = 0
            self.lu = None

        self.n_equal_steps += 1
        if self.n_equal_steps < order + 1:
            return
        args = (y_new, self.atol, self.rtol)
        err_m = (
            _scaled_norm(D[order], *args, self.error_const[order - 1], self._b) if order > 1 else np.inf
        )
        err_p = (
            _scaled_norm(D[order + 2], *args, self.error_const[order + 1], self._b)
            if order < self.max_order
            else np.inf
        )
        with np.errstate(divide="ignore"):
            norms = np.array([err_m, error_norm, err_p])
            factors = norms ** (-1.0 / np.arange(order, order + 3))
        delta = int(np.argmax(factors)) - 1
        self.order = order + delta
        factor = min(MAX_FACTOR, SAFETY * float(np.max(factors)))
        factor = min(factor, self.max_step / self.h)
        _change_step(self.D, self.order, factor)
        self.h *= factor
        self.n_equal_steps = 0

    def _interpolate(self, t: float) -> NDArray:
        order = self.order
        if t == self.t:
            return self.D[0].copy()
        x = (t - (self.t - self.h * np.arange(order))) / (self.h * (1 + np.arange(order)))
        return self.D[0] + self.D[1 : order + 1].T @ np.cumprod(x)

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
        Jacobian, the coefficient of its factorisation (NaN: none), the Newton convergence rate
        carried between steps and the work counters (``stats_<counter>``).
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
            "newton_rate": self._rate,
        }
        state.update(self._stats_state())
        return state

    @classmethod
    def restore(cls, disc: Discretisation, state: Mapping[str, Any], **options: Any) -> BDFIntegrator:
        """A BDF integrator continuing bit-identically from :meth:`checkpoint_state` output.

        The Newton matrix is refactorised with the checkpointed Jacobian and coefficient, so
        every later step is the step an uninterrupted integration takes.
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
            integ._factor(c_lu)
        else:
            integ.lu = None
            integ.c_lu = np.nan
        integ._rate = float(state["newton_rate"])
        integ.stats = cls._stats_from_state(state)
        return integ
