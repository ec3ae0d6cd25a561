"""Observers: quantities a run records at its output times (in the spirit of py-pde's trackers).

An :class:`Observer` has a ``name``, a function of the :class:`ObservedState` (the state at one
output time: time, state vector, discretisation, phi, stress, ...) returning a real number or
a small real array of fixed shape, and an ``interval`` in output steps: it is evaluated at the
output times with index ``0, interval, 2 interval, ...`` (every output time by default).
Observers run at output times only, never inside the integrator, so they add no cost per
step.

A run (:class:`~gelphase.Simulation`, :func:`~gelphase.simulate`) evaluates the built-in
diagnostics (:data:`BUILTIN_OBSERVERS`: free energy, mass, droplet statistics, step size,
steps), then the user's ``observers=[...]``, then its progress bar (:class:`ProgressBar`,
which stores nothing), all through the same mechanism (:class:`ObserverSet`). The values go
into the crash-safe per-output records and into the assembled netCDF file:

* an observer with ``interval = 1`` is a variable on the run's ``time`` dimension;
* one with ``interval = n > 1`` has its own dimension and coordinate ``time_<name>`` holding
  the output times at which it was taken;
* an array-valued observer has further dimensions ``<name>_dim_0``, ``<name>_dim_1``, ...

User observer variables carry the attributes ``long_name`` and ``observer_interval``
(``gelphase show`` lists them). A resumed run evaluates observers again from the checkpointed
output time on, so their values are those of an uninterrupted run (bit-identical with the
``bdf`` integrator); an observer function should therefore depend only on the state it is
given.

Observers are an API feature: a TOML run file cannot name a Python function, and a run
started with user observers is resumed with :meth:`Simulation.resume(output, observers=...)
<gelphase.Simulation.resume>` and the same observers (names and intervals are checked).

Examples
--------
>>> import numpy as np
>>> from gelphase import Parameters, simulate
>>> from gelphase.observers import Observer
>>> spread = Observer("phi_spread", lambda s: np.ptp(s.phi), long_name="max phi - min phi")
>>> ds = simulate(Parameters(phi_mean=0.4, chi=3), L=50, t_end=100, observers=[spread],
...               progress=False)
>>> bool(ds.phi_spread[-1] > ds.phi_spread[0])
True
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from . import analysis
from .parameters import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr

    from .discretisation import Discretisation
    from .grid import PeriodicGrid
    from .integrators.base import IntegratorStats
    from .io import RecordedVariable
    from .parameters import Parameters

__all__ = [
    "Observer",
    "ObservedState",
    "ObserverError",
    "ObserverSet",
    "ProgressBar",
    "BUILTIN_OBSERVERS",
    "BUILTIN_NAMES",
    "RESERVED_NAMES",
    "validate_observers",
    "summary_lines",
]

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_ARRAY_DIM = re.compile(r"_dim_[0-9]+$")


# =========================================================================== state
class ObservedState:
    """The state of a run at one output time, as an observer sees it.

    Attributes
    ----------
    t : float
        The output time.
    index : int
        Its index in the run's output times (0 for the first).
    y : ndarray
        The state vector of the discretisation (read-only): field ``f`` at point ``i`` is
        ``y[i * disc.n_fields + f]``; field 0 is phi.
    disc : Discretisation
        The semi-discrete model (``disc.params``, ``disc.grid``, ``disc.free_energy(phi)``, ...).
    threshold : float
        The run's droplet threshold.
    step_size : float
        The integrator's step size when the output time was reached.
    stats : IntegratorStats
        A copy of the integrator's work counters up to this output time.

    Notes
    -----
    :attr:`phi`, :attr:`sigma` and :attr:`droplet_count` are computed on first use and
    shared by all observers evaluated at this output time. The arrays are read-only.
    """

    __slots__ = ("t", "index", "y", "disc", "threshold", "step_size", "stats",
                 "_phi", "_sigma", "_droplet_count")

    def __init__(self, t: float, index: int, y: NDArray[np.float64], disc: Discretisation, *,
                 threshold: float, step_size: float, stats: IntegratorStats) -> None:
        self.t = float(t)
        self.index = int(index)
        view = np.asarray(y).view()
        view.flags.writeable = False
        self.y = view
        self.disc = disc
        self.threshold = float(threshold)
        self.step_size = float(step_size)
        self.stats = dataclasses.replace(stats)
        self._phi: NDArray[np.float64] | None = None
        self._sigma: NDArray[np.float64] | None = None
        self._droplet_count: int | None = None

    @property
    def params(self) -> Parameters:
        """The model parameters."""
        return self.disc.params

    @property
    def grid(self) -> PeriodicGrid:
        """The grid (``grid.x``, ``grid.dx``, ``grid.L``, ``grid.N``)."""
        return self.disc.grid

    @property
    def phi(self) -> NDArray[np.float64]:
        """The network volume fraction on the grid (read-only)."""
        if self._phi is None:
            phi = self.y[:: self.disc.n_fields].copy()
            phi.flags.writeable = False
            self._phi = phi
        return self._phi

    @property
    def sigma(self) -> NDArray[np.float64]:
        """The elastic Cauchy stress on the grid (``disc.stress(y)``, read-only)."""
        if self._sigma is None:
            sigma = np.asarray(self.disc.stress(np.asarray(self.y)))
            sigma.flags.writeable = False
            self._sigma = sigma
        return self._sigma

    def stress(self) -> NDArray[np.float64]:
        """The elastic Cauchy stress on the grid (same as :attr:`sigma`)."""
        return self.sigma

    @property
    def droplet_count(self) -> int:
        """Number of droplets (periodic runs with phi below :attr:`threshold`)."""
        if self._droplet_count is None:
            self._droplet_count = int(analysis.droplet_count(self.phi, self.threshold))
        return self._droplet_count

    def __repr__(self) -> str:
        return f"ObservedState(t={self.t:g}, index={self.index}, N={self.disc.grid.N})"


# =========================================================================== observers
class ObserverError(Exception):
    """An observer raised or returned an unusable value.

    Attributes
    ----------
    observer : str
        The observer's name.
    t : float
        The output time at which it was evaluated.
    reason : str
        What went wrong, as a verb phrase ("raised ValueError: ...", "returned ...").
    """

    def __init__(self, observer: str, t: float, reason: str) -> None:
        self.observer, self.t, self.reason = observer, float(t), reason
        super().__init__(f"observer {observer!r} at t = {self.t:.6g} {reason}")


class Observer:
    """A named quantity recorded at the output times of a run.

    Parameters
    ----------
    name : str
        Variable name in the output (letters, digits, underscores; starting with a letter).
    function : callable
        ``function(state) -> value`` with ``state`` an :class:`ObservedState`; the value is a
        real number or a real array whose shape is the same at every output time.
    interval : int
        Evaluate at every ``interval``-th output time (output steps): at output indices
        ``0, interval, 2 interval, ...``. Default 1: every output time.
    long_name : str
        Description stored with the variable (default: the first line of the function's
        docstring, or the name).

    Raises
    ------
    ParameterError
        If the name is not a valid variable name, the function is not callable or the
        interval is not an integer >= 1.
    """

    #: False for observers that only act (e.g. the progress bar) and store no value
    store: ClassVar[bool] = True

    def __init__(self, name: str, function: Callable[[ObservedState], Any], *, interval: int = 1,
                 long_name: str = "") -> None:
        if not (isinstance(name, str) and _NAME.match(name)):
            raise ParameterError(
                f"observer name = {name!r} is not a valid name: use letters, digits and "
                "underscores, starting with a letter"
            )
        if not callable(function):
            raise ParameterError(
                f"observer {name!r}: function = {function!r} is not callable: give a function "
                "of the observed state, function(state) -> number or array"
            )
        if isinstance(interval, (bool, np.bool_)) or not isinstance(interval, (int, np.integer)) or interval < 1:
            raise ParameterError(
                f"observer {name!r}: interval = {interval!r} is out of range: interval must be "
                "an integer >= 1 (output steps)"
            )
        if not isinstance(long_name, str):
            raise ParameterError(f"observer {name!r}: long_name = {long_name!r} is not a string")
        self.name = name
        self.function = function
        self.interval = int(interval)
        if not long_name:
            doc = (function.__doc__ or "").strip() if inspect.isroutine(function) else ""
            long_name = doc.splitlines()[0].strip() if doc else name
        self.long_name = long_name

    # hooks ------------------------------------------------------------------
    def start(self, times: NDArray[np.float64], first: int) -> None:
        """Called once before the run evaluates it: the output times and the first index.

        ``first`` is 0 for a new run and the index where a resumed run continues.
        """

    def observe(self, state: ObservedState) -> Any:
        """The value at ``state`` (default: ``function(state)``)."""
        return self.function(state)

    def finish(self) -> None:
        """Called once when the run stops (complete, failed or interrupted)."""

    def observes_at(self, index: int) -> bool:
        """True if the observer is evaluated at output index ``index``."""
        return index % self.interval == 0

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, interval={self.interval})"


class ProgressBar(Observer):
    """The progress bar of a run (tqdm, percentage of log time): an observer that stores nothing.

    Parameters
    ----------
    enabled : bool or None
        True: show; False: do not; None: only when attached to a terminal.
    """

    store: ClassVar[bool] = False

    def __init__(self, enabled: bool | None = None) -> None:
        super().__init__("progress", self._show, long_name="progress bar")
        self.enabled = enabled
        self._bar: Any = None
        self._log_span = 1.0

    def start(self, times: NDArray[np.float64], first: int) -> None:
        from tqdm import tqdm

        self._log_span = math.log10(float(times[-1]) + 1.0)
        self._bar = tqdm(
            total=100, unit="%", desc="simulate", leave=False,
            disable=True if self.enabled is False else (None if self.enabled is None else False),
            bar_format="{desc} {percentage:3.0f}% (log time)|{bar}| [{elapsed}<{remaining}]",
        )

    def _show(self, state: ObservedState) -> None:
        bar = self._bar
        if bar is None:
            return
        bar.set_description_str(
            f"simulate t={state.t:.3g} h={state.step_size:.2g} droplets={state.droplet_count}",
            refresh=False,
        )
        bar.update(round(100 * math.log10(state.t + 1.0) / self._log_span, 1) - bar.n)

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


# =========================================================================== built-ins
def _free_energy(s: ObservedState) -> float:
    return s.disc.free_energy(s.phi)


def _mass(s: ObservedState) -> float:
    return s.disc.total_mass(s.phi)


def _droplet_count(s: ObservedState) -> float:
    return float(s.droplet_count)


def _mean_droplet_size(s: ObservedState) -> float:
    return float(analysis.mean_droplet_size(s.phi, s.grid.dx, s.threshold))


def _pattern_length(s: ObservedState) -> float:
    return float(analysis.pattern_length(s.droplet_count, s.grid.L))


def _peak_wavelength(s: ObservedState) -> float:
    return float(analysis.peak_wavelength(s.phi, s.grid.dx))


def _step_size(s: ObservedState) -> float:
    return float(s.step_size)


def _steps(s: ObservedState) -> float:
    return float(s.stats.steps)


#: the diagnostics every run records at every output time (variable names of the output)
BUILTIN_OBSERVERS: tuple[Observer, ...] = (
    Observer("free_energy", _free_energy,
             long_name="total free energy F of the discrete state (paper eq. PsiTot)"),
    Observer("mass", _mass, long_name="network volume sum(phi) dx (conserved)"),
    Observer("droplet_count", _droplet_count,
             long_name="number of droplets (phase-separated domains: periodic runs below the "
                       "threshold, deeper than the droplet depth)"),
    Observer("mean_droplet_size", _mean_droplet_size,
             long_name="mean droplet length R in the lab frame"),
    Observer("pattern_length", _pattern_length, long_name="L / droplet_count"),
    Observer("peak_wavelength", _peak_wavelength,
             long_name="wavelength of the structure-factor peak"),
    Observer("step_size", _step_size,
             long_name="integrator step size when the output time was reached"),
    Observer("steps", _steps, long_name="accepted integrator steps up to this output time"),
)
#: names of the built-in diagnostics, in output order
BUILTIN_NAMES: tuple[str, ...] = tuple(o.name for o in BUILTIN_OBSERVERS)
#: names a user observer cannot take (besides the prefix ``time_`` and a suffix ``_dim_<n>``)
RESERVED_NAMES: tuple[str, ...] = ("time", "x", "phi", "sigma", "progress", *BUILTIN_NAMES)


def validate_observers(observers: Sequence[Observer] | None) -> tuple[Observer, ...]:
    """Check a run's ``observers`` argument; returns them as a tuple.

    Raises
    ------
    ParameterError
        If ``observers`` is not a sequence of :class:`Observer`, or a name is reserved or used
        twice.
    """
    if observers is None:
        return ()
    if isinstance(observers, (Observer, str, bytes)) or not isinstance(observers, Sequence):
        raise ParameterError(
            f"observers = {observers!r} is not a list of gelphase.observers.Observer: "
            "give a list, e.g. observers=[Observer(name, function)]"
        )
    seen: set[str] = set()
    for i, obs in enumerate(observers):
        if not isinstance(obs, Observer) or isinstance(obs, ProgressBar):
            raise ParameterError(
                f"observers[{i}] = {obs!r} is not a gelphase.observers.Observer: wrap a function "
                "as Observer(name, function)"
            )
        name = obs.name
        if name in RESERVED_NAMES or name.startswith("time_") or _ARRAY_DIM.search(name):
            raise ParameterError(
                f"observer name = {name!r} is reserved: choose a name other than "
                f"{', '.join(RESERVED_NAMES)}, not starting with 'time_' and not ending in "
                "'_dim_<n>'"
            )
        if name in seen:
            raise ParameterError(
                f"observer name = {name!r} is used by more than one observer: names must be unique"
            )
        seen.add(name)
    return tuple(observers)


# =========================================================================== one run's set
class ObserverSet:
    """The observers of one run: hooks, evaluation at an output time, checks, output layout.

    Parameters
    ----------
    user : sequence of Observer
        The user's observers (validated with :func:`validate_observers`).
    progress : bool or None
        The run's progress bar setting (see :class:`ProgressBar`).
    """

    def __init__(self, user: Sequence[Observer] = (), progress: bool | None = False) -> None:
        self.user = validate_observers(user)
        self.observers: tuple[Observer, ...] = (*BUILTIN_OBSERVERS, *self.user, ProgressBar(progress))
        self._shapes: dict[str, tuple[int, ...]] = {}

    def start(self, times: NDArray[np.float64], first: int) -> None:
        """Call every observer's :meth:`Observer.start` hook."""
        for obs in self.observers:
            obs.start(times, first)

    def finish(self) -> None:
        """Call every observer's :meth:`Observer.finish` hook."""
        for obs in self.observers:
            obs.finish()

    def expect_shape(self, name: str, shape: tuple[int, ...]) -> None:
        """The shape of ``name``'s values recorded earlier (before a resume)."""
        self._shapes[name] = tuple(shape)

    def observe(self, state: ObservedState) -> dict[str, NDArray[np.float64]]:
        """Evaluate the observers due at ``state.index``; returns the stored values by name.

        Raises
        ------
        ObserverError
            If an observer raises an exception (chained) or returns a value that is not real,
            or whose shape differs from its earlier values.
        """
        values: dict[str, NDArray[np.float64]] = {}
        for obs in self.observers:
            if not obs.observes_at(state.index):
                continue
            try:
                value = obs.observe(state)
            except Exception as exc:
                raise ObserverError(obs.name, state.t, f"raised {type(exc).__name__}: {exc}") from exc
            if obs.store:
                values[obs.name] = self._checked(obs.name, value, state.t)
        return values

    def _checked(self, name: str, value: Any, t: float) -> NDArray[np.float64]:
        arr = np.asarray(value) if value is not None else None
        if arr is None or arr.dtype.kind not in "biuf":
            raise ObserverError(
                name, t, f"returned {value!r} ({type(value).__name__}): an observer returns a "
                "real number or an array of real numbers"
            )
        arr = np.array(arr, dtype=np.float64)
        expected = self._shapes.setdefault(name, arr.shape)
        if arr.shape != expected:
            raise ObserverError(
                name, t, f"returned an array of shape {arr.shape}, but of shape {expected} "
                "before: an observer's values have a fixed shape"
            )
        return arr

    def variables(self) -> list[RecordedVariable]:
        """How the stored observers appear in the assembled output (:func:`gelphase.io.assemble`)."""
        from .io import RecordedVariable

        out = [RecordedVariable(o.name, o.long_name) for o in BUILTIN_OBSERVERS]
        out += [
            RecordedVariable(o.name, o.long_name, o.interval, {"observer_interval": o.interval})
            for o in self.user
            if o.store
        ]
        return out

    def describe(self) -> list[dict[str, Any]]:
        """Names and intervals of the user observers (recorded in a run's configuration)."""
        return [{"name": o.name, "interval": o.interval} for o in self.user]


# =========================================================================== show
def summary_lines(ds: xr.Dataset) -> list[str]:
    """Lines for ``gelphase show``: each user observer's values in a run dataset."""
    lines = []
    for name, var in ds.data_vars.items():
        if "observer_interval" not in var.attrs:
            continue
        tdim = var.dims[0] if var.dims else None
        times = ds[tdim].values if tdim in ds.coords else np.array([])
        n = int(var.sizes.get(tdim, 0)) if tdim else 0
        every = int(var.attrs["observer_interval"])
        head = f"observer {name} (every {'' if every == 1 else f'{every} '}output{'s' if every != 1 else ''})"
        if n == 0:
            lines.append(f"{head}: no values")
            continue
        last = var.values[-1]
        span = f"{n} values, t = {times[0]:g} .. {times[-1]:g}"
        if np.ndim(last) == 0:
            lines.append(f"{head}: {float(var.values[0]):.6g} -> {float(last):.6g} ({span})")
        else:
            text = np.array2string(np.asarray(last), precision=4, threshold=8, separator=", ")
            lines.append(f"{head}: shape {tuple(np.shape(last))}, last {text} ({span})")
    return lines
