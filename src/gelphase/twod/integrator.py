r"""Implicit adaptive time integration of the 2D DAE: NDF/BDF with Newton-Krylov.

The step formulas, order and step-size control, error test and output interpolation are those
of gelphase's 1D integrator (:mod:`gelphase.integrators.bdf`: the NDF of Shampine & Reichelt,
orders 1-5, whose compiled bookkeeping pieces are reused here); the linear algebra is what
differs. Per point the state is ``z = (J, u1, u2, p)``: the swelling ``J`` (the differential
variable; the local error test runs over it) and the displacement and pore pressure, slaved to
it by mechanical equilibrium. A step with coefficient ``c = h/alpha_k`` solves

.. math::

    PJ(u) - (J_\mathrm{pred} - \psi_J) - c\,D\cdot((1-\phi)JC^{-1}Dp) = 0,\qquad
    D^T(S - p\operatorname{cof}F) = 0

(:meth:`~gelphase.twod.discretisation.Discretisation2D.residual`) by Newton's method; each
Newton correction by GMRES (:mod:`gelphase.twod.krylov`) on exact Jacobian-vector products,
preconditioned by the exact Fourier-space inverse of the Newton matrix at the homogeneous state.
Newton iterations stop on the scaled correction of ``J`` (CVODE's rate-based test, as in 1D).

States are returned at output times from the step polynomial, then made consistent: the
displacement and pressure are re-solved for the interpolated swelling (``c = 0``), so that every
output is in mechanical equilibrium to round-off. Checkpoints (:meth:`KrylovNDF.checkpoint_state`)
continue bit-identically.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..integrators.base import IntegrationError, IntegratorStats
from ..integrators.bdf import (
    _GAMMA, _KAPPA_NDF, MAX_ORDER, MIN_FACTOR, NEWTON_MAXITER, SAFETY, _accept, _change_step,
    _coefficients, _predict, _rate_update, _scaled_norm, interpolate,
)
from .discretisation import Discretisation2D
from .krylov import gmres

__all__ = ["KrylovNDF", "KrylovStats", "ConsistencyError", "consistent_state", "initial_state",
           "SOLVERS_2D"]

#: highest order of a scheme that names none (``disc.max_order``): NDF2, the A-stable one (both
#: registered schemes name 5, measured in benchmarks/RESULTS.md, "Integrator order")
DEFAULT_MAX_ORDER = 2
#: relative GMRES tolerance of the Newton corrections in a step
STEP_KRYLOV_RTOL = 1e-4
#: ... and of the consistent-state solves (initial state, outputs)
CONSISTENT_KRYLOV_RTOL = 1e-8
#: consistent states: swelling residual per mean swelling, force residual per stress scale
#: and grid spacing
CONSISTENT_J_TOL = 1e-12
CONSISTENT_FORCE_TOL = 1e-10
#: a target swelling whose mean is within this (relative) of the cell's is given the cell's mean
#: exactly (round-off of its transforms); farther off it is a ConsistencyError
TARGET_MEAN_RTOL = 1e-9
#: the Newton contraction rate carried into a step is at least this (a first iterate is
#: accepted only when its correction is below newton_tol / rate)
MIN_CARRIED_RATE = 0.2
#: largest GMRES iteration count per solve
KRYLOV_MAXITER = 300
#: how the Newton matrix is applied in the step's GMRES (KrylovNDF, ``jacobian_product``)
JACOBIAN_PRODUCTS = ("difference", "complex-step")
DEFAULT_JACOBIAN_PRODUCT = "difference"


class ConsistencyError(RuntimeError):
    """The displacement could not be put in mechanical equilibrium for the given swelling."""


@dataclasses.dataclass
class KrylovStats(IntegratorStats):
    """The common counters plus the Krylov work: ``krylov_iterations`` (operator applications
    in GMRES) and ``consistent_solves`` (equilibrium re-solves at outputs)."""

    krylov_iterations: int = 0
    consistent_solves: int = 0


def _weights(disc: Discretisation2D) -> NDArray:
    """GMRES unknown weights: displacements per grid spacing, pressures per stress scale."""
    h = min(disc.grid.spacing)
    pb = disc.phi_mean
    fpp = abs(1.0 / pb + 1.0 / (1.0 - pb) - 2.0 * disc.chi)
    stress = max(disc.values["G"] + disc.values["K"], pb * pb * fpp, 1e-3)
    w = np.empty((3,) + disc.shape)
    w[0] = w[1] = 1.0 / h
    w[2] = 1.0 / stress
    return w


def _remove_gauge_means(D: NDArray) -> None:
    """Remove the node means of ``u1``, ``u2`` and ``p`` from the state and every difference in
    ``D`` (shape ``(rows, N1 N2 4)``), in place.

    A uniform displacement (a translation of the cell) and a uniform pressure are null directions
    of every residual, and the Newton corrections have no component on them (the preconditioners
    return zero-mean corrections), so their means follow the predictor alone: an extrapolation
    from the step history that nothing corrects. With orders above 2 and growing steps it
    amplifies the round-off of those means without bound (measured: a 32 x 32 run with NDF up to
    order 5 had |u| = 2e4 and p = -588 everywhere at t = 6e4, and its output solve failed on the
    round-off of the displacement gradients). The gauge ``mean(u) = mean(p) = 0`` is that of the
    initial state; keeping it changes no residual."""
    V = D.reshape(D.shape[0], -1, 4)
    V[:, :, 1:] -= V[:, :, 1:].mean(axis=1, keepdims=True)


def _admissible(disc: Discretisation2D, J: NDArray) -> bool:
    return bool(np.all(np.isfinite(J)) and np.all(J > disc.phi0))


def consistent_state(
    disc: Discretisation2D, J_target: NDArray, w0: NDArray | None = None, *, max_newton: int = 30,
    stats: KrylovStats | None = None,
) -> NDArray:
    """Displacement and pore pressure ``w = (u1, u2, p)`` in mechanical equilibrium with
    ``P J(u) = P J_target`` (``c = 0``), by damped Newton-Krylov from ``w0`` (default 0).

    A scheme with ``disc.equilibrium_shift = eps > 0`` (the local scheme) is put in equilibrium
    with ``P J(u) = P J_target + eps Darcy(u, p)`` instead: the swelling an implicit Euler step of
    size ``eps`` after ``J_target``. On the pressure modes that its nodal swelling hardly sees the
    ``c = 0`` problem is nearly singular and a round-off inconsistency of ``J_target`` there makes
    a pressure of any size; the Darcy term fixes them (``docs/model2d.md`` section 11).

    Converged when the swelling residual is below ``1e-12 J_mean`` and the force residual below
    ``1e-10`` times the stress scale per grid spacing (round-off of the stress divergence).
    ``J_target`` must have the cell's mean swelling (to :data:`TARGET_MEAN_RTOL`; the difference,
    round-off of its transforms, is removed). Raises :class:`ConsistencyError` when the mean is
    farther off or Newton does not converge.
    """
    b = disc.project(np.asarray(J_target, dtype=float))
    w = np.zeros((3,) + disc.shape) if w0 is None else np.array(w0, dtype=float)
    # the swelling's sum is the cell volume for every displacement: a target off it by the
    # round-off of its transforms (3e-12 summed over 48 x 48 points) is a residual no Newton
    # correction removes, at the gauge node; give the target the discrete cell mean exactly
    cell_mean = float(np.mean(disc.fields(np.zeros(disc.shape), np.zeros(disc.shape)).J))
    offset = cell_mean - float(np.mean(b))
    if not abs(offset) <= TARGET_MEAN_RTOL * cell_mean:
        raise ConsistencyError(
            f"the target swelling's mean {cell_mean - offset!r} is not the cell's mean swelling "
            f"{cell_mean!r} (relative difference {abs(offset) / cell_mean:.1e}, more than "
            f"{TARGET_MEAN_RTOL:g}): no displacement of the periodic cell changes its volume"
        )
    b = b + offset
    weights = _weights(disc)
    tol_J = CONSISTENT_J_TOL * disc.J_mean
    tol_u = CONSISTENT_FORCE_TOL * weights[0, 0, 0] / weights[2, 0, 0]
    disc.adapt_preconditioner(disc.fields(w[0], w[1]))
    eps = float(disc.equilibrium_shift)
    r = disc.residual(w, b, eps)

    def merit(res: NDArray) -> float:
        return max(float(np.max(np.abs(res[0]))) / tol_J, float(np.max(np.abs(res[1:]))) / tol_u)

    m = merit(r)
    for _ in range(max_newton):
        if m <= 1.0:
            return w
        try:
            res = gmres(lambda v: disc.jvp(w, v, b, eps), -r, lambda x: disc.precondition(x, 0.0),
                        weights, rtol=CONSISTENT_KRYLOV_RTOL, maxiter=3 * KRYLOV_MAXITER)
        except np.linalg.LinAlgError as exc:
            raise ConsistencyError(f"the preconditioner met a singular Newton matrix ({exc})") from exc
        if stats is not None:
            stats.krylov_iterations += res.iterations
            stats.newton_iterations += 1
        step = 1.0
        while True:
            trial = w + step * res.x
            s = disc.fields(trial[0], trial[1])
            if disc.admissible(s):
                r_trial = disc.residual(trial, b, eps)
                m_trial = merit(r_trial)
                if np.isfinite(m_trial) and (m_trial < m or m_trial <= 1.0):
                    break
            step *= 0.5
            if step < 1e-3:
                raise ConsistencyError(
                    "no admissible equilibrium displacement found for the given swelling (the "
                    f"line search failed at residual {m:.3g} times the tolerance)"
                )
        w, r, m = trial, r_trial, m_trial
    if m <= 1.0:
        return w
    raise ConsistencyError(
        f"Newton did not converge to mechanical equilibrium in {max_newton} iterations "
        f"(residual {m:.3g} times the tolerance)"
    )


def initial_state(disc: Discretisation2D, J_target: NDArray) -> NDArray:
    """The consistent state ``(P J, u1, u2, p)`` (shape ``(N1, N2, 4)``) of the swelling
    ``J_target``: :func:`consistent_state`, with the projected swelling of its displacement."""
    w = consistent_state(disc, J_target)
    z0 = np.empty(disc.shape + (4,))
    z0[..., 0] = disc.project(disc.fields(w[0], w[1]).J)
    z0[..., 1:] = np.moveaxis(w, 0, -1)
    return z0


class KrylovNDF:
    """Variable-order NDF/BDF integrator of the 2D DAE with Newton-Krylov steps.

    Parameters
    ----------
    disc : Discretisation2D
    t0 : float
    z0 : ndarray, shape ``(N1, N2, 4)``
        Consistent initial state ``(J, u1, u2, p)`` (:func:`consistent_state`).
    rtol, atol : float
        Tolerances of the local error test on ``J``.
    max_step, first_step, min_step, newton_tol
        As for :class:`gelphase.integrators.bdf.BDFIntegrator`.
    max_order : int, optional
        Highest order (1..5). Default: the scheme's own ``disc.max_order``
        (:data:`DEFAULT_MAX_ORDER` if it names none; 5 for both registered schemes). Orders above
        2 are not A-stable; with orders up to 5 the runs of both schemes take 36-41 % fewer steps
        and are closer to a reference at 100 times smaller tolerances (``benchmarks/RESULTS.md``,
        "Integrator order"), and the means of the displacement and pressure, which only the
        predictor moves, are removed after every step (:func:`_remove_gauge_means`).
    krylov_rtol : float
        Relative GMRES tolerance of the Newton corrections.
    adaptive_preconditioner : bool
        Re-linearise the Fourier preconditioner about the effective homogeneous state of each
        step's predictor (:meth:`Discretisation2D.adapt_preconditioner`; default). False keeps
        the linearisation about the mean state.
    jacobian_product : {"difference", "complex-step"}
        How GMRES applies the Newton matrix: a one-sided difference quotient of the residual
        (:meth:`Discretisation2D.jvp_difference`; one residual per product, the default) or
        the complex-step derivative (:meth:`Discretisation2D.jvp`; exact to round-off, about
        three residuals). Both give the same GMRES iterates to the Newton tolerance
        (``benchmarks/RESULTS.md``, "2D solver"). The consistent-state solves (initial state,
        outputs) always use the complex step.
    """

    name: ClassVar[str] = "krylov_ndf"
    exact_restart: ClassVar[bool] = True

    def __init__(
        self,
        disc: Discretisation2D,
        t0: float,
        z0: NDArray,
        *,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        max_step: float = np.inf,
        first_step: float | None = None,
        max_order: int | None = None,
        min_step: float = 1e-14,
        newton_tol: float = 0.1,
        krylov_rtol: float = STEP_KRYLOV_RTOL,
        adaptive_preconditioner: bool = True,
        jacobian_product: str = DEFAULT_JACOBIAN_PRODUCT,
    ) -> None:
        if max_order is None:
            max_order = int(getattr(disc, "max_order", DEFAULT_MAX_ORDER))
        if not 1 <= max_order <= MAX_ORDER:
            raise ValueError(f"max_order = {max_order} is out of range: 1 <= max_order <= {MAX_ORDER}")
        if jacobian_product not in JACOBIAN_PRODUCTS:
            raise ValueError(f"jacobian_product = {jacobian_product!r} is not one of "
                             f"{', '.join(map(repr, JACOBIAN_PRODUCTS))}")
        self.jacobian_product = jacobian_product
        self.disc = disc
        self.t = float(t0)
        self.rtol, self.atol = float(rtol), float(atol)
        self.max_step = float(max_step)
        self.max_order = int(max_order)
        self.min_step = float(min_step)
        self.newton_tol = float(newton_tol)
        self.krylov_rtol = float(krylov_rtol)
        self.adaptive_preconditioner = bool(adaptive_preconditioner)
        self.stats = KrylovStats()
        self.alpha, self.error_const = _coefficients(_KAPPA_NDF)
        self._weights_ndf = [_GAMMA / a if a > 0 else _GAMMA * 0.0 for a in self.alpha]
        self._gmres_weights = _weights(disc)
        z0 = np.array(z0, dtype=float).reshape(disc.shape + (4,))
        self.z = z0.ravel().copy()
        self.n = self.z.size
        ydot = np.zeros_like(z0)
        ydot[..., 0] = disc.darcy(z0[..., 1], z0[..., 2], z0[..., 3])
        self.stats.rhs_calls += 1
        ydot = ydot.ravel()
        if first_step is None:
            J = z0[..., 0]
            sc = self.atol + self.rtol * np.abs(J)
            d0 = float(np.sqrt(np.mean((J / sc) ** 2)))
            d1 = float(np.sqrt(np.mean((ydot[0::4] / sc.ravel()) ** 2)))
            h = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
            self.h = float(min(h, 1e-2))
        else:
            self.h = float(first_step)
        self.h = min(self.h, self.max_step)
        self.order = 1
        self.D = np.zeros((MAX_ORDER + 3, self.n))
        self.D[0] = self.z
        self.D[1] = ydot * self.h
        self.n_equal_steps = 0
        self._rate = 1.0
        self._failure = "none"

    # ------------------------------------------------------------------ helpers
    @property
    def step_size(self) -> float:
        return self.h

    def _split(self, z: NDArray) -> NDArray:
        """``w = (u1, u2, p)`` of a flat state, shape ``(3, N1, N2)``."""
        return np.moveaxis(z.reshape(self.disc.shape + (4,))[..., 1:], -1, 0).copy()

    def _join(self, J: NDArray, w: NDArray, out: NDArray) -> None:
        Z = out.reshape(self.disc.shape + (4,))
        Z[..., 0] = J
        Z[..., 1:] = np.moveaxis(w, 0, -1)

    def _newton(self, z_pred: NDArray, psi: NDArray, scale: NDArray, c: float) -> tuple[int, NDArray | None]:
        """Newton-Krylov for the step; ``(outcome, z_new)``; outcome 0 converged, else a reason."""
        disc = self.disc
        Zp = z_pred.reshape(disc.shape + (4,))
        b = Zp[..., 0] - psi.reshape(disc.shape + (4,))[..., 0]
        w = self._split(z_pred)
        scale_J = scale.reshape(disc.shape + (4,))[..., 0]
        J_old = Zp[..., 0]
        rate = max(self._rate, MIN_CARRIED_RATE)
        dnorm_old = 0.0
        if self.adaptive_preconditioner:
            disc.adapt_preconditioner(disc.fields(w[0], w[1]))
        for k in range(NEWTON_MAXITER):
            r = disc.residual(w, b, c)
            self.stats.rhs_calls += 1
            if self.jacobian_product == "difference":
                w_norm = float(np.sqrt(np.mean((self._gmres_weights * w) ** 2)))

                def apply(v, w=w, r=r, w_norm=w_norm):
                    return disc.jvp_difference(w, v, b, c, r, self._gmres_weights, w_norm)
            else:
                def apply(v, w=w):
                    return disc.jvp(w, v, b, c)
            try:
                res = gmres(apply, -r, lambda x: disc.precondition(x, c),
                            self._gmres_weights, rtol=self.krylov_rtol, maxiter=KRYLOV_MAXITER)
            except np.linalg.LinAlgError:  # a preconditioner that factorises met a singular matrix
                self.stats.newton_iterations += 1
                return 4, None
            self.stats.krylov_iterations += res.iterations
            self.stats.newton_iterations += 1
            if not res.converged or not np.all(np.isfinite(res.x)):
                return 2, None
            w = w + res.x
            s = disc.fields(w[0], w[1])
            if not _admissible(disc, s.J) or not disc.admissible(s):
                return 1, None
            J_new = disc.project(s.J)
            dnorm = float(np.sqrt(np.mean(((J_new - J_old) / scale_J) ** 2)))
            J_old = J_new
            outcome, rate = _rate_update(k, rate, dnorm, dnorm_old, self.newton_tol, NEWTON_MAXITER)
            if outcome == 0:
                self._rate = rate
                z_new = np.empty(self.n)
                self._join(J_new, w, z_new)
                return 0, z_new
            if outcome == 2:
                break
            dnorm_old = dnorm
        self._rate = 1.0
        return 3, None

    _FAILURES = {1: "a Newton iterate left the admissible set (phi in (0, 1), law limits)",
                 2: "GMRES did not converge (or gave a non-finite Newton correction)",
                 3: "Newton iterations did not converge",
                 4: "the preconditioner's factorisation met a singular Newton matrix"}

    def _reject(self, factor: float) -> None:
        _change_step(self.D, self.order, factor)
        self.h *= factor
        self.n_equal_steps = 0
        self.stats.failed_steps += 1

    def step(self) -> None:
        """Take one accepted step (retrying with smaller steps as needed)."""
        z_pred, psi, scale = (np.empty(self.n) for _ in range(3))
        while True:
            if self.h < self.min_step * max(1.0, abs(self.t)):
                raise IntegrationError(
                    self.t, self.h, f"step size underflow after repeated failures (last: {self._failure})"
                )
            order = self.order
            _predict(self.D, order, self._weights_ndf[order], self.atol, self.rtol, z_pred, psi, scale)
            c = self.h / self.alpha[order]
            outcome, z_new = self._newton(z_pred, psi, scale, c)
            if outcome != 0:
                self._failure = self._FAILURES[outcome]
                self.stats.newton_failures += 1
                self._reject(0.25)
                continue
            d = z_new - z_pred
            error_norm = _scaled_norm(d, z_new, self.atol, self.rtol, self.error_const[order], 4)
            if error_norm > 1.0:
                factor = max(MIN_FACTOR, SAFETY * error_norm ** (-1.0 / (order + 1)))
                self.stats.error_test_failures += 1
                self._failure = f"local error test failed (error norm {error_norm:.3g})"
                self._reject(factor)
                continue
            break
        self.stats.steps += 1
        self.t += self.h
        self.z[:] = z_new
        self.order, factor, self.n_equal_steps = _accept(
            self.D, order, d, z_new, self.n_equal_steps, error_norm, self.error_const,
            self.max_order, self.atol, self.rtol, 4, self.max_step / self.h,
        )
        _remove_gauge_means(self.D)
        self.z[:] = self.D[0]
        self.h *= factor

    def _interpolate(self, t: float) -> NDArray:
        return interpolate(self.D, self.order, self.t, self.h, t)

    def advance(self, t_out: float) -> NDArray[np.float64]:
        """Integrate up to ``t_out``; the consistent state there, shape ``(N1, N2, 4)``."""
        start = time.perf_counter()
        try:
            while self.t < t_out:
                self.step()
            z = self._interpolate(t_out).reshape(self.disc.shape + (4,))
            if t_out != self.t:
                w = consistent_state(self.disc, z[..., 0], np.moveaxis(z[..., 1:], -1, 0),
                                     stats=self.stats)
                self.stats.consistent_solves += 1
                s = self.disc.fields(w[0], w[1])
                out = np.empty(self.n)
                self._join(self.disc.project(s.J), w, out)
                z = out.reshape(self.disc.shape + (4,))
        except ConsistencyError as exc:
            raise IntegrationError(self.t, self.h, f"output at t = {t_out:.6g}: {exc}") from exc
        finally:
            self.stats.wall_time += time.perf_counter() - start
        return z

    # ------------------------------------------------------------------ checkpoints
    def checkpoint_state(self) -> dict[str, Any]:
        """Time, step size, order, differences ``D``, the Newton rate and the counters."""
        state: dict[str, Any] = {
            "t": self.t, "h": self.h, "order": self.order, "n_equal_steps": self.n_equal_steps,
            "D": self.D.copy(), "newton_rate": self._rate,
        }
        state.update({f"stats_{k}": v for k, v in dataclasses.asdict(self.stats).items()})
        return state

    @classmethod
    def restore(cls, disc: Discretisation2D, state: Mapping[str, Any], **options: Any) -> KrylovNDF:
        """An integrator continuing bit-identically from :meth:`checkpoint_state` output."""
        D = np.array(state["D"], dtype=float)
        options = {**options, "first_step": 1.0}  # replaced below
        integ = cls(disc, float(state["t"]), D[0].reshape(disc.shape + (4,)), **options)
        integ.t = float(state["t"])
        integ.h = float(state["h"])
        integ.order = int(state["order"])
        integ.n_equal_steps = int(state["n_equal_steps"])
        integ.D = D
        integ.z = D[0].copy()
        integ._rate = float(state["newton_rate"])
        integ.stats = KrylovStats.from_dict({k[6:]: v for k, v in state.items() if k.startswith("stats_")})
        return integ


#: the integrators of 2D runs, by name (``solver = ...``)
SOLVERS_2D: tuple[str, ...] = (KrylovNDF.name,)
