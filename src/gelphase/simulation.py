"""Simulation runs: initial state, output times, streaming output, checkpoints, errors.

:func:`simulate` is the one-call interface; :class:`Simulation` gives control (resume,
inspection). A run advances the semi-discrete model of :mod:`gelphase.discretisation` with
an integrator chosen by name (:mod:`gelphase.integrators`) and records, at every output
time, the fields phi and sigma (at all or selected times) and the values of its observers
(:mod:`gelphase.observers`): the built-in diagnostics (free energy, mass, droplet
statistics, step size, steps) and any user observers. Output is streamed to disk as it is
produced (:mod:`gelphase.io`) and a checkpoint (the output index reached and the
integrator's own checkpoint state) is written at intervals, so a run killed at any moment
resumes (:meth:`Simulation.resume`) and yields the same output as an uninterrupted run.
With ``fast_forward`` on, a run whose pattern has stopped changing is checked for a nearby
linearly stable steady state (:mod:`gelphase.fastforward`); once one is certified, the
remaining output times hold that state instead of being integrated.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import tempfile
import time as _time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from . import __version__, analysis
from .discretisation import Discretisation
from .fastforward import FastForward, RunTracker
from .grid import PeriodicGrid
from .integrators import IntegrationError, Integrator, get_integrator
from .io import RunDirectory, assemble, open_run
from .observers import ObservedState, Observer, ObserverError, ObserverSet, validate_observers
from .parameters import ParameterError, Parameters

__all__ = ["simulate", "Simulation", "SimulationError", "default_output_times", "initial_profile"]


class SimulationError(RuntimeError):
    """A run could not continue.

    Attributes
    ----------
    t, h : float
        Time reached and step size at failure.
    reason : str
        Why the integrator stopped, or which observer failed and why.
    output : pathlib.Path or None
        The netCDF file holding everything computed up to the failure (valid and readable).
    dataset : xarray.Dataset or None
        The same data, loaded.
    observer : str or None
        The name of the observer that failed (None: the integrator failed).
    """

    def __init__(self, t: float, h: float, reason: str, output: Path | None = None,
                 dataset: xr.Dataset | None = None, observer: str | None = None):
        self.t, self.h, self.reason = float(t), float(h), reason
        self.output = output
        self.dataset = dataset
        self.observer = observer
        where = ""
        if output is not None:
            reached = t
            if dataset is not None and "time" in dataset.dims:
                reached = float(dataset.time.values[-1]) if dataset.sizes["time"] else math.nan
            where = (f"; output up to t = {reached:.6g} kept in {output}" if math.isfinite(reached)
                     else f"; no output time was reached ({output})")
        super().__init__(
            f"simulation failed at t = {t:.6g} (step size h = {h:.3g}): {reason}{where}"
        )


def default_output_times(t_end: float, per_decade: int = 10, t_first: float = 1.0) -> NDArray:
    """``t = 0`` plus log-spaced times from ``t_first`` to ``t_end`` (``per_decade`` per decade)."""
    if not t_end > 0:
        raise ParameterError(f"t_end = {t_end} is out of range: t_end must be > 0")
    if t_end <= t_first:
        return np.array([0.0, float(t_end)])  # one decade or less: no repeated time
    n = max(1, int(math.ceil(per_decade * math.log10(t_end / t_first) - 1e-9)))
    return np.concatenate([[0.0], np.logspace(math.log10(t_first), math.log10(t_end), n + 1)])


def initial_profile(params: Parameters, grid: PeriodicGrid, seed: int | None, noise: float) -> NDArray:
    """Homogeneous state plus Gaussian noise from ``numpy.random.default_rng(seed)``.

    ``phi = phi_mean + noise * xi``, xi standard normal, then the mean is removed so that
    the spatial mean equals phi_mean exactly (to round-off).
    """
    rng = np.random.default_rng(seed)
    phi = params.phi_mean + noise * rng.standard_normal(grid.N)
    phi -= phi.mean() - params.phi_mean
    if not (phi.min() > 0.0 and phi.max() < 1.0):
        raise ParameterError(
            f"noise = {noise} is too large: the initial profile leaves 0 < phi < 1 "
            f"(min {phi.min():.3g}, max {phi.max():.3g}); reduce the noise amplitude"
        )
    return phi


def _attr_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return int(value)
    return value


class Simulation:
    """One run of the model, with streaming output and checkpoints.

    Parameters
    ----------
    params : Parameters
        Model parameters.
    L, dx : float
        Domain length and grid spacing (``L / dx`` grid points).
    t_end : float, optional
        Final time (default: the last output time).
    times : sequence of float, optional
        Output times (default: :func:`default_output_times`).
    seed : int, optional
        Seed of ``numpy.random.default_rng`` for the initial noise.
    noise : float
        Standard deviation of the initial noise.
    initial : array, optional
        Explicit initial phi on the grid (overrides seed/noise). Its length must be N, its
        values in (0, 1) and its mean phi_mean (to 1e-10).
    rtol, atol : float
        Integrator tolerances (local error test on phi).
    solver : str
        Integrator name: ``"bdf"`` (gelphase's own) or ``"ida"`` (SUNDIALS).
    solver_options : dict, optional
        Extra keyword arguments of the integrator.
    field_times : "all" or sequence of float
        Output times at which phi and sigma are stored (always including the last);
        scalars are stored at every output time.
    output : path, optional
        netCDF file to write. Without it the run writes to a temporary directory and only
        the returned dataset remains.
    checkpoint_interval : float
        Wall-clock seconds between checkpoints (checkpoints are taken at output times).
    progress : bool or None
        Show a progress bar (None: only when attached to a terminal).
    threshold : float, optional
        Droplet threshold for the online analysis (default phi_mean).
    observers : sequence of Observer, optional
        User observers (:class:`gelphase.observers.Observer`), evaluated at the output times
        after the built-in diagnostics and stored with them (see :mod:`gelphase.observers`).
    fast_forward : bool, dict or FastForward
        Fast-forward an arrested run (:mod:`gelphase.fastforward`): when the droplet count and
        the free energy have stopped changing, compute the steady state the run relaxes to and
        its growth rates; if it lies within the tolerance (error norm of ``rtol``, ``atol``) of
        the current state and nothing grows, fill the remaining output times with it. ``True``
        uses the default options, a dict sets some (``window``, ``energy_tol``, ``state_tol``,
        ``rate_tol``, ``retry``, ``method``, ``max_newton``; see
        :class:`~gelphase.fastforward.FastForward`). Default False.
    """

    def __init__(
        self,
        params: Parameters,
        *,
        L: float,
        dx: float = 0.5,
        t_end: float | None = None,
        times: ArrayLike | None = None,
        seed: int | None = 0,
        noise: float = 1e-3,
        initial: ArrayLike | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        solver: str = "bdf",
        solver_options: dict[str, Any] | None = None,
        field_times: str | Sequence[float] = "all",
        output: str | os.PathLike | None = None,
        checkpoint_interval: float = 60.0,
        progress: bool | None = None,
        threshold: float | None = None,
        observers: Sequence[Observer] | None = None,
        fast_forward: bool | dict[str, Any] | FastForward | None = False,
    ) -> None:
        if not isinstance(params, Parameters):
            raise ParameterError(f"params = {params!r} is not a gelphase.Parameters object")
        self.observers = validate_observers(observers)
        self.fast_forward = FastForward.from_value(fast_forward)
        self._tracker: RunTracker | None = None
        self.params = params
        self.grid = PeriodicGrid(L, dx)
        self.times = self._validate_times(times, t_end)
        self.t_end = float(self.times[-1])
        for name, value in (("rtol", rtol), ("atol", atol)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 < value < 1):
                raise ParameterError(f"{name} = {value!r} is out of range: 0 < {name} < 1")
        self.rtol, self.atol = float(rtol), float(atol)
        if not (isinstance(noise, (int, float)) and math.isfinite(noise) and noise >= 0):
            raise ParameterError(f"noise = {noise!r} is out of range: noise must be >= 0 and finite")
        self.noise = float(noise)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ParameterError(f"seed = {seed!r} is not a non-negative integer")
        self.seed = None if seed is None else int(seed)
        self.solver = solver
        self.integrator_class = get_integrator(solver)
        self.solver_options = dict(solver_options or {})
        if not (isinstance(checkpoint_interval, (int, float)) and checkpoint_interval >= 0):
            raise ParameterError(
                f"checkpoint_interval = {checkpoint_interval!r} is out of range: must be >= 0 seconds"
            )
        self.checkpoint_interval = float(checkpoint_interval)
        self.progress = progress
        self.threshold = params.phi_mean if threshold is None else float(threshold)
        self.field_mask = self._validate_field_times(field_times)
        self.disc = Discretisation(params, self.grid)
        if initial is None:
            self.initial = initial_profile(params, self.grid, self.seed, self.noise)
            self.initial_kind = "random"
        else:
            self.initial = self._validate_initial(initial)
            self.initial_kind = "given"
        if self.params.law.parameters:  # a law with an admissible set smaller than J > 0
            problem = self.disc.check_state(self.disc.consistent_state(self.initial))
            if problem is not None:
                raise ParameterError(f"initial is not admissible: {problem}")
        self.output = None if output is None else Path(output)

    # ------------------------------------------------------------------ validation
    @staticmethod
    def _validate_times(times: ArrayLike | None, t_end: float | None) -> NDArray:
        if t_end is not None and not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
            raise ParameterError(f"t_end = {t_end!r} is out of range: t_end must be > 0 and finite")
        if times is None:
            if t_end is None:
                raise ParameterError("t_end is required when no output times are given")
            return default_output_times(float(t_end))
        arr = np.asarray(times, dtype=float).ravel()
        if arr.size == 0:
            raise ParameterError("times is empty: give at least one output time")
        if not np.all(np.isfinite(arr)) or arr[0] < 0:
            raise ParameterError(f"times = {arr.tolist()} must be finite and >= 0")
        if np.any(np.diff(arr) <= 0):
            raise ParameterError("times must be strictly increasing")
        if t_end is not None:
            if arr[-1] > t_end * (1 + 1e-12):
                raise ParameterError(f"times extend to {arr[-1]:g}, beyond t_end = {t_end:g}")
            if arr[-1] < t_end:
                arr = np.append(arr, t_end)
        if arr[-1] <= 0:
            raise ParameterError("the last output time must be > 0")
        return arr

    def _validate_field_times(self, field_times: str | Sequence[float]) -> NDArray[np.bool_]:
        if isinstance(field_times, str):
            if field_times != "all":
                raise ParameterError(
                    f"field_times = {field_times!r}: use 'all' or a list of output times"
                )
            return np.ones(self.times.size, bool)
        mask = np.zeros(self.times.size, bool)
        for t in np.asarray(field_times, dtype=float).ravel():
            match = np.isclose(self.times, t, rtol=1e-9, atol=0.0)
            if not match.any():
                raise ParameterError(f"field_times contains {t:g}, which is not an output time")
            mask |= match
        mask[-1] = True
        return mask

    def _validate_initial(self, initial: ArrayLike) -> NDArray:
        phi = np.array(initial, dtype=float).ravel()
        if phi.size != self.grid.N:
            raise ParameterError(
                f"initial has {phi.size} values, but the grid has N = L / dx = {self.grid.N} points"
            )
        if not np.all(np.isfinite(phi)) or phi.min() <= 0 or phi.max() >= 1:
            raise ParameterError(
                f"initial is out of range: all values must satisfy 0 < phi < 1 "
                f"(min {np.nanmin(phi):.3g}, max {np.nanmax(phi):.3g})"
            )
        if abs(phi.mean() - self.params.phi_mean) > 1e-10:
            raise ParameterError(
                f"initial has mean {phi.mean():.12g}, but phi_mean = {self.params.phi_mean:g}: "
                "the mean network fraction is conserved and must match"
            )
        return phi

    # ------------------------------------------------------------------ config
    def config(self) -> dict[str, Any]:
        """Everything needed to rebuild this run (JSON-serialisable).

        User observers are recorded by name and interval only (``"observers"``, present when
        there are any): their functions must be given again to resume the run.
        """
        config = {
            "parameters": self.params.to_dict(),
            "grid": {"L": self.grid.L, "dx": self.grid.dx},
            "times": self.times.tolist(),
            "seed": self.seed,
            "noise": self.noise,
            "initial": self.initial.tolist() if self.initial_kind == "given" else None,
            "rtol": self.rtol,
            "atol": self.atol,
            "solver": self.solver,
            "solver_options": self.solver_options,
            "field_mask": self.field_mask.astype(int).tolist(),
            "checkpoint_interval": self.checkpoint_interval,
            "threshold": self.threshold,
            "version": __version__,
        }
        if self.observers:
            config["observers"] = ObserverSet(self.observers).describe()
        if self.fast_forward is not None:
            config["fast_forward"] = self.fast_forward.to_dict()
        return config

    @classmethod
    def from_config(cls, config: dict[str, Any], output: str | os.PathLike | None = None,
                    progress: bool | None = None,
                    observers: Sequence[Observer] | None = None) -> "Simulation":
        """Rebuild a run from :meth:`config` output (with its user observers, if any)."""
        times = np.asarray(config["times"], dtype=float)
        mask = np.asarray(config["field_mask"], dtype=bool)
        return cls(
            Parameters.from_dict(config["parameters"]),
            L=config["grid"]["L"],
            dx=config["grid"]["dx"],
            times=times,
            seed=config["seed"],
            noise=config["noise"],
            initial=config["initial"],
            rtol=config["rtol"],
            atol=config["atol"],
            solver=config["solver"],
            solver_options=config["solver_options"],
            field_times=times[mask],
            output=output,
            checkpoint_interval=config["checkpoint_interval"],
            progress=progress,
            threshold=config["threshold"],
            observers=observers,
            fast_forward=config.get("fast_forward", False),
        )

    @classmethod
    def resume(cls, output: str | os.PathLike, progress: bool | None = None,
               observers: Sequence[Observer] | None = None) -> xr.Dataset:
        """Continue an interrupted run writing to ``output``; returns its dataset.

        With the ``bdf`` integrator the continuation is bit-identical to an uninterrupted
        run (the full integrator state, including the Jacobian, is checkpointed). With
        ``ida`` the integrator is restarted from the checkpointed state, so the output
        agrees with an uninterrupted run within the tolerances. A run started with user
        observers needs the same ``observers`` (names and intervals are checked). A 2D run
        (configuration ``dims = 2``) is resumed by :meth:`gelphase.twod.Simulation2D.resume`.
        """
        run = RunDirectory(output)
        if not run.exists():
            if Path(output).exists():
                return open_run(output)  # already finished
            raise FileNotFoundError(f"no interrupted run to resume at {output} (no {run.path})")
        if run.config().get("dims") == 2:  # a 2D run (gelphase.twod.simulation)
            from .twod.simulation import Simulation2D

            return Simulation2D.resume(output, progress=progress, observers=observers)
        sim = cls.from_config(run.config(), output=output, progress=progress, observers=observers)
        return sim.run(resume=True)

    # ------------------------------------------------------------------ running
    def _attrs(self, status: str, stats: dict[str, float], message: str = "") -> dict[str, Any]:
        attrs: dict[str, Any] = {
            "title": "gelphase simulation",
            "gelphase_version": __version__,
            "status": status,
            "error": message,
            "L": self.grid.L,
            "dx": self.grid.dx,
            "N": self.grid.N,
            "t_end": self.t_end,
            "seed": -1 if self.seed is None else self.seed,
            "noise": self.noise,
            "initial": self.initial_kind,
            "solver": self.solver,
            "rtol": self.rtol,
            "atol": self.atol,
            "threshold": self.threshold,
            "droplet_depth": analysis.DROPLET_DEPTH,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        attrs.update({k: _attr_value(v) for k, v in self.params.to_dict().items()})
        attrs.update({f"stats_{k}": v for k, v in stats.items()})
        if self.fast_forward is not None:
            attrs["fast_forward_options"] = json.dumps(self.fast_forward.to_dict(), sort_keys=True)
            if self._tracker is not None:
                attrs.update(self._tracker.attrs())
        return attrs

    def _integrator_options(self) -> dict[str, Any]:
        return dict(rtol=self.rtol, atol=self.atol, check=self.disc.check_state,
                    **self.solver_options)

    def _make_integrator(self, t0: float, y0: NDArray) -> Integrator:
        return self.integrator_class(self.disc, t0, y0, **self._integrator_options())

    def _checkpoint(self, run: RunDirectory, next_index: int, integ: Integrator) -> None:
        state: dict[str, Any] = {"next_index": np.int64(next_index), "integrator": np.str_(integ.name)}
        for key, value in integ.checkpoint_state().items():
            state[f"integrator_{key}"] = np.asarray(value)
        if self._tracker is not None:
            for key, value in self._tracker.checkpoint_state().items():
                state[f"fast_forward_{key}"] = np.asarray(value)
        run.write_checkpoint(state)

    def _make_tracker(self, checkpoint: Mapping[str, Any] | None) -> RunTracker | None:
        if self.fast_forward is None:
            return None
        tracker = RunTracker(self.fast_forward, rtol=self.rtol, atol=self.atol,
                             threshold=self.threshold)
        if checkpoint is not None:
            tracker.restore({k[13:]: v for k, v in checkpoint.items()
                             if k.startswith("fast_forward_")})
        return tracker

    def _restore(self, checkpoint: Mapping[str, Any]) -> Integrator:
        name = str(checkpoint["integrator"]) if "integrator" in checkpoint else None
        if name != self.integrator_class.name:
            raise ValueError(
                f"the checkpoint in {self.output} holds no state of the {self.solver!r} integrator "
                f"({'another gelphase version' if name is None else repr(name)}): start the run afresh"
            )
        state = {k[11:]: v for k, v in checkpoint.items() if k.startswith("integrator_")}
        return self.integrator_class.restore(self.disc, state, **self._integrator_options())

    def _check_resumable(self, run: RunDirectory) -> None:
        """A resumed run must have the observers it was started with."""
        recorded = run.config().get("observers", [])
        given = self.config().get("observers", [])
        if recorded != given:
            def names(items: list[dict[str, Any]]) -> str:
                return ", ".join(f"{o['name']} (interval {o['interval']})" for o in items) or "none"

            raise ParameterError(
                f"observers = [{names(given)}] do not match the run at {run.output}, started with "
                f"observers [{names(recorded)}]: resume with the same observers "
                "(Simulation.resume(output, observers=...))"
            )

    def _fail(self, run: RunDirectory, integ: Integrator, tmpdir: Any, t: float, h: float,
              reason: str, message: str, observers: ObserverSet, observer: str | None = None) -> SimulationError:
        """Assemble the output computed so far and return the error to raise."""
        path = assemble(run, self.grid.x, self._attrs("failed", integ.stats.as_dict(), message),
                        variables=observers.variables())
        ds = open_run(path)
        run.remove()
        if tmpdir is not None:
            tmpdir.cleanup()
        return SimulationError(t, h, reason, None if tmpdir else path, ds, observer=observer)

    def run(self, resume: bool = False) -> xr.Dataset:
        """Run (or, with ``resume=True``, continue) the simulation; returns the dataset.

        At every output time the observers due there (built-in diagnostics, user observers,
        progress bar) see an :class:`~gelphase.observers.ObservedState`; their values and the
        fields are written as one record, and at intervals the integrator is checkpointed.
        With ``fast_forward``, a check (:func:`gelphase.fastforward.certify`) follows the
        record when the pattern has stopped changing; once it certifies a steady state, the
        remaining output times see that state (step size NaN, the work counters of the last
        integrated time) and a checkpoint holding it is written at once.

        Raises
        ------
        SimulationError
            When the integrator cannot continue, or an observer raises (or returns a value
            that is not real or changes shape): the output up to then is kept, and the error
            names the observer and the output time.
        """
        tmpdir = None
        output = self.output
        if output is None:
            tmpdir = tempfile.TemporaryDirectory(prefix="gelphase-")
            output = Path(tmpdir.name) / "run.nc"
        run = RunDirectory(output)
        checkpoint = run.read_checkpoint() if (resume and run.exists()) else None
        observers = ObserverSet(self.observers, self.progress)
        if checkpoint is None:
            run.create(self.config())
            start = 0
            y = self.disc.consistent_state(self.initial)
            integ = self._make_integrator(0.0, y)
        else:
            self._check_resumable(run)
            start = int(checkpoint["next_index"])
            run.drop_rows_from(start)
            integ = self._restore(checkpoint)
            rows = run.rows()
            for obs in self.observers:  # the shape of the values recorded before the kill
                earlier = [i for i in rows if obs.observes_at(i)] if obs.store else []
                record = run.read_row(earlier[-1]) if earlier else {}
                if obs.name in record:
                    observers.expect_shape(obs.name, record[obs.name].shape)

        tracker = self._tracker = self._make_tracker(checkpoint)
        last_checkpoint = _time.perf_counter()
        observers.start(self.times, start)
        try:
            for k in range(start, self.times.size):
                t = float(self.times[k])
                if tracker is not None and tracker.done:  # fast-forwarded: the steady state
                    y, h = tracker.y, math.nan
                else:
                    y = integ.y.copy() if t == 0.0 else integ.advance(t)
                    h = integ.step_size
                state = ObservedState(t, k, y, self.disc, threshold=self.threshold,
                                      step_size=h, stats=integ.stats)
                values = observers.observe(state)
                fields = {"phi": state.phi, "sigma": state.sigma} if self.field_mask[k] else None
                run.write_row(k, t, fields, values)
                certified = False
                if tracker is not None and not tracker.done:
                    tracker.record(t, values["droplet_count"], values["free_energy"])
                    if k < self.times.size - 1 and tracker.due():
                        certified = tracker.check(self.disc, y).certified
                now = _time.perf_counter()
                if (certified or k == self.times.size - 1
                        or now - last_checkpoint >= self.checkpoint_interval):
                    self._checkpoint(run, k + 1, integ)
                    last_checkpoint = now
        except IntegrationError as exc:
            raise self._fail(run, integ, tmpdir, exc.t, exc.h, exc.reason, str(exc), observers) from exc
        except ObserverError as exc:
            cause = exc if exc.__cause__ is None else exc.__cause__
            reason = f"observer {exc.observer!r} {exc.reason}"
            raise self._fail(run, integ, tmpdir, exc.t, integ.step_size, reason, str(exc),
                             observers, observer=exc.observer) from cause
        finally:
            observers.finish()
        path = assemble(run, self.grid.x, self._attrs("complete", integ.stats.as_dict()),
                        variables=observers.variables())
        run.remove()
        ds = open_run(path)
        if tmpdir is not None:
            tmpdir.cleanup()
        return ds


def simulate(params: Parameters, *, L: float, dx: float = 0.5, t_end: float | None = None,
             seed: int | None = 0, noise: float = 1e-3, times: ArrayLike | None = None,
             initial: ArrayLike | None = None, rtol: float = 1e-6, atol: float = 1e-8,
             solver: str = "bdf", **options: Any) -> xr.Dataset:
    """Simulate the model from a noisy homogeneous state (or ``initial``) to ``t_end``.

    Returns an :class:`xarray.Dataset` with ``phi(time, x)``, ``sigma(time, x)``, the free
    energy, the total mass and droplet statistics per output time, and the parameters,
    seed, package version and solver statistics as attributes. Further keyword options are
    those of :class:`Simulation` (``output``, ``field_times``, ``solver_options``,
    ``checkpoint_interval``, ``progress``, ``threshold``, ``observers``, ``fast_forward``).

    With a pair ``L = (L1, L2)`` (the reference cell) the run is two-dimensional and this is
    :func:`gelphase.twod.simulate` (options ``base``, ``initial`` of shape ``(N1, N2)``, ...;
    ``docs/twod.md``).

    Examples
    --------
    >>> from gelphase import Parameters, simulate
    >>> ds = simulate(Parameters(phi_mean=0.4, chi=3, G=0.01, K=0.01, ell=2),
    ...               L=100, t_end=1e3, seed=1, progress=False)
    >>> float(ds.mass[-1] / ds.mass[0])
    1.0
    """
    if not isinstance(L, (str, bytes)) and np.ndim(L) >= 1:  # L = (L1, L2): a 2D run
        from .twod.simulation import simulate as simulate_2d

        if solver != "bdf":  # (the 1D default stands for the 2D default integrator)
            options["solver"] = solver
        return simulate_2d(params, L=L, dx=dx, t_end=t_end, times=times, seed=seed, noise=noise,
                           initial=initial, rtol=rtol, atol=atol, **options)
    sim = Simulation(params, L=L, dx=dx, t_end=t_end, times=times, seed=seed, noise=noise,
                     initial=initial, rtol=rtol, atol=atol, solver=solver, **options)
    return sim.run()
