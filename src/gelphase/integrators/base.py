"""The contract every time integrator of gelphase fulfils.

An integrator advances the semi-explicit index-1 DAE ``M y' = f(y)`` of a
:class:`~gelphase.discretisation.Discretisation` (residual ``f``, analytic cyclic
block-banded Jacobian ``df/dy``, diagonal mass matrix ``M``) from a consistent initial state.
It is asked for the state at increasing output times with :meth:`Integrator.advance`; how it
gets there (step sizes, interpolation) is its own business. Every integrator counts its work
in :class:`IntegratorStats` and reports failure as :class:`IntegrationError` with the time
reached, the step size and the reason.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..discretisation import Discretisation

__all__ = ["Integrator", "IntegratorStats", "IntegrationError", "StateCheck"]

#: callback ``check(y) -> None | str``: a message when the state is unphysical
StateCheck = Callable[[NDArray[np.float64]], "str | None"]


class IntegrationError(RuntimeError):
    """The integrator cannot continue.

    Attributes
    ----------
    t : float
        Time reached (last accepted step).
    h : float
        Step size at failure.
    reason : str
        Why it failed (step size underflow, Newton failure, state out of range, ...).
    """

    def __init__(self, t: float, h: float, reason: str):
        self.t = float(t)
        self.h = float(h)
        self.reason = reason
        super().__init__(f"integration failed at t = {self.t:.6g} with step size h = {self.h:.3g}: {reason}")


@dataclass
class IntegratorStats:
    """Work counters of one integration (the SUNDIALS set)."""

    steps: int = 0
    failed_steps: int = 0
    error_test_failures: int = 0
    newton_failures: int = 0
    newton_iterations: int = 0
    jacobians: int = 0
    factorizations: int = 0
    rhs_calls: int = 0
    wall_time: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


class Integrator(ABC):
    """Abstract time integrator for ``M y' = f(y)``.

    Parameters
    ----------
    disc : Discretisation
        Provides ``rhs(y)``, ``jacobian(y)`` (blocks), ``mass_diagonal`` and ``differential``.
    t0 : float
        Initial time.
    y0 : ndarray
        Consistent initial state (algebraic fields solved for phi).
    rtol, atol : float
        Relative and absolute tolerances of the local error test. The test runs over the
        differential unknowns (phi) only; the algebraic fields follow from phi exactly.
    max_step : float
        Largest step size allowed.
    first_step : float, optional
        Initial step size (default: chosen by the integrator).
    check : callable, optional
        ``check(y)`` returns ``None`` for an admissible state or a message; steps that
        produce an inadmissible state are rejected and retried with a smaller step.
    """

    name: ClassVar[str] = "abstract"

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
    ) -> None:
        self.disc = disc
        self.t = float(t0)
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.max_step = float(max_step)
        self.first_step = first_step
        self.check = check
        self.stats = IntegratorStats()
        self.y = np.array(y0, dtype=float)

    @property
    @abstractmethod
    def step_size(self) -> float:
        """Current (last accepted or next proposed) step size."""

    @abstractmethod
    def advance(self, t_out: float) -> NDArray[np.float64]:
        """Integrate up to ``t_out`` (>= current output time) and return the state there."""

    # checkpointing --------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue the integration exactly (arrays and scalars)."""
        raise NotImplementedError(f"integrator {self.name!r} cannot be checkpointed exactly")

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state produced by :meth:`get_state`."""
        raise NotImplementedError(f"integrator {self.name!r} cannot be checkpointed exactly")

    @property
    def exact_restart(self) -> bool:
        """True when get_state/set_state give bit-identical continuation."""
        return False
