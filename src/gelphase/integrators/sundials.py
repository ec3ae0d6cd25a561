"""SUNDIALS IDA backend (through scikit-sundae).

:class:`IDAIntegrator` solves the residual form of the semi-explicit index-1 DAE,

.. math::

    F(t, y, y') = M y' - f(y) = 0, \\qquad
    \\frac{\\partial F}{\\partial y} + c_j \\frac{\\partial F}{\\partial y'} = c_j M - \\frac{\\partial f}{\\partial y},

with the variable-order variable-step BDF method of SUNDIALS IDA, the analytic Jacobian of
:meth:`~gelphase.discretisation.Discretisation.jacobian` and the sparse direct solver
SuperLU_MT on its structural sparsity pattern.

Linear solver
-------------
The iteration matrix ``c_j M - df/dy`` is cyclic block-banded (block half-bandwidth 2, with
periodic corner blocks). scikit-sundae offers dense, band (SUNDIALS or LAPACK), sparse
(SuperLU_MT) and matrix-free Krylov solvers. Only the sparse solver can take the analytic
Jacobian at large N: the band and dense solvers hand a user Jacobian a dense ``(n, n)``
template (115 GB at N = 40,000 with three fields), and a band covering the periodic corners in
the natural ordering is the whole matrix. The sparse pattern is the structural pattern of the
analytic Jacobian (23 entries per grid point for three fields instead of the 45 of full
blocks); SuperLU_MT orders it with COLAMD and factorises it with partial pivoting.
``docs/numerics.md`` lists the timings measured for the alternatives.

Start, output, error test and admissibility
-------------------------------------------
``y'(t0)`` is ``f_phi(y0)`` on phi and 0 on the algebraic fields; ``IDACalcIC``
(``IDA_YA_YDP_INIT``) then polishes this consistent start with one Newton iteration (which
also factorises the matrix once: a SuperLU_MT solver that was never factorised crashes when it
is freed). IDA steps past an output time and interpolates there, the algebraic fields of the
output being solved for the interpolated phi (or, with ``stop_at_outputs``, a step ends on
each output time). The phi unknowns are the differential components (``IDASetId``); when the
IDA memory can be reached (see below) the algebraic fields are excluded from the local error
test (``IDASetSuppressAlg``), as in gelphase's own BDF integrator, and ``phi > 0`` is an IDA
inequality constraint (``IDASetConstraints``). Both still enter the Newton convergence test
with the same ``rtol``/``atol``. scikit-sundae 1.2 ignores the return value of the residual
function, so a "recoverable error" return cannot reach IDA: a residual evaluated at a phi
outside (0, 1) is filled with NaN instead, the Newton iteration cannot converge, and IDA
retries the step with a smaller step size. Every accepted step is checked (phi in (0, 1),
then ``check(y)``); a rejected one restarts IDA from the last accepted state with a quarter of
the step size. An exception raised inside the residual or the Jacobian is kept, the
callback returns NaN, and the exception is raised again once IDA has returned.

Counters
--------
scikit-sundae exposes only the residual and Jacobian counts of IDA. Where the IDA memory of
scikit-sundae's solver can be reached (scikit-sundae 1.2 on CPython/Linux, see
``gelphase.integrators._sundae_internals``, which holds every access to scikit-sundae and
SUNDIALS beyond scikit-sundae's Python API), the remaining counters (steps, error test and
nonlinear failures, Newton iterations, linear setups), the step size, ``IDASetSuppressAlg``,
``IDASetConstraints`` and IDA's error messages come from IDA itself. Elsewhere the integrator
counts steps, residual and Jacobian calls itself (Newton iterations = residual calls,
factorisations = Jacobians, failed steps = step attempts - accepted steps), leaves the
error-test and Newton failure counters at zero, keeps the algebraic fields in the error test
and sets the ``phi > 0`` constraint only for ``ell = 0`` (scikit-sundae 1.2 leaves the
constraint entries it is not given uninitialised, so a constraint on phi alone cannot be
passed through it when there are algebraic fields).

scikit-sundae is an optional dependency: this module imports without it (so the integrator is
always registered), and :meth:`IDAIntegrator.ensure_available` or constructing the integrator
raises an :class:`ImportError` that says what to install.

Checkpoints
-----------
IDA's internal history cannot be saved, so the integrator uses the default of the contract
(:meth:`~gelphase.integrators.base.Integrator.checkpoint_state`): a resumed run restarts IDA at
the checkpointed ``(t, y)`` at order 1, with the work counters carried over.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping
from types import ModuleType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..discretisation import BLOCK_HALF_BANDWIDTH, Discretisation
from .base import IntegrationError, Integrator, IntegratorStats, StateCheck

if TYPE_CHECKING:  # pragma: no cover
    from ._sundae_internals import IDAMemory, SksundaeIDA

__all__ = ["IDAIntegrator", "jacobian_pattern"]

#: IDA return flags for a successful one-step call (success, tstop reached)
_IDA_SUCCESS, _IDA_TSTOP_RETURN = 0, 1
#: accepted steps shorter than this times |t| end the integration (step size underflow)
_UNDERFLOW = 16.0 * np.finfo(float).eps


def _sundae() -> ModuleType:
    """``gelphase.integrators._sundae_internals`` (imports scikit-sundae on first use)."""
    from . import _sundae_internals

    return _sundae_internals


# --------------------------------------------------------------------------- sparsity
def jacobian_pattern(disc: Discretisation, samples: int = 2, seed: int = 0) -> sp.csc_matrix:
    """Structural sparsity pattern of ``c M - df/dy`` (0/1 entries, CSC, sorted indices).

    The pattern is the union of the non-zeros of the analytic Jacobian at ``samples`` random
    admissible states (phi uniform in (0.2, 0.8), auxiliary fields uniform in (0.5, 2)) and
    the diagonal. An entry that vanishes identically for the given parameters (for example
    the stress couplings when ``G = K = 0``) is left out; an entry that is non-zero for some
    state is non-zero at a random state with probability one.

    Parameters
    ----------
    disc : Discretisation
        The semi-discrete model.
    samples : int
        Number of random states.
    seed : int
        Seed of the random states (the pattern is reproducible).

    Returns
    -------
    scipy.sparse.csc_matrix
        Pattern of shape ``(disc.size, disc.size)``.
    """
    rng = np.random.default_rng(seed)
    n_pts, b = disc.n_points, disc.n_fields
    pattern = sp.identity(disc.size, format="csr")
    for _ in range(samples):
        phi = rng.uniform(0.2, 0.8, n_pts)
        aux = [rng.uniform(0.5, 2.0, n_pts) for _ in range(b - 1)]
        jac = disc.jacobian_sparse(disc.pack(phi, *aux))
        jac.eliminate_zeros()
        jac.data[:] = 1.0
        pattern = pattern + jac
    pattern = pattern.tocsc()
    pattern.data[:] = 1.0
    pattern.sort_indices()
    # SUNDIALS is built with 32-bit indices here (scikit-sundae copies them without casting)
    pattern.indices = pattern.indices.astype(np.int32, copy=False)
    pattern.indptr = pattern.indptr.astype(np.int32, copy=False)
    return pattern


class _CSCGather:
    """Map the block storage of ``df/dy`` onto the CSC entries of a sparsity pattern."""

    def __init__(self, disc: Discretisation, pattern: sp.csc_matrix):
        n_pts, b = disc.n_points, disc.n_fields
        width = 2 * BLOCK_HALF_BANDWIDTH + 1
        rows = pattern.indices.astype(np.intp)
        cols = np.repeat(np.arange(pattern.shape[1], dtype=np.intp), np.diff(pattern.indptr))
        point, r = np.divmod(rows, b)
        col_point, q = np.divmod(cols, b)
        offset = (col_point - point + BLOCK_HALF_BANDWIDTH) % n_pts
        if offset.max(initial=0) >= width:  # pragma: no cover - guaranteed by the kernel
            raise RuntimeError("the Jacobian pattern is wider than the block band")
        #: index into blocks.ravel() of every CSC entry
        self.source = (((point * width + offset) * b + r) * b + q).astype(np.intp)
        diagonal = rows == cols
        #: CSC positions of the diagonal of the phi rows (where c M enters)
        self.mass_diagonal = np.flatnonzero(diagonal & (r == 0))
        #: CSC positions of the whole diagonal
        self.diagonal = np.flatnonzero(diagonal)
        self.blocks = np.empty((n_pts, width, b, b))
        self._flat = self.blocks.reshape(-1)

    def fill(self, disc: Discretisation, y: NDArray, cj: float, out: NDArray) -> None:
        """Write ``cj M - df/dy`` at ``y`` into ``out`` (CSC data order)."""
        disc.jacobian(y, out=self.blocks)
        np.take(self._flat, self.source, out=out)
        np.negative(out, out=out)
        out[self.mass_diagonal] += cj


# --------------------------------------------------------------------------- integrator
class IDAIntegrator(Integrator):
    """SUNDIALS IDA (variable-order BDF, Newton with sparse direct solves) for ``M y' = f(y)``.

    Parameters
    ----------
    disc : Discretisation
        The semi-discrete model.
    t0 : float
        Initial time.
    y0 : ndarray
        Consistent initial state (:meth:`Discretisation.consistent_state`); ``y'(t0)`` is
        taken as ``f_phi(y0)`` on the phi rows and 0 on the algebraic rows.
    rtol, atol : float
        Relative and absolute tolerances (scalar ``atol`` for all unknowns). The local error
        test runs over phi only where ``IDASetSuppressAlg`` is reachable (see the module
        notes) and over all unknowns otherwise.
    max_step : float
        Largest step size (``inf``: unbounded).
    first_step : float, optional
        Initial step size (default: IDA's estimate).
    check : callable, optional
        ``check(y) -> None | str``, run on every accepted step. A rejected state makes IDA
        restart from the last accepted state with a quarter of the step size.
    max_steps : int
        Largest number of internal steps in one :meth:`advance` call.
    max_order : int
        Largest BDF order, 1 to 5.
    nthreads : int
        Threads of SuperLU_MT (1 is fastest for these banded matrices).
    suppress_alg : bool
        Exclude the algebraic fields from the local error test when possible.
    max_check_failures : int
        Rejections by ``check`` without five accepted steps in between before
        :class:`IntegrationError` is raised.
    stop_at_outputs : bool
        False (default): IDA steps past an output time and interpolates its BDF polynomial
        there, so the step sequence does not depend on the output times. True: every output
        time is an IDA stop time (``IDASetStopTime``) and a step ends on it.

    Raises
    ------
    ValueError
        If ``y0`` has the wrong size or its phi is not in (0, 1).
    ImportError
        If scikit-sundae is not installed.

    Notes
    -----
    The integrator cannot be checkpointed exactly (:attr:`exact_restart` is False): a restored
    integrator (:meth:`restore`) restarts IDA from the saved state at order 1, which agrees with
    an uninterrupted run within the tolerances but not bit for bit.

    Examples
    --------
    >>> import numpy as np
    >>> from gelphase import Parameters
    >>> from gelphase.grid import PeriodicGrid
    >>> from gelphase.discretisation import Discretisation
    >>> disc = Discretisation(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2),
    ...                       PeriodicGrid(L=50, dx=0.5))
    >>> phi = 0.4 + 1e-3 * np.cos(2 * np.pi * disc.grid.x / 50)
    >>> ida = IDAIntegrator(disc, 0.0, disc.consistent_state(phi), rtol=1e-8, atol=1e-10)
    >>> y = ida.advance(10.0)
    >>> ida.t
    10.0
    """

    name: ClassVar[str] = "ida"
    #: accepted steps after which earlier rejections by ``check`` no longer count
    _SETTLE_STEPS: ClassVar[int] = 5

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
        max_steps: int = 100_000,
        max_order: int = 5,
        nthreads: int = 1,
        suppress_alg: bool = True,
        max_check_failures: int = 10,
        stop_at_outputs: bool = False,
    ) -> None:
        _sundae()  # scikit-sundae is needed: fail before any work without it
        super().__init__(
            disc, t0, y0, rtol=rtol, atol=atol, max_step=max_step, first_step=first_step,
            check=check,
        )
        if self.y.shape != (disc.size,):
            raise ValueError(f"y0 has shape {self.y.shape}, expected ({disc.size},)")
        b = disc.n_fields
        phi = self.y[::b]
        if not (np.all(phi > 0.0) and np.all(phi < 1.0)):
            raise ValueError("y0 is inadmissible: phi must lie in (0, 1) everywhere")
        if not (self.max_step > 0.0):
            raise ValueError(f"max_step = {self.max_step} must be > 0")
        if first_step is not None and not (first_step > 0.0):
            raise ValueError(f"first_step = {first_step} must be > 0")
        self.max_steps = int(max_steps)
        self.max_order = int(max_order)
        self.nthreads = int(nthreads)
        self.suppress_alg = bool(suppress_alg)
        self.max_check_failures = int(max_check_failures)
        self.stop_at_outputs = bool(stop_at_outputs)

        self._b = b
        self._pattern = jacobian_pattern(disc)
        self._gather = _CSCGather(disc, self._pattern)
        self._phi_index = np.arange(0, disc.size, b)
        self._algebraic = [int(i) for i in np.flatnonzero(~disc.differential)]
        self.yp = np.zeros(disc.size)
        self.yp[::b] = disc.rhs(self.y)[::b]

        # work counted here (the fallback when the IDA memory is unreachable)
        self._own = {"residuals": 0, "jacobians": 0, "steps": 0}
        self._attempt_time = math.nan
        self._attempts = 0
        self._base = IntegratorStats()  # counters of finished IDA runs (before restarts)
        self._h_last = 0.0
        self._callback_error: BaseException | None = None
        self._solver: SksundaeIDA | None = None  # freed before the error handler of _native
        self._native: IDAMemory | None = None
        #: last step accepted by IDA and check(): (t, y, yp); may lie beyond the output time
        self._accepted: tuple[float, NDArray, NDArray] = (self.t, self.y, self.yp)
        self._start(self.t, self.y, self.yp, first_step)

    # ------------------------------------------------------------- IDA callbacks
    def _residual(self, t: float, y: NDArray, yp: NDArray, res: NDArray) -> None:
        """``res = M yp - f(y)``; NaN when phi leaves (0, 1), which fails the Newton step."""
        self._own["residuals"] += 1
        if t != self._attempt_time:
            self._attempt_time = t
            self._attempts += 1
        if self._callback_error is not None:
            res.fill(np.nan)
            return
        try:
            phi = y[:: self._b]
            if not (phi.min() > 0.0 and phi.max() < 1.0):
                res.fill(np.nan)
                return
            self.disc.rhs(y, out=res)
            np.negative(res, out=res)
            res[:: self._b] += yp[:: self._b]
        except BaseException as exc:  # re-raised once IDA returns (see _raise_callback_error)
            self._callback_error = exc
            res.fill(np.nan)

    def _jacobian(
        self, t: float, y: NDArray, yp: NDArray, res: NDArray, cj: float, jj: NDArray
    ) -> None:
        """``cj M - df/dy`` in the CSC order of the sparsity pattern."""
        self._own["jacobians"] += 1
        try:
            phi = y[:: self._b]
            if self._callback_error is None and phi.min() > 0.0 and phi.max() < 1.0:
                self._gather.fill(self.disc, y, cj, jj)
                return
        except BaseException as exc:
            self._callback_error = exc
        # the residual is NaN there anyway: factorise the identity, not garbage
        jj.fill(0.0)
        jj[self._gather.diagonal] = 1.0

    def _raise_callback_error(self) -> None:
        """Re-raise an exception of the residual or Jacobian after IDA has returned."""
        exc, self._callback_error = self._callback_error, None
        if exc is not None:
            raise exc

    # ------------------------------------------------------------- set-up
    def _options(self, first_step: float | None) -> dict[str, Any]:
        options: dict[str, Any] = {
            "rtol": self.rtol,
            "atol": self.atol,
            "algebraic_idx": self._algebraic or None,
            "linsolver": "sparse",
            "sparsity": self._pattern,
            "jacfn": self._jacobian,
            "nthreads": self.nthreads,
            "first_step": float(first_step or 0.0),
            "max_step": 0.0 if math.isinf(self.max_step) else self.max_step,
            "max_order": self.max_order,
            "max_num_steps": 500,  # per one-step call: never reached
            # IDACalcIC (IDA_YA_YDP_INIT) polishes the consistent start: one Newton iteration.
            # It also factorises the matrix once, which SuperLU_MT needs before it can be
            # freed safely (freeing a never-factorised SuperLU_MT solver crashes)
            "calc_initcond": "yp0",
            "calc_init_dt": float(first_step or 0.01),
        }
        if not self._algebraic:  # every unknown is phi: a complete constraint vector (phi > 0)
            options["constraints_idx"] = [int(i) for i in self._phi_index]
            options["constraints_type"] = [2] * len(self._phi_index)
        return options

    def _start(self, t: float, y: NDArray, yp: NDArray, first_step: float | None) -> None:
        """(Re)create the IDA solver at ``(t, y, yp)``."""
        if self._solver is not None:
            self._absorb_counters()
            # every solver here has been factorised (IDACalcIC), so it can be freed safely;
            # free it before the error handler that its context points to
            self._solver = None
            self._native = None
        self._own = {"residuals": 0, "jacobians": 0, "steps": 0}
        solver = _sundae().new_solver(self._residual, **self._options(first_step))
        self._callback_error = None
        try:
            result = solver.init_step(float(t), y, yp)
        except RuntimeError as exc:
            self._raise_callback_error()
            raise IntegrationError(t, 0.0, f"IDA initialisation failed: {exc}") from None
        self._raise_callback_error()
        if not result.success:  # pragma: no cover - errors are raised by init_step
            raise IntegrationError(t, 0.0, f"IDA initialisation failed: {result.message}")
        self._solver = solver
        self._attempts = 0  # the calls of IDACalcIC are no step attempts
        self._attempt_time = math.nan
        self._native = _sundae().IDAMemory.attach(solver)
        if self._native is not None:
            self._native.capture_errors()
            constraints = np.zeros(self.disc.size)
            constraints[self._phi_index] = 2.0  # phi > 0
            ok = self._native.set_constraints(constraints)
            if ok and self.suppress_alg and self._algebraic:
                ok = self._native.suppress_algebraic()
            if not ok:  # pragma: no cover - the calls only check their arguments
                self._native = None
        if self._native is None and self.suppress_alg and self._algebraic:
            warnings.warn(
                "IDASetSuppressAlg is not reachable with this scikit-sundae: the algebraic "
                "fields take part in IDA's error test",
                RuntimeWarning,
                stacklevel=3,
            )

    def _counters(self) -> dict[str, int]:
        """Counters of the current IDA run."""
        if self._native is not None:
            return self._native.counters()
        steps = self._own["steps"]
        return {
            "steps": steps,
            "residuals": self._own["residuals"],
            "setups": self._own["jacobians"],
            "error_test_failures": 0,
            "newton_iterations": self._own["residuals"],
            "newton_failures": 0,
            "step_solve_failures": max(self._attempts - steps, 0),
            "jacobians": self._own["jacobians"],
            "constraint_failures": 0,
        }

    def _absorb_counters(self) -> None:
        """Add the counters of the current IDA run to the base (before a restart)."""
        self._base = self._merged(self._base)

    def _merged(self, base: IntegratorStats) -> IntegratorStats:
        c = self._counters()
        native = self._native is not None
        etf, nsf = c["error_test_failures"], c["step_solve_failures"]
        return IntegratorStats(
            steps=base.steps + c["steps"],
            failed_steps=base.failed_steps + (etf + nsf if native else nsf),
            error_test_failures=base.error_test_failures + etf,
            newton_failures=base.newton_failures + c["newton_failures"],
            newton_iterations=base.newton_iterations + c["newton_iterations"],
            jacobians=base.jacobians + c["jacobians"],
            factorizations=base.factorizations + c["setups"],
            rhs_calls=base.rhs_calls + c["residuals"],
            wall_time=base.wall_time,
        )

    def _update_stats(self) -> None:
        wall = self.stats.wall_time
        self.stats = self._merged(self._base)
        self.stats.wall_time = wall

    # ------------------------------------------------------------- public API
    @classmethod
    def ensure_available(cls) -> None:
        """Raise :class:`ImportError` (what to install) if scikit-sundae is missing."""
        _sundae()

    @classmethod
    def restore(cls, disc: Discretisation, state: Mapping[str, Any], **options: Any) -> IDAIntegrator:
        """Restart IDA at the checkpointed ``(t, y)``; the work counters continue from the checkpoint."""
        integ = super().restore(disc, state, **options)
        integ._base = IntegratorStats.from_dict(integ.stats.as_dict())  # finished IDA runs
        integ._update_stats()  # plus the counters of the restarted IDA (its IDACalcIC)
        return integ

    @property
    def step_size(self) -> float:
        """Size of the last accepted step (the initial step before the first one)."""
        if self._h_last > 0.0:
            return self._h_last
        return float(self.first_step or 0.0)

    @property
    def native_counters(self) -> bool:
        """True when the counters and options come from the IDA memory itself."""
        return self._native is not None

    def _inadmissible(self, y: NDArray) -> str | None:
        """Why an accepted state is rejected (phi outside (0, 1), then ``check``), or None."""
        phi = y[:: self._b]
        lo, hi = float(phi.min()), float(phi.max())
        if not (lo > 0.0 and hi < 1.0):
            return f"phi left (0, 1): min {lo:.6g}, max {hi:.6g}"
        return self.check(y) if self.check is not None else None

    def _failure(self, t: float, result: Any) -> IntegrationError:
        h = self._h_last
        reason = f"IDA flag {result.status}: {result.message}"
        if self._native is not None:
            h_cur = self._native.current_step()
            if math.isfinite(h_cur) and h_cur != 0.0:
                h = h_cur
            if self._native.messages:
                reason += f" ({self._native.messages[-1]})"
            self._native.messages.clear()
        return IntegrationError(t, h, reason)

    def advance(self, t_out: float) -> NDArray[np.float64]:
        """Integrate to ``t_out`` and return the state there.

        The state is IDA's interpolant of phi at ``t_out`` (``IDA_NORMAL``) with the algebraic
        fields solved for it, or with ``stop_at_outputs`` the solution of a step ending at
        ``t_out`` (``IDASetStopTime``).

        Parameters
        ----------
        t_out : float
            Output time, ``>=`` the current time :attr:`t`.

        Returns
        -------
        ndarray
            The state at ``t_out`` (a copy).

        Raises
        ------
        IntegrationError
            If IDA fails (error test or Newton failures at the minimum step, too many steps,
            constraint failures) or ``check`` keeps rejecting states; carries the time of the
            last accepted step, the step size and IDA's message.
        """
        t_out = float(t_out)
        if t_out < self.t:
            raise ValueError(f"t_out = {t_out:g} is before the current time t = {self.t:g}")
        if t_out == self.t:
            return self.y.copy()
        start = time.perf_counter()
        try:
            self._run(t_out)
        finally:
            self._update_stats()
            self.stats.wall_time += time.perf_counter() - start
        return self.y.copy()

    def _run(self, t_out: float) -> None:
        """Step IDA one step at a time past (or, with ``stop_at_outputs``, to) ``t_out``.

        On failure the integrator keeps the last accepted step as its state.
        """
        rejections = 0  # rejections by check() since the step size last settled
        settled = 0  # accepted steps since the last rejection
        steps = 0
        tstop = t_out if self.stop_at_outputs else None
        try:
            while self._accepted[0] < t_out:
                t_acc, y_acc, yp_acc = self._accepted
                if steps >= self.max_steps:
                    raise IntegrationError(
                        t_acc,
                        self._h_last,
                        f"maximum number of steps ({self.max_steps}) reached before t = {t_out:g}",
                    )
                solver = self._solver
                if solver is None:  # a restart after a rejected step failed
                    raise IntegrationError(t_acc, self._h_last, "IDA could not be restarted")
                result = solver.step(t_out, method="onestep", tstop=tstop)
                self._raise_callback_error()
                if result.status not in (_IDA_SUCCESS, _IDA_TSTOP_RETURN):
                    raise self._failure(t_acc, result)
                steps += 1
                self._own["steps"] += 1
                t_new = float(result.t)
                y_new = np.asarray(result.y, dtype=float).reshape(-1)
                yp_new = np.asarray(result.yp, dtype=float).reshape(-1)
                h = self._native.last_step() if self._native is not None else t_new - t_acc
                if math.isfinite(h) and h > 0.0:
                    self._h_last = h
                message = self._inadmissible(y_new)
                if message is not None:
                    rejections += 1
                    if rejections > self.max_check_failures:
                        reason = f"state check failed: {message}"
                        raise IntegrationError(t_acc, self._h_last, reason)
                    settled = 0
                    self._base.failed_steps += 1
                    self._base.steps -= 1  # the rejected step was accepted by IDA
                    self._h_last *= 0.25
                    self._start(t_acc, y_acc, yp_acc, self._h_last)
                    continue
                settled += 1
                if settled >= self._SETTLE_STEPS:
                    rejections = 0
                self._accepted = (t_new, y_new, yp_new)
                if result.status == _IDA_TSTOP_RETURN:
                    self._accepted = (t_out, y_new, yp_new)  # IDA returned y(tstop) exactly
                    break
                if t_new < t_out and self._h_last <= _UNDERFLOW * abs(t_new):
                    raise IntegrationError(
                        t_new,
                        self._h_last,
                        "step size underflow: the step is below the round-off of t "
                        "(the solution cannot be continued, e.g. a state leaves its domain)",
                    )
        except BaseException:
            self.t, self.y, self.yp = self._accepted
            raise
        t_acc, y_acc, yp_acc = self._accepted
        if t_acc == t_out:
            self.t, self.y, self.yp = t_out, y_acc, yp_acc
            return
        # IDA has stepped past t_out: interpolate its BDF polynomial (no further step)
        solver = self._solver
        assert solver is not None
        result = solver.step(t_out, method="normal")
        self._raise_callback_error()
        if result.status != _IDA_SUCCESS:  # pragma: no cover - t_out lies in the last step
            self.t, self.y, self.yp = self._accepted
            raise self._failure(t_acc, result)
        self.t = t_out
        self.y = np.asarray(result.y, dtype=float).reshape(-1)
        self.yp = np.asarray(result.yp, dtype=float).reshape(-1)
        if self._algebraic:
            # the interpolant of the algebraic fields is not error-controlled: solve them for
            # the interpolated phi so that the output state is consistent
            self.y = self.disc.consistent_state(self.y[:: self._b])
