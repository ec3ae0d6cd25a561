"""The contract every time integrator of gelphase fulfils, and the registry of integrators.

An integrator advances the semi-explicit index-1 DAE ``M y' = f(y)`` of a
:class:`~gelphase.discretisation.Discretisation` (residual ``f``, analytic cyclic
block-banded Jacobian ``df/dy``, diagonal mass matrix ``M``) from a consistent initial state.
It is asked for the state at increasing output times with :meth:`Integrator.advance`; how it
gets there (step sizes, interpolation) is its own business. Every integrator counts its work
in :class:`IntegratorStats` and reports failure as :class:`IntegrationError` with the time
reached, the step size and the reason.

Registry
--------
Every concrete subclass that sets its own class attribute ``name`` registers itself under
that name when its class body is executed (:meth:`Integrator.__init_subclass__`, in the style
of py-pde's solvers); :func:`registered_integrators` lists the names and
:func:`get_integrator` returns the class. Adding an integrator is one module defining the
subclass plus its import in :mod:`gelphase.integrators` (the import executes the class body).
A subclass that does not set ``name`` itself (a variant of a registered integrator) is not
registered; a second class claiming a registered name is an error.

Checkpoints
-----------
:meth:`Integrator.checkpoint_state` returns a flat ``{key: array or scalar}`` dictionary that
can be stored in an ``.npz`` file without pickling, and the class method
:meth:`Integrator.restore` builds an integrator that continues from it. The default restarts
the integrator at the checkpointed ``(t, y)`` with its work counters carried over (agreement
with an uninterrupted run within the tolerances); an integrator that can do better (gelphase's
BDF: bit-identical continuation) overrides both and sets :attr:`Integrator.exact_restart`.
Nothing outside an integrator reads the contents of its checkpoint state.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..discretisation import Discretisation

__all__ = [
    "Integrator",
    "IntegratorStats",
    "IntegrationError",
    "StateCheck",
    "CheckpointState",
    "get_integrator",
    "registered_integrators",
]

#: callback ``check(y) -> None | str``: a message when the state is unphysical
StateCheck = Callable[[NDArray[np.float64]], "str | None"]

#: what :meth:`Integrator.checkpoint_state` returns: flat keys -> arrays or scalars
CheckpointState = dict[str, Any]

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_I = TypeVar("_I", bound="Integrator")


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

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> IntegratorStats:
        """Counters from :meth:`as_dict` output (0-d arrays accepted, unknown keys ignored)."""
        stats = cls()
        for f in dataclasses.fields(cls):
            if f.name in values:
                setattr(stats, f.name, type(getattr(stats, f.name))(values[f.name]))
        return stats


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

    Notes
    -----
    A subclass implements :attr:`step_size` and :meth:`advance`, sets the class attribute
    :attr:`name` (which registers it) and, if it can continue bit-identically from a
    checkpoint, overrides :meth:`checkpoint_state` and :meth:`restore` and sets
    :attr:`exact_restart`.
    """

    #: the name the integrator is selected by (``solver = "..."``); set by every concrete class
    name: ClassVar[str] = ""
    #: True when :meth:`checkpoint_state` and :meth:`restore` continue bit-identically
    exact_restart: ClassVar[bool] = False
    _registry: ClassVar[dict[str, type[Integrator]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Register a concrete subclass under the ``name`` it sets in its class body."""
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if name is None or inspect.isabstract(cls):
            return  # an abstract intermediate class, or a variant of a registered integrator
        if not (isinstance(name, str) and _NAME.match(name)):
            raise TypeError(
                f"{cls.__qualname__}.name = {name!r} is not a valid integrator name: use "
                "lower-case letters, digits and underscores, starting with a letter"
            )
        registry = Integrator._registry
        other = registry.get(name)
        if other is not None and (other.__module__, other.__qualname__) != (cls.__module__, cls.__qualname__):
            raise TypeError(
                f"integrator name {name!r} of {cls.__module__}.{cls.__qualname__} is already "
                f"registered by {other.__module__}.{other.__qualname__}"
            )
        registry[name] = cls  # the same class body executed again (a reload) replaces it

    @classmethod
    def ensure_available(cls) -> None:
        """Raise :class:`ImportError` (saying what to install) if an optional dependency is missing.

        :func:`get_integrator` calls it, so that a run fails before any work. The default has
        nothing to check.
        """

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
    def checkpoint_state(self) -> CheckpointState:
        """Everything :meth:`restore` needs to continue from the current time :attr:`t`.

        A flat dictionary of arrays and scalars, storable with :func:`numpy.savez` without
        pickling. The default holds the restart data: ``t``, ``y`` and the work counters as
        ``stats_<counter>``.
        """
        state: CheckpointState = {"t": float(self.t), "y": np.array(self.y, dtype=float)}
        state.update(self._stats_state())
        return state

    @classmethod
    def restore(cls: type[_I], disc: Discretisation, state: Mapping[str, Any], **options: Any) -> _I:
        """An integrator continuing from ``state``, the output of :meth:`checkpoint_state`.

        Parameters
        ----------
        disc : Discretisation
            The semi-discrete model of the run that wrote the checkpoint.
        state : mapping
            The checkpoint state; values may be Python scalars or the 0-d arrays an ``.npz``
            file gives back.
        **options
            Keyword arguments of the constructor (tolerances, ``check``, integrator options),
            as for the run that wrote the checkpoint.

        Notes
        -----
        The default restarts the integrator at the checkpointed ``(t, y)`` and carries the
        work counters over.
        """
        integ = cls(disc, float(state["t"]), np.asarray(state["y"], dtype=float), **options)
        integ.stats = cls._stats_from_state(state)
        return integ

    def _stats_state(self) -> CheckpointState:
        """The work counters as checkpoint entries ``stats_<counter>``."""
        return {f"stats_{k}": v for k, v in self.stats.as_dict().items()}

    @staticmethod
    def _stats_from_state(state: Mapping[str, Any]) -> IntegratorStats:
        """The work counters stored by :meth:`_stats_state`."""
        return IntegratorStats.from_dict({k[6:]: v for k, v in state.items() if k.startswith("stats_")})


def registered_integrators() -> tuple[str, ...]:
    """Names of the registered integrators, sorted."""
    return tuple(sorted(Integrator._registry))


def get_integrator(name: str) -> type[Integrator]:
    """The integrator class registered under ``name``.

    Raises
    ------
    ParameterError
        If no integrator is registered under ``name``; the message lists the registered names.
    ImportError
        If the integrator needs an optional dependency that is not installed.
    """
    from ..parameters import ParameterError

    cls = Integrator._registry.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ParameterError(
            f"solver = {name!r} is not a known integrator: choose one of {registered_integrators()}"
        )
    cls.ensure_available()
    return cls
