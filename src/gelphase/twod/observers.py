r"""Observers of 2D runs: the state an observer sees, the built-in diagnostics, the progress bar.

A 2D run (:func:`gelphase.twod.simulate`) evaluates, at every output time, the built-in
diagnostics (:data:`BUILTIN_OBSERVERS_2D`), then the user's ``observers=[...]``
(:class:`gelphase.observers.Observer`, the same class as in 1D, whose function now receives an
:class:`ObservedState2D`), then its progress bar (:class:`ProgressBar2D`, which stores nothing).
Interval, array values, checks and output layout are those of :mod:`gelphase.observers`.

Built-in diagnostics (``dA = h1 h2`` the reference area of a grid cell):

``free_energy``
    :math:`\Psi_h` of the discrete state (:meth:`~gelphase.twod.discretisation.Discretisation2D.free_energy`);
``solvent_volume``
    :math:`\sum(J - \phi_0)\,\Delta A`, constant to round-off (the discrete null Lagrangian);
``network_mass``
    :math:`\sum\phi J\,\Delta A = \phi_0L_1L_2`, exact;
``mechanical_residual``
    the largest absolute entry of the projected mechanical-equilibrium residual
    ``disc.residual(w, P J, 0)[1:]`` (what the solver drives to zero), round-off at every output;
``grid_scale_fraction``
    the share of the swelling's variation in the outer third of the grid's wavenumbers
    (:func:`~gelphase.twod.grid.grid_scale_fraction`): small (below ~1e-2) where
    the reference grid resolves the pattern, of order 0.1-1 for grid-scale structure, e.g. the
    initial noise or swollen (solvent-rich) regions one or two reference grid points wide
    (``docs/twod.md``, "Resolution");
``step_size``, ``steps``
    the integrator's step size when the output time was reached, and its accepted steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ..observers import Observer, ObserverSet, ProgressBar, validate_observers
from ..parameters import ParameterError
from .grid import grid_scale_fraction

if TYPE_CHECKING:  # pragma: no cover
    from ..integrators.base import IntegratorStats
    from ..io import RecordedVariable
    from .discretisation import Discretisation2D, Fields

__all__ = [
    "ObservedState2D", "ProgressBar2D", "ObserverSet2D", "BUILTIN_OBSERVERS_2D",
    "BUILTIN_NAMES_2D", "RESERVED_NAMES_2D", "FIELD_NAMES_2D", "validate_observers_2d",
]

#: fields stored at every output time (each of shape ``(N1, N2)``)
FIELD_NAMES_2D: tuple[str, ...] = ("phi", "x", "y", "p")


class ObservedState2D:
    """The state of a 2D run at one output time, as an observer sees it.

    Attributes
    ----------
    t : float
        The output time.
    index : int
        Its index in the run's output times.
    z : ndarray, shape ``(N1, N2, 4)``
        The consistent state ``(P J, u1, u2, p)`` (read-only).
    disc : Discretisation2D
        The semi-discrete model (``disc.grid``, ``disc.values``, ``disc.Fbar``, ...).
    step_size : float
        The integrator's step size when the output time was reached.
    stats : IntegratorStats
        A copy of the integrator's work counters up to this output time.

    Notes
    -----
    :attr:`u1`, :attr:`u2`, :attr:`p` are views of ``z``; :attr:`fields` (the kinematics of the
    displacement), :attr:`phi`, :attr:`J`, :attr:`x`, :attr:`y` are computed on first use and
    shared by all observers at this output time. Arrays are read-only.
    """

    def __init__(self, t: float, index: int, z: NDArray, disc: Discretisation2D, *,
                 step_size: float, stats: IntegratorStats) -> None:
        z = np.array(z, dtype=float)
        z.flags.writeable = False
        self.t, self.index, self.z, self.disc = float(t), int(index), z, disc
        self.step_size = float(step_size)
        self.stats = stats
        self._fields: Fields | None = None

    @property
    def u1(self) -> NDArray:
        return self.z[..., 1]

    @property
    def u2(self) -> NDArray:
        return self.z[..., 2]

    @property
    def p(self) -> NDArray:
        """Pore pressure on the reference grid."""
        return self.z[..., 3]

    @property
    def w(self) -> NDArray:
        """``(u1, u2, p)``, shape ``(3, N1, N2)``."""
        return np.moveaxis(self.z[..., 1:], -1, 0)

    @property
    def fields(self) -> Fields:
        """Kinematic fields of the displacement (``F``, ``J``, ``phi``, smoothed ``F``, ...)."""
        if self._fields is None:
            self._fields = self.disc.fields(np.asarray(self.u1), np.asarray(self.u2))
            for name in ("J", "phi"):
                getattr(self._fields, name).flags.writeable = False
        return self._fields

    @property
    def phi(self) -> NDArray:
        """Network volume fraction ``phi0 / J(u)`` on the reference grid."""
        return self.fields.phi

    @property
    def J(self) -> NDArray:
        """Swelling ``det(Fbar + Du)`` on the reference grid."""
        return self.fields.J

    @property
    def x(self) -> NDArray:
        """Current first coordinate ``Fbar_11 X + u1`` of every grid point."""
        X1, _ = self.disc.grid.coordinates()
        return self.disc.Fbar[0] * X1 + self.u1

    @property
    def y(self) -> NDArray:
        """Current second coordinate ``Fbar_22 Y + u2`` of every grid point."""
        _, X2 = self.disc.grid.coordinates()
        return self.disc.Fbar[1] * X2 + self.u2

    def __repr__(self) -> str:
        g = self.disc.grid
        return f"ObservedState2D(t={self.t:g}, index={self.index}, shape=({g.N1}, {g.N2}))"


# =========================================================================== built-ins
def _free_energy(s: ObservedState2D) -> float:
    return s.disc.free_energy(np.asarray(s.u1), np.asarray(s.u2))


def _solvent_volume(s: ObservedState2D) -> float:
    return float(np.sum(s.J - s.disc.phi0) * s.disc.grid.cell_area)


def _network_mass(s: ObservedState2D) -> float:
    return float(np.sum(s.phi * s.J) * s.disc.grid.cell_area)


def _mechanical_residual(s: ObservedState2D) -> float:
    r = s.disc.residual(np.array(s.w), np.asarray(s.z[..., 0]), 0.0)
    return float(np.max(np.abs(r[1:])))


def _grid_scale_fraction(s: ObservedState2D) -> float:
    return grid_scale_fraction(s.J)


def _step_size(s: ObservedState2D) -> float:
    return float(s.step_size)


def _steps(s: ObservedState2D) -> float:
    return float(s.stats.steps)


#: the diagnostics every 2D run records at every output time
BUILTIN_OBSERVERS_2D: tuple[Observer, ...] = (
    Observer("free_energy", _free_energy,
             long_name="free energy Psi_h of the discrete state (per unit depth)"),
    Observer("solvent_volume", _solvent_volume,
             long_name="solvent volume sum(J - phi0) dA (constant)"),
    Observer("network_mass", _network_mass, long_name="network volume sum(phi J) dA (exact)"),
    Observer("mechanical_residual", _mechanical_residual,
             long_name="max |projected mechanical-equilibrium residual|"),
    Observer("grid_scale_fraction", _grid_scale_fraction,
             long_name="share of the swelling's variation in the outer third of the grid's "
                       "wavenumbers (small when the grid resolves the pattern)"),
    Observer("step_size", _step_size,
             long_name="integrator step size when the output time was reached"),
    Observer("steps", _steps, long_name="accepted integrator steps up to this output time"),
)
BUILTIN_NAMES_2D: tuple[str, ...] = tuple(o.name for o in BUILTIN_OBSERVERS_2D)
#: names a user observer of a 2D run cannot take
RESERVED_NAMES_2D: tuple[str, ...] = (
    "time", "X", "Y", *FIELD_NAMES_2D, "progress", *BUILTIN_NAMES_2D,
)


def validate_observers_2d(observers: Sequence[Observer] | None) -> tuple[Observer, ...]:
    """:func:`gelphase.observers.validate_observers` with the reserved names of 2D runs."""
    out = validate_observers(observers)
    for obs in out:
        if obs.name in RESERVED_NAMES_2D:
            raise ParameterError(
                f"observer name = {obs.name!r} is reserved in 2D runs: choose a name other than "
                f"{', '.join(RESERVED_NAMES_2D)}, not starting with 'time_' and not ending in "
                "'_dim_<n>'"
            )
    return out


class ProgressBar2D(ProgressBar):
    """The progress bar of a 2D run (percentage of log time, time, step size, phi range)."""

    store: ClassVar[bool] = False

    def _show(self, state: Any) -> None:
        bar = self._bar
        if bar is None:
            return
        phi = state.phi
        bar.set_description_str(
            f"simulate 2D t={state.t:.3g} h={state.step_size:.2g} "
            f"phi=[{phi.min():.3f}, {phi.max():.3f}]",
            refresh=False,
        )
        bar.update(round(100 * math.log10(state.t + 1.0) / self._log_span, 1) - bar.n)


class ObserverSet2D(ObserverSet):
    """The observers of one 2D run: built-ins, user observers, progress bar."""

    def __init__(self, user: Sequence[Observer] = (), progress: bool | None = False) -> None:
        super().__init__(validate_observers_2d(user), progress)
        self.observers = (*BUILTIN_OBSERVERS_2D, *self.user, ProgressBar2D(progress))

    def variables(self) -> list[RecordedVariable]:
        from ..io import RecordedVariable

        out = [RecordedVariable(o.name, o.long_name) for o in BUILTIN_OBSERVERS_2D]
        out += [
            RecordedVariable(o.name, o.long_name, o.interval, {"observer_interval": o.interval})
            for o in self.user if o.store
        ]
        return out
