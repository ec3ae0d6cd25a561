r"""The 2D discretisations, selectable by name (``simulate(..., scheme=...)``, ``[grid] scheme``).

A scheme is an entry of :data:`SCHEMES`: a :class:`Scheme2D` with its name, its own settings and
their defaults, and a function that builds the semi-discrete model on a reference grid. What it
builds must give the 2D integrator (:class:`~gelphase.twod.integrator.KrylovNDF`), the
consistent-state solves, the observers and the run's checkpoints the interface
:class:`SemiDiscrete2D` describes. Registered:

``"spectral"`` (the default)
    the pseudo-spectral model (:class:`~gelphase.twod.discretisation.Discretisation2D`,
    ``docs/model2d.md`` section 10), with its Fourier preconditioner;
``"local"``
    the P1 finite-element model on the triangulated reference grid, preconditioned by sparse LU
    factorisations of its own Newton matrix (:class:`~gelphase.twod.local.problem.LocalProblem2D`,
    section 11). Settings ``swelling_penalty``, ``linear_solver``, ``factor_precision`` and ``preconditioner``.

A new scheme is one module that defines its model plus one :func:`register_scheme` entry at the
end of this module; the scheme tests (``tests/test_twod_schemes.py``) run every registered scheme.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from numpy.typing import NDArray

from ..parameters import ParameterError

__all__ = ["Scheme2D", "SemiDiscrete2D", "SCHEMES", "DEFAULT_SCHEME", "register_scheme", "get_scheme",
           "registered_schemes", "scheme_settings", "check_scheme_settings"]


@runtime_checkable
class SemiDiscrete2D(Protocol):
    """What a 2D scheme's model provides (the state per node is ``(J, u1, u2, p)``; ``w = (u1, u2, p)``).

    ``scheme`` its registry name; ``settings`` its own settings (recorded in the run's
    configuration and attributes); ``factorisations`` the count of matrix factorisations made so
    far (0 for a scheme that makes none); ``equilibrium_shift`` the step coefficient of its
    equilibrium solves (0: exact mechanical equilibrium at the target swelling,
    :func:`~gelphase.twod.integrator.consistent_state`); ``max_order`` the highest NDF order its
    runs use by default (:class:`~gelphase.twod.integrator.KrylovNDF`). ``checkpoint_state``/``restore_state`` carry whatever
    the scheme's preconditioner needs for a bit-identical resume."""

    scheme: str
    factorisations: int
    equilibrium_shift: float
    max_order: int

    @property
    def shape(self) -> tuple[int, int]: ...

    @property
    def settings(self) -> dict[str, Any]: ...

    def fields(self, u1: NDArray, u2: NDArray) -> Any: ...

    def admissible(self, s: Any) -> bool: ...

    def representable(self, J: NDArray) -> NDArray: ...

    def residual(self, w: NDArray, b: NDArray, c: float) -> NDArray: ...

    def precondition(self, x: NDArray, c: float) -> NDArray: ...

    def adapt_preconditioner(self, s: Any) -> None: ...

    def free_energy(self, u1: NDArray, u2: NDArray) -> Any: ...

    def checkpoint_state(self) -> dict[str, Any]: ...

    def restore_state(self, state: Mapping[str, Any]) -> None: ...


@dataclass(frozen=True)
class Scheme2D:
    """A registered 2D discretisation.

    ``build(params, grid, base, *, couple_modulus, **settings)`` returns its model
    (:class:`SemiDiscrete2D`); ``settings`` maps the scheme's own settings to their defaults;
    ``summary`` is one line for error messages and listings; ``recorded_defaults`` maps settings
    added after runs were recorded without them to the value those runs used (a resumed or
    rebuilt run of that time continues as it was made)."""

    name: str
    summary: str
    build: Callable[..., SemiDiscrete2D]
    settings: Mapping[str, Any] = field(default_factory=dict)
    recorded_defaults: Mapping[str, Any] = field(default_factory=dict)


#: the registered schemes by name, in registration order
SCHEMES: dict[str, Scheme2D] = {}
#: the scheme of a run that names none
DEFAULT_SCHEME = "spectral"


def register_scheme(entry: Scheme2D) -> Scheme2D:
    """Add ``entry`` to :data:`SCHEMES` (ValueError if the name or one of its settings is taken)."""
    if entry.name in SCHEMES:
        raise ValueError(f"a 2D scheme named {entry.name!r} is already registered")
    for other in SCHEMES.values():
        shared = set(other.settings) & set(entry.settings)
        if shared:
            raise ValueError(f"the 2D scheme {entry.name!r} reuses the settings {sorted(shared)} of "
                             f"{other.name!r}: settings name their scheme")
    SCHEMES[entry.name] = entry
    return entry


def registered_schemes() -> tuple[str, ...]:
    """The names of the registered 2D schemes."""
    return tuple(SCHEMES)


def get_scheme(name: Any) -> Scheme2D:
    """The registered scheme ``name``, or a ParameterError naming the registered ones."""
    if not isinstance(name, str) or name not in SCHEMES:
        raise ParameterError(
            f"scheme = {name!r} is not a 2D discretisation: choose one of {registered_schemes()}"
        )
    return SCHEMES[name]


def scheme_settings() -> dict[str, str]:
    """Every scheme's own setting, mapped to the scheme it belongs to."""
    return {setting: entry.name for entry in SCHEMES.values() for setting in entry.settings}


def check_scheme_settings(scheme: str, given: Mapping[str, Any], *, prefix: str = "") -> dict[str, Any]:
    """The settings of ``scheme``: its defaults updated by the non-None values of ``given``.

    A value given for a setting of another scheme is a ParameterError that names the setting,
    its value and its scheme (``prefix`` is put before the setting's name, e.g. ``"[grid] "``)."""
    entry = get_scheme(scheme)
    owners = scheme_settings()
    settings = dict(entry.settings)
    for name, value in given.items():
        if value is None:
            continue
        if name not in entry.settings:
            owner = owners.get(name)
            if owner is None:
                raise ParameterError(f"{prefix}{name} = {value!r} is not a setting of any 2D scheme")
            raise ParameterError(
                f"{prefix}{name} = {value!r} is a setting of the {owner} scheme: give "
                f"scheme = {owner!r}, or drop {name}"
            )
        settings[name] = value
    return settings


# registry entries (a new scheme: its module, and one entry here)
from .discretisation import Discretisation2D  # noqa: E402
from .local.problem import DEFAULT_SWELLING_PENALTY, LocalProblem2D  # noqa: E402

register_scheme(Scheme2D(
    "spectral", "pseudo-spectral, Fourier-preconditioned Newton-Krylov (docs/model2d.md section 10)",
    Discretisation2D))
register_scheme(Scheme2D(
    "local", "P1 finite elements, preconditioned by sparse LU factorisations (docs/model2d.md section 11)",
    LocalProblem2D, {"swelling_penalty": DEFAULT_SWELLING_PENALTY, "linear_solver": "superlu",
                     "factor_precision": "single", "preconditioner": "coarse-smoothing"},
    recorded_defaults={"preconditioner": "extended"}))
