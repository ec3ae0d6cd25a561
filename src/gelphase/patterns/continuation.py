"""Pseudo-arclength continuation of a steady pattern: :func:`continue_branch`.

Continuation in the period, in ``"G=K"`` or in any numeric field of
:class:`~gelphase.parameters.Parameters`, with ``ds^2 = mean(dphi^2) + du^2`` (``u`` the
logarithm or the relative value of the parameter) and adaptive steps, at a fixed number of grid
points. A fold is a sign change of ``du/ds``, located by a secant iteration and reported
(:class:`~gelphase.patterns.branches.Fold`); the branch continues past it. A turning point at the
homogeneous state (the pitchfork by which patterns bifurcate from the uniform state) ends the
branch as the bifurcation. Other ends: parameter bounds, the pattern of half the period
(period-doubling branch point), a closed loop, collapse of the step size.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from ..parameters import ParameterError
from .branches import Branch, Fold, _parameter_value, _with_parameter
from .model import _DEFAULT_TOL, _resample_periodic
from .newton import _newton, _System
from .state import PatternState

__all__ = ["continue_branch"]

_POSITIVE = {"period", "phi_mean", "G", "K", "G=K", "ell", "phi0"}


class _Continuation:
    """Pseudo-arclength machinery for one branch at fixed N."""

    def __init__(self, start: PatternState, parameter: str, log: bool, tol: float) -> None:
        self.parameter = parameter
        self.base_params = start.params
        self.base_period = start.period
        self.n_points = start.n_points
        self.centre = start.centre
        self.log = log
        p0 = _parameter_value(start.params, start.period, parameter)
        if log and not p0 > 0:
            raise ParameterError(
                f"{parameter} = {p0:g}: logarithmic continuation needs a positive start value"
            )
        self.scale = 1.0 if log else max(abs(p0), 1e-12)
        self.tol = tol
        self._cache: dict[float, _System] = {}
        sys0 = self.system(self.to_u(p0))
        self.b = sys0.b
        self.m = self.n_points * self.b
        self.weights = np.zeros(sys0.size + 1)
        self.weights[: self.m : self.b] = 1.0 / self.n_points
        self.weights[-1] = 1.0

    # parameter <-> scaled variable u
    def to_u(self, p: float) -> float:
        return math.log(p) if self.log else p / self.scale

    def to_p(self, u: float) -> float:
        return math.exp(u) if self.log else u * self.scale

    def system(self, u: float) -> _System:
        key = float(u)
        sys_ = self._cache.get(key)
        if sys_ is None:
            params, period = _with_parameter(self.base_params, self.base_period, self.parameter,
                                             self.to_p(u))
            sys_ = _System(params, period, self.n_points, self.centre)
            if len(self._cache) > 8:
                self._cache.clear()
            self._cache[key] = sys_
        return sys_

    def residual_u(self, z: NDArray, u: float) -> NDArray:
        """dR/du by central differences."""
        h = 1e-6
        return (self.system(u + h).residual(z) - self.system(u - h).residual(z)) / (2.0 * h)

    def jacobian(self, Z: NDArray) -> sp.csc_matrix:
        z, u = Z[:-1], float(Z[-1])
        Jz = self.system(u).jacobian(z)
        Ru = self.residual_u(z, u)
        return sp.hstack([Jz, sp.csc_matrix(Ru[:, None])], format="csc")

    def tangent(self, Z: NDArray, reference: NDArray) -> NDArray:
        """Unit tangent (weighted norm) with positive projection on ``reference``."""
        A = sp.vstack([self.jacobian(Z), sp.csr_matrix((self.weights * reference)[None, :])],
                      format="csc")
        rhs = np.zeros(A.shape[0])
        rhs[-1] = 1.0
        tau = spla.splu(A).solve(rhs)
        return tau / math.sqrt(float(np.dot(self.weights * tau, tau)))

    def correct(self, Zp: NDArray, row: NDArray, target: float, maxiter: int = 12
                ) -> tuple[NDArray, int, bool]:
        """Newton on ``R(z, u) = 0``, ``row . Z = target``, started from ``Zp``."""

        def extended(Z):
            z, u = Z[:-1], float(Z[-1])
            sys_ = self.system(u)
            r = np.append(sys_.residual(z), float(np.dot(row, Z)) - target)
            Ru = self.residual_u(z, u)
            J = sp.bmat([[sys_.jacobian(z), sp.csc_matrix(Ru[:, None])],
                         [sp.csr_matrix(row[None, :-1]), sp.csr_matrix(row[None, -1:])]],
                        format="csc")
            return r, J

        sys0 = self.system(float(Zp[-1]))
        return _newton(sys0, Zp, tol=self.tol, maxiter=maxiter, extra=extended)

    def state(self, Z: NDArray, iterations: int = 0) -> PatternState:
        u = float(Z[-1])
        sys_ = self.system(u)
        y, a, beta = sys_.unpack(Z[:-1])
        return PatternState(sys_.params, sys_.period, y.copy(), iterations, (a, beta), self.centre)

    def pack(self, state: PatternState) -> NDArray:
        u = self.to_u(_parameter_value(state.params, state.period, self.parameter))
        return np.concatenate([state.y, list(state.multipliers), [u]])


def continue_branch(
    start: PatternState,
    parameter: str = "period",
    *,
    bounds: tuple[float | None, float | None] = (None, None),
    direction: int = +1,
    step: float = 0.05,
    step_min: float = 1e-6,
    step_max: float = 0.5,
    max_steps: int = 400,
    log: bool | None = None,
    amplitude_min: float = 1e-3,
    droplets: int | None = None,
    locate_folds: bool = True,
    tol: float = _DEFAULT_TOL,
    callback: Callable[[PatternState], bool | None] | None = None,
    origin: PatternState | None = None,
) -> Branch:
    """Pseudo-arclength continuation of a steady pattern.

    Parameters
    ----------
    start : PatternState
        A converged pattern (from :func:`steady_state`); its N is kept along the branch, so
        for ``parameter = "period"`` the grid spacing scales with the period.
    parameter : str
        ``"period"``, ``"G=K"`` (both moduli together) or a numeric field of
        :class:`Parameters` (``"chi"``, ``"G"``, ``"K"``, ``"ell"``, ``"phi_mean"``, ``"phi0"``).
    bounds : (float or None, float or None)
        Stop when the parameter reaches one of these values (the last state lies on the bound).
        Positive parameters are always kept above zero; ``ell`` and ``G`` cannot cross zero
        (the set of unknowns changes there).
    direction : {+1, -1}
        Initial direction of the parameter.
    step, step_min, step_max : float
        Initial, minimal and maximal arclength step (``ds^2 = mean(dphi^2) + du^2`` with
        ``u = log(parameter)`` if ``log`` else ``parameter / |start value|``).
    max_steps : int
        Maximal number of continuation steps.
    log : bool, optional
        Continue in the logarithm of the parameter (default: True for ``period`` and the
        moduli, False otherwise).
    amplitude_min : float
        Stop when ``max(phi) - min(phi)`` falls below this: the branch has joined the
        homogeneous state.
    droplets : int or None
        Stop when the number of droplets per period differs from this (None: follow the branch
        through such changes; past a fold a branch often continues as a pattern with more
        droplets per period).
    locate_folds : bool
        Locate each fold by a secant iteration on the parameter component of the tangent.
    tol : float
        Newton tolerance (see :func:`steady_state`).
    callback : callable, optional
        Called with each new state; returning True stops the continuation.
    origin : PatternState, optional
        Stop when the branch returns to this state or to its image shifted by half a period
        (a closed loop; default ``start``).

    Returns
    -------
    Branch
        States, folds and the reason for stopping.
    """
    if direction not in (1, -1):
        raise ParameterError(f"direction = {direction!r}: use +1 or -1")
    if log is None:
        log = parameter in ("period", "G", "K", "G=K")
    cont = _Continuation(start, parameter, bool(log), tol)
    lo, hi = bounds
    if parameter in _POSITIVE:
        floor = 1e-8 if parameter != "period" else 8 * 1e-3
        lo = floor if lo is None else max(lo, floor)
    if parameter == "phi_mean" or parameter == "phi0":
        hi = (1.0 - 1e-6) if hi is None else min(hi, 1.0 - 1e-6)
    u_lo = -math.inf if lo is None else cont.to_u(lo)
    u_hi = math.inf if hi is None else cont.to_u(hi)

    Z = cont.pack(start)
    u_start = float(Z[-1])
    if (direction > 0 and u_start >= u_hi - 1e-12) or (direction < 0 and u_start <= u_lo + 1e-12):
        return Branch(parameter, [start], [], "the start lies on the bound", np.zeros(1),
                      np.array([float(direction)]))
    e_u = np.zeros_like(Z)
    e_u[-1] = float(direction)
    tau = cont.tangent(Z, e_u)
    states = [start]
    arc = [0.0]
    dirs = [float(np.sign(tau[-1]))]
    folds: list[Fold] = []
    ds = float(step)
    reason = f"maximum number of steps ({max_steps}) reached"
    s_total = 0.0
    origin = start if origin is None else origin
    a1_prev = _first_mode(start)
    u_origin = cont.to_u(_parameter_value(origin.params, origin.period, parameter))
    origin_images = [
        _resample_periodic(origin.phi, cont.n_points,
                           shift + start.centre / cont.n_points - origin.centre / origin.n_points)
        for shift in (0.0, 0.5)
    ]
    far = False

    def _distance(state: PatternState, u: float) -> float:
        """Weighted distance (as ds) to the origin or its half-period image."""
        return min(math.sqrt(float(np.mean((state.phi - img) ** 2)) + (u - u_origin) ** 2)
                   for img in origin_images)

    for _ in range(max_steps):
        final = False
        while True:
            ds_eff = ds
            u_next = Z[-1] + ds_eff * tau[-1]
            bound = None
            if u_next > u_hi and tau[-1] > 0:
                bound = u_hi
            elif u_next < u_lo and tau[-1] < 0:
                bound = u_lo
            if bound is not None:
                ds_eff = (bound - Z[-1]) / tau[-1]
                Zp = Z + ds_eff * tau
                row = np.zeros_like(Z)
                row[-1] = 1.0
                Zn, iters, ok = cont.correct(Zp, row, bound)
            else:
                Zp = Z + ds_eff * tau
                row = cont.weights * tau
                Zn, iters, ok = cont.correct(Zp, row, float(np.dot(row, Zp)))
            if ok:
                dist = math.sqrt(float(np.dot(cont.weights * (Zn - Zp), Zn - Zp)))
                new_state = cont.state(Zn, iters)
                if dist <= max(2.0 * abs(ds_eff), 1e-10):
                    final = bound is not None
                    break
            ds *= 0.5
            if ds < step_min:
                reason = "step size fell below step_min (no convergence)"
                break
        else:  # pragma: no cover - loop always breaks
            pass
        if ds < step_min:
            break
        tau_new = cont.tangent(Zn, tau)
        step_len = math.sqrt(float(np.dot(cont.weights * (Zn - Z), Zn - Z)))
        if locate_folds and np.sign(tau_new[-1]) != np.sign(tau[-1]) and tau[-1] != 0.0:
            fold = _locate_fold(cont, Z, tau, ds_eff, tau_new)
            if fold is not None:
                Zf, fold_state = fold
                s_f = s_total + math.sqrt(float(np.dot(cont.weights * (Zf - Z), Zf - Z)))
                states.append(fold_state)
                arc.append(s_f)
                dirs.append(0.0)
                a_before, a_after = _first_mode(states[-2]), _first_mode(new_state)
                through = np.sign(a_before) != np.sign(a_after) and _passes_homogeneous(
                    states[-2], new_state)
                if fold_state.amplitude < amplitude_min or through:
                    # the turning point of a pitchfork: the branch meets the uniform state
                    reason = (f"reached the bifurcation from the homogeneous state at "
                              f"{parameter} = {cont.to_p(float(Zf[-1])):.6g}")
                    break
                folds.append(Fold(parameter, cont.to_p(float(Zf[-1])), fold_state, len(states) - 1))
        elif np.sign(tau_new[-1]) != np.sign(tau[-1]):
            folds.append(Fold(parameter, cont.to_p(float(Zn[-1])), new_state, len(states)))
        s_total += step_len
        Z_old = Z
        Z, tau = Zn, tau_new
        states.append(new_state)
        arc.append(s_total)
        dirs.append(float(np.sign(tau[-1])))
        if callback is not None and callback(new_state):
            reason = "stopped by callback"
            break
        if final:
            reason = f"reached the bound {parameter} = {cont.to_p(float(Z[-1])):.6g}"
            break
        if (droplets is not None and new_state.interfaces != 2 * droplets
                and new_state.amplitude >= amplitude_min):
            reason = (f"the number of droplets per period changed to {new_state.interfaces // 2} "
                      f"at {parameter} = {cont.to_p(float(Z[-1])):.6g}")
            break
        if new_state.amplitude < amplitude_min:
            reason = (f"joined the homogeneous state near {parameter} = "
                      f"{cont.to_p(float(Z[-1])):.6g} (amplitude {new_state.amplitude:.2g})")
            break
        if _odd_fraction(new_state) < 1e-6:
            reason = (f"reached the pattern of half the period (a branch point of period "
                      f"doubling) at {parameter} = {cont.to_p(float(Z[-1])):.6g}")
            break
        a1 = _first_mode(new_state)
        prev_state = states[-2] if not (folds and folds[-1].index == len(states) - 2) else states[-3]
        if np.sign(a1) != np.sign(a1_prev) and _passes_homogeneous(prev_state, new_state):
            w = a1_prev / (a1_prev - a1)
            u_cross = (1.0 - w) * float(Z_old[-1]) + w * float(Z[-1])
            reason = (f"crossed the homogeneous state (bifurcation from the uniform state) near "
                      f"{parameter} = {cont.to_p(u_cross):.6g}")
            break
        a1_prev = a1
        d_origin = _distance(new_state, float(Z[-1]))
        if d_origin > 4.0 * step_len:
            far = True
        elif far and d_origin < step_len:
            reason = (f"closed loop: returned to the start pattern at {parameter} = "
                      f"{cont.to_p(float(Z[-1])):.6g}")
            break
        if iters <= 3:
            ds = min(ds * 1.5, step_max)
        elif iters >= 7:
            ds = max(ds * 0.6, step_min)
    return Branch(parameter, states, folds, reason, np.array(arc), np.array(dirs))


def _first_mode(state: PatternState) -> float:
    """Signed amplitude of the first Fourier mode about the pattern centre."""
    n = state.n_points
    c = np.cos(2.0 * np.pi * (np.arange(n) - state.centre) / n)
    return float(2.0 * np.dot(state.phi - state.phi.mean(), c) / n)


def _odd_fraction(state: PatternState) -> float:
    """Share of the odd Fourier modes in phi - mean (0 for a pattern of half the period)."""
    c = np.abs(np.fft.rfft(state.phi - state.phi.mean()))
    total = float(np.sqrt(np.sum(c[1:] ** 2)))
    if total == 0.0:
        return 1.0
    return float(np.sqrt(np.sum(c[1::2] ** 2))) / total


def _passes_homogeneous(a: PatternState, b: PatternState) -> bool:
    """True if the straight segment between two states passes (nearly) through uniformity."""
    da = np.sqrt(np.mean((a.phi - a.phi.mean()) ** 2))
    db = np.sqrt(np.mean((b.phi - b.phi.mean()) ** 2))
    if a.n_points != b.n_points:
        return False
    dab = np.sqrt(np.mean((a.phi - b.phi) ** 2))
    return bool(da + db <= 1.2 * dab)


def _locate_fold(
    cont: _Continuation, Z: NDArray, tau: NDArray, ds: float, tau_end: NDArray
) -> tuple[NDArray, PatternState] | None:
    """Secant (Illinois) iteration on the parameter component of the tangent along the arc."""
    a, b = 0.0, ds
    ga, gb = float(tau[-1]), float(tau_end[-1])
    best = None
    side = 0
    for _ in range(14):
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (min(a, b) < c < max(a, b)):
            c = 0.5 * (a + b)
        Zp = Z + c * tau
        row = cont.weights * tau
        Zc, iters, ok = cont.correct(Zp, row, float(np.dot(row, Zp)))
        if not ok:
            return best
        tc = cont.tangent(Zc, tau)
        gc = float(tc[-1])
        best = (Zc, cont.state(Zc, iters))
        if abs(gc) < 1e-7 or abs(b - a) < 1e-10 * max(ds, 1e-12):
            return best
        if np.sign(gc) == np.sign(gb):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return best
