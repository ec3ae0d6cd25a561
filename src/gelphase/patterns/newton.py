r"""Steady states by Newton's method on the bordered system: :func:`steady_state`.

The ``N`` network equations sum to zero identically (conservation), and the grid preserves
translations only nearly (it pins the phase). Newton's method is applied to the bordered system

.. math::

    f_\phi(y) + a\,\mathbf 1 + b\,t = 0, \qquad f_{\rm aux}(y) = 0, \qquad
    \tfrac1N\textstyle\sum_i \phi_i = \bar\phi, \qquad \tfrac1N\sum_i t_i\phi_i = 0,

with ``t_i = sin(2 pi (i - c) / N)``, odd about the pattern centre ``c`` (in units of dx, 0 or
1/2), and multipliers ``a``, ``b`` that vanish at the solution (``a`` by conservation, ``b`` by
the reflection symmetry). The Jacobian is the analytic one of
:meth:`~gelphase.discretisation.Discretisation.jacobian_sparse` plus the border (sparse LU);
steps are damped by an affine-invariant natural monotonicity test. The period has ``N`` points
and ``dx = lambda / N``; along a branch in ``lambda`` ``N`` is fixed and ``dx`` scales.

If damped Newton fails from the start profiles (:mod:`~gelphase.patterns.guesses`),
pseudo-transient continuation (implicit-Euler steps with growing time step) takes over.
The damped Newton iteration here is also the corrector of the continuation.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from ..parameters import ParameterError, Parameters
from .guesses import initial_guess
from .model import _DEFAULT_TOL, PatternError, _resample_periodic, _row_scale, make_discretisation
from .state import PatternState

__all__ = ["steady_state"]


@dataclass
class _System:
    """The bordered steady-state system at fixed parameters and period."""

    params: Parameters
    period: float
    n_points: int
    centre: float = 0.0

    def __post_init__(self) -> None:
        self.disc = make_discretisation(self.params, self.period, self.n_points)
        self.b = self.disc.n_fields
        n = self.n_points
        # odd under the reflection about the pattern centre: the phase condition
        self.t = np.sin(2.0 * np.pi * (np.arange(n) - self.centre) / n)
        self.size = n * self.b + 2

    def residual(self, z: NDArray) -> NDArray:
        n, b = self.n_points, self.b
        y = z[: n * b]
        a, beta = z[n * b], z[n * b + 1]
        r = np.empty(self.size)
        r[: n * b] = self.disc.rhs(y)
        r[: n * b : b] += a + beta * self.t
        phi = y[::b]
        r[n * b] = phi.mean() - self.params.phi_mean
        r[n * b + 1] = np.dot(self.t, phi) / n
        return r

    def jacobian(self, z: NDArray) -> sp.csc_matrix:
        n, b = self.n_points, self.b
        y = z[: n * b]
        J = self.disc.jacobian_sparse(y)
        idx = np.arange(n) * b
        col_a = sp.csc_matrix((np.ones(n), (idx, np.zeros(n, int))), shape=(n * b, 1))
        col_b = sp.csc_matrix((self.t, (idx, np.zeros(n, int))), shape=(n * b, 1))
        row_m = sp.csr_matrix((np.full(n, 1.0 / n), (np.zeros(n, int), idx)), shape=(1, n * b))
        row_t = sp.csr_matrix((self.t / n, (np.zeros(n, int), idx)), shape=(1, n * b))
        return sp.bmat([[J, col_a, col_b], [row_m, None, None], [row_t, None, None]], format="csc")

    def pack(self, y: NDArray, a: float = 0.0, beta: float = 0.0) -> NDArray:
        return np.concatenate([y, [a, beta]])

    def unpack(self, z: NDArray) -> tuple[NDArray, float, float]:
        m = self.n_points * self.b
        return z[:m], float(z[m]), float(z[m + 1])


def _phi_ok(system: _System, z: NDArray) -> bool:
    """Finite, 0 < phi < 1 and inside the law's admissible set (``Discretisation.check_state``)."""
    m = system.n_points * system.b
    return bool(np.all(np.isfinite(z)) and system.disc.check_state(z[:m]) is None)


def _newton(
    system: _System,
    z: NDArray,
    *,
    tol: float,
    maxiter: int,
    extra: Callable[[NDArray], tuple[NDArray, sp.spmatrix]] | None = None,
) -> tuple[NDArray, int, bool]:
    """Damped Newton's method (affine-invariant natural monotonicity test).

    ``extra(Z)`` returns ``(residual, jacobian)`` of an augmented system whose first unknowns
    are those of ``system`` (used by the continuation corrector); without it the bordered
    steady-state system of ``system`` is solved. Converged when the network rows of the
    residual are below ``tol`` and every row is below ``tol`` relative to the size of its terms
    (round-off), after which at most two more steps polish while they help.
    """
    b, m = system.b, system.n_points * system.b

    def evaluate(Z, with_jacobian: bool):
        if extra is None:
            return system.residual(Z), (system.jacobian(Z) if with_jacobian else None)
        res, jac = extra(Z)
        return res, jac

    def converged(Z, r, J) -> tuple[bool, float]:
        rel = np.abs(r) / _row_scale(J, Z, r)
        measure = max(float(np.max(np.abs(r[:m:b]))) / tol, float(np.max(rel)) / tol)
        return measure <= 1.0, measure

    r, J = evaluate(z, True)
    polish = 0
    best: tuple[float, NDArray, int] | None = None  # (measure, state, iterations)
    for it in range(maxiter + 1):
        ok, measure = converged(z, r, J)
        if ok:
            if best is None or measure < best[0]:
                best = (measure, z, it)
            if polish >= 2 or measure < 1e-3:
                break
            polish += 1
        if it == maxiter:
            break
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", spla.MatrixRankWarning)
                lu = spla.splu(sp.csc_matrix(J))
            step = lu.solve(-r)
        except (RuntimeError, spla.MatrixRankWarning):
            break
        if not np.all(np.isfinite(step)):
            break
        step_norm = np.linalg.norm(step)
        lam = 1.0
        phi, dphi = z[:m:b], step[:m:b]
        neg, pos = dphi < 0, dphi > 0
        if np.any(neg):
            lam = min(lam, 0.95 * float(np.min(phi[neg] / -dphi[neg])))
        if np.any(pos):
            lam = min(lam, 0.95 * float(np.min((1.0 - phi[pos]) / dphi[pos])))
        accepted = False
        while lam >= 1e-6:
            zn = z + lam * step
            if _phi_ok(system, zn):
                rn, _ = evaluate(zn, False)
                if np.all(np.isfinite(rn)):
                    simplified = lu.solve(-rn)
                    if (
                        np.linalg.norm(simplified) <= (1.0 - 0.25 * lam) * step_norm
                        or ok
                        or step_norm < 1e-10
                    ):
                        accepted = True
                        break
            lam *= 0.5
        if not accepted:
            break
        z = zn
        r, J = evaluate(z, True)
    if best is not None:
        # while polishing, the best state seen is kept
        return best[1], best[2], True
    ok, measure = converged(z, r, J)
    return z, maxiter, ok


def _pseudo_transient(
    system: _System, z: NDArray, *, tol: float, maxiter: int = 400, dt0: float = 1.0
) -> tuple[NDArray, bool]:
    """Pseudo-transient continuation: implicit-Euler steps, dt grown as the residual falls."""
    b, m = system.b, system.n_points * system.b
    mass = np.zeros(system.size)
    mass[:m:b] = 1.0
    r = system.residual(z)
    norm = np.linalg.norm(r)
    dt = dt0
    for _ in range(maxiter):
        A = sp.diags(mass / dt) - system.jacobian(z)
        try:
            step = spla.splu(sp.csc_matrix(A)).solve(r)
        except RuntimeError:
            dt *= 0.25
            continue
        zn = z + step
        if not _phi_ok(system, zn):
            dt *= 0.25
            if dt < 1e-12:
                return z, False
            continue
        rn = system.residual(zn)
        nn = np.linalg.norm(rn)
        if not np.isfinite(nn):
            dt *= 0.25
            continue
        dt = min(dt * max(0.5, min(4.0, norm / max(nn, 1e-300))), 1e15)
        z, r, norm = zn, rn, nn
        if np.max(np.abs(r)) <= 1e-6:
            return z, True
    return z, False


def steady_state(
    params: Parameters,
    period: float,
    *,
    dx: float = 0.5,
    n_points: int | None = None,
    initial: ArrayLike | PatternState | None = None,
    guess: Literal["auto", "tanh", "cosine"] = "auto",
    tol: float = _DEFAULT_TOL,
    maxiter: int = 60,
    droplets: int | None = 1,
    centre: float | None = None,
) -> PatternState:
    """The steady periodic pattern of period ``period`` (one droplet per period).

    Parameters
    ----------
    params : Parameters
        Model parameters.
    period : float
        Period lambda (lab frame).
    dx : float
        Target grid spacing; ``N = round(period / dx)`` points (ignored if ``n_points`` or a
        :class:`PatternState` ``initial`` is given).
    n_points : int, optional
        Number of grid points on the period (then ``dx = period / n_points``).
    initial : array or PatternState, optional
        Start profile phi (resampled to N points if needed; it should be symmetric about
        ``x = 0``) or a state to start from (its N is used unless ``n_points`` is given).
    guess : {"auto", "tanh", "cosine"}
        Start profile built here when ``initial`` is None; ``"auto"`` tries tanh then cosine.
    tol : float
        Accept when ``max_i |phi_t,i| <= tol`` and every row's residual is below ``tol``
        relative to the size of its terms (round-off); at most two further steps polish.
    maxiter : int
        Newton iterations per attempt.
    droplets : int or None
        Accept only states with this many droplets per period (``2 * droplets`` crossings of
        ``phi_mean``); None accepts any non-homogeneous state (amplitude > 1e-6).
    centre : {0, 0.5}, optional
        Reflection centre in units of dx (default: that of a state ``initial``, else 0). A state
        ``initial`` with the other centre is shifted by half a grid spacing.

    Returns
    -------
    PatternState

    Raises
    ------
    PatternError
        If no attempt converges.
    """
    if not (isinstance(period, (int, float, np.floating)) and math.isfinite(period) and period > 0):
        raise ParameterError(f"period = {period!r} is out of range: the period must be > 0")
    if n_points is None:
        if isinstance(initial, PatternState):
            n_points = initial.n_points
        else:
            if not dx > 0:
                raise ParameterError(f"dx = {dx!r} is out of range: dx must be > 0")
            n_points = max(int(round(period / dx)), 16)
    old_centre = initial.centre if isinstance(initial, PatternState) else 0.0
    if centre is None:
        centre = old_centre
    if centre not in (0.0, 0.5):
        raise ParameterError(f"centre = {centre!r}: use 0 (grid point) or 0.5 (half point)")
    system = _System(params, float(period), int(n_points), float(centre))
    starts: list[NDArray] = []
    if initial is not None:
        phi0 = initial.phi if isinstance(initial, PatternState) else np.asarray(initial, float)
        n_old = phi0.size
        shift = (centre / system.n_points) - (old_centre / n_old)
        phi0 = _resample_periodic(phi0, system.n_points, shift)
        phi0 = phi0 + (params.phi_mean - phi0.mean())
        starts.append(phi0)
    else:
        kinds = ("tanh", "cosine") if guess == "auto" else (guess,)
        for kind in kinds:
            starts.append(initial_guess(params, period, system.n_points, kind, centre=centre))
    last_error = "no start profile"
    for phi0 in starts:
        if phi0.min() <= 0.0 or phi0.max() >= 1.0:
            last_error = "start profile leaves 0 < phi < 1"
            continue
        z = system.pack(system.disc.consistent_state(phi0))
        z, iters, ok = _newton(system, z, tol=tol, maxiter=maxiter)
        if not ok:
            zp, ok_p = _pseudo_transient(system, system.pack(system.disc.consistent_state(phi0)), tol=tol)
            if ok_p:
                z, iters, ok = _newton(system, zp, tol=tol, maxiter=maxiter)
        if not ok:
            last_error = "Newton's method did not converge"
            continue
        y, a, beta = system.unpack(z)
        problem = system.disc.check_state(y)
        if problem is not None:
            last_error = f"converged to an inadmissible state ({problem})"
            continue
        state = PatternState(params, float(period), y.copy(), iters, (a, beta), float(centre))
        if state.amplitude < 1e-6:
            last_error = "converged to the homogeneous state"
            continue
        if droplets is not None and state.interfaces != 2 * droplets:
            last_error = f"converged to a state with {state.interfaces // 2} droplets per period"
            continue
        return state
    raise PatternError(
        f"no steady pattern found for period {period:g} with {params}: {last_error}"
    )
