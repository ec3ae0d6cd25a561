r"""2D runs: initial state, output times, streaming output, checkpoints, errors.

:func:`simulate` is the one-call interface (also reached as ``gelphase.simulate(params,
L=(L1, L2), ...)``); :class:`Simulation2D` gives control (resume, inspection). A run advances
the semi-discrete 2D model (:class:`~gelphase.twod.discretisation.Discretisation2D`) with the
Newton-Krylov NDF integrator (:class:`~gelphase.twod.integrator.KrylovNDF`) and records, at
every output time, the fields ``phi``, ``x``, ``y``, ``p`` on the reference grid and the values
of its observers (:mod:`gelphase.twod.observers`). Output is streamed to disk one output time at
a time (:mod:`gelphase.twod.output`, the layout of :mod:`gelphase.io`) and a checkpoint (the
output index reached and the integrator's checkpoint state) is written at intervals, so a run
killed at any moment resumes (:meth:`Simulation2D.resume`) with output bit-identical to an
uninterrupted run.

Geometry. ``L = (L1, L2)`` is the size of the periodic **reference** cell; the network deforms as
:math:`x = \bar FX + u`, so the lab (current) cell is :math:`\bar F L`, i.e.
:math:`(\mu_1L_1, \mu_2L_2)` with :math:`\bar F = \mathrm{diag}(\mu_1, \mu_2)`
(``"isotropic"``: :math:`\mu_1 = \mu_2 = \sqrt{\bar J}`; ``"confined"``:
:math:`\mu_1 = \bar J, \mu_2 = 1`; :math:`\bar J = \phi_0/\bar\phi`).

Initial state. With ``initial=None``: :math:`\phi = \bar\phi + \text{noise}\,\xi` on the
reference grid (:math:`\xi` standard normal from ``numpy.random.default_rng(seed)``); otherwise
the given array of :math:`\phi`. Then :math:`J = \phi_0/\phi` is shifted by a constant so that
its mean is exactly :math:`\bar J` (the cell volume is fixed by :math:`\bar F`), and the
displacement and pore pressure in mechanical equilibrium with it follow from
:func:`~gelphase.twod.integrator.consistent_state`.
"""

from __future__ import annotations

import dataclasses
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

from .. import __version__
from ..integrators.base import IntegrationError
from ..io import open_run
from ..observers import Observer, ObserverError
from ..parameters import ParameterError, Parameters
from ..simulation import SimulationError
from ..simulation import _attr_value as attr_value_1d
from .discretisation import DEFAULT_COUPLE_MODULUS
from .grid import MIN_POINTS, ReferenceGrid, grid_from_spacing
from .integrator import SOLVERS_2D, ConsistencyError, KrylovNDF, initial_state
from .model import check_base, resolve_parameters
from .observers import ObservedState2D, ObserverSet2D, validate_observers_2d
from .output import RunDirectory2D, assemble_2d
from .schemes import (DEFAULT_SCHEME, SemiDiscrete2D, check_scheme_settings, get_scheme,
                      registered_schemes, scheme_settings)

__all__ = ["Simulation2D", "simulate", "initial_swelling", "SOLVERS_2D", "SCHEMES_2D",
           "INITIAL_MEAN_RTOL"]

#: the names of the 2D discretisations (:mod:`gelphase.twod.schemes`): the pseudo-spectral
#: scheme (docs/model2d.md section 10, the default) and the local P1 scheme with a sparse-LU
#: preconditioner (section 11)
SCHEMES_2D = registered_schemes()

#: relative tolerance on the mean of phi0/phi of a given initial array
INITIAL_MEAN_RTOL = 1e-3


def _is_pair(value: Any) -> bool:
    return not isinstance(value, (str, bytes)) and np.ndim(value) == 1


def _plain(value: Any) -> Any:
    """JSON-ready scalar (numpy scalars and 0-d arrays to Python)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, np.generic):
        value = value.item()
    return value


def _check_cell(L: Any) -> tuple[float, float]:
    if not _is_pair(L) or len(L) != 2:
        raise ParameterError(
            f"L = {L!r} is not a pair of reference cell lengths: a 2D run needs L = (L1, L2), "
            "each a finite length > 0"
        )
    out = []
    for name, value in zip(("L1", "L2"), L):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{name} = {value!r} is not a number: it must be a finite length > 0"
            ) from None
        if not (math.isfinite(v) and v > 0.0):
            raise ParameterError(f"{name} = {value!r} is out of range: it must be a finite length > 0")
        out.append(v)
    return out[0], out[1]


def _check_spacing(dx: Any, L: tuple[float, float]) -> tuple[float, float] | float:
    if _is_pair(dx):
        if len(dx) != 2:
            raise ParameterError(
                f"dx = {list(dx)!r} is not a spacing or a pair (dx1, dx2): give one spacing > 0 "
                "or two"
            )
        names, values = ("dx1", "dx2"), list(dx)
    else:
        names, values = ("dx", "dx"), [dx, dx]
    out = []
    for name, value, length, axis in zip(names, values, L, ("L1", "L2")):
        if isinstance(value, bool):
            value = None
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"{name} = {value!r} is not a number: it must be a finite spacing > 0"
            ) from None
        if not (math.isfinite(v) and v > 0.0):
            raise ParameterError(f"{name} = {value!r} is out of range: it must be a finite spacing > 0")
        if length / v < MIN_POINTS - 0.5:
            raise ParameterError(
                f"{name} = {value!r} is out of range for {axis} = {length:g}: the grid needs at "
                f"least {MIN_POINTS} points per axis, so {name} <= {axis}/{MIN_POINTS} = "
                f"{length / MIN_POINTS:g}"
            )
        out.append(v)
    return (out[0], out[1]) if _is_pair(dx) else out[0]


def initial_swelling(disc: SemiDiscrete2D, phi: NDArray) -> NDArray:
    """``J = phi0 / phi`` as the scheme holds it (``disc.representable``), shifted by a constant
    to the exact mean swelling ``J_mean``."""
    J = disc.representable(disc.phi0 / np.asarray(phi, dtype=float))
    return J + (disc.J_mean - J.mean())


def _attr_value(value: Any) -> Any:
    return attr_value_1d(_plain(value))


class Simulation2D:
    """One 2D run, with streaming output and checkpoints.

    Parameters
    ----------
    params : Parameters or mapping
        Model parameters, passed to :class:`~gelphase.twod.discretisation.Discretisation2D`:
        flux ``"A"``, stress ``"variational"`` (the default of a mapping; a
        :class:`~gelphase.Parameters` object must say so, its default is ``"paper"``), ``G > 0``.
    L : pair of float
        Reference cell size ``(L1, L2)``; the lab cell is ``Fbar L``.
    dx : float or pair
        Reference grid spacing (one or per axis); each axis gets the even number of points
        (at least 8) whose spacing is closest to it (the actual spacings are the attributes
        ``dx1``, ``dx2`` of the output).
    t_end, times
        Final time and/or output times, as in :class:`gelphase.Simulation`.
    seed, noise
        Seed of ``numpy.random.default_rng`` and standard deviation of the initial noise on phi.
    base : {"isotropic", "confined"}
        Mean deformation gradient of the cell (:mod:`gelphase.twod.model`).
    initial : array of shape (N1, N2), optional
        Initial phi on the reference grid (replaces seed/noise): values in (0, 1), the mean of
        ``phi0/phi`` within :data:`INITIAL_MEAN_RTOL` (relative) of ``phi0/phi_mean``.
        With ``scheme="local"`` its swelling is band-limited first
        (:meth:`~gelphase.twod.local.problem.LocalProblem2D.representable`).
    rtol, atol : float
        Tolerances of the local error test (on ``J``).
    solver : str
        ``"krylov_ndf"`` (the only 2D integrator).
    solver_options : dict, optional
        Further keyword arguments of :class:`~gelphase.twod.integrator.KrylovNDF`
        (``max_step``, ``max_order``, ``krylov_rtol``, ...).
    output : path, optional
        netCDF file to write (default: a temporary file; only the returned dataset remains).
    checkpoint_interval : float
        Wall-clock seconds between checkpoints (taken at output times; 0: at every one).
    progress : bool or None
        Show a progress bar (None: only on a terminal).
    observers : sequence of Observer, optional
        User observers; their functions receive an :class:`~gelphase.twod.observers.ObservedState2D`.
    couple_modulus : float
        Couple-stress modulus of the network rotation gradient (``docs/model2d.md`` section 9;
        default 1). It regularises the mechanics at short wavelengths and leaves the 1D
        reduction and the neo-Hookean growth rates unchanged.
    scheme : {"spectral", "local"}
        The discretisation (:data:`SCHEMES_2D`, the registry :mod:`gelphase.twod.schemes`):
        ``"spectral"`` (default) or ``"local"``, the P1
        finite-element scheme whose GMRES is preconditioned by sparse LU factorisations of its own
        Newton matrix (:class:`~gelphase.twod.local.problem.LocalProblem2D`; ``docs/model2d.md``
        section 11). The local scheme needs few GMRES iterations in separated states, where the
        spectral one needs many, but each factorisation costs seconds at 32 x 32 and, at 64 x 64,
        about 50 s with SuperLU and 3 s with PARDISO.
    swelling_penalty : float, optional
        ``beta`` of the local scheme (default
        :data:`~gelphase.twod.local.problem.DEFAULT_SWELLING_PENALTY`); not a setting of the
        spectral scheme.
    linear_solver : {"superlu", "pardiso"}, optional
        The sparse LU of the local scheme (default ``"superlu"``; ``"pardiso"`` needs the optional
        package pypardiso); not a setting of the spectral scheme.
    factor_precision : {"single", "double"}, optional
        Precision of the local scheme's step factorisations (default ``"single"``: float32
        factors, the same run as ``"double"`` to the Newton tolerance and faster,
        :class:`~gelphase.twod.local.problem.LocalProblem2D`); not a setting of the spectral scheme.
    preconditioner : {"coarse-smoothing", "extended"}, optional
        What the local scheme factorises to precondition GMRES. ``"coarse-smoothing"`` (the
        default): the reduction of its extended Newton matrix with the smoothed fields on a grid
        twice as coarse (:mod:`gelphase.twod.local.coarse`; at ``ell = 0`` the exact Newton matrix
        of the three unknowns per node), cheaper to factorise and to apply, the same run to the
        Newton tolerance. ``"extended"``: the extended matrix itself (nine unknowns per node; runs
        made before the setting existed). Not a setting of the spectral scheme.
    """

    def __init__(
        self,
        params: Parameters | Mapping[str, Any],
        *,
        L: Sequence[float],
        dx: float | Sequence[float] = 0.5,
        t_end: float | None = None,
        times: ArrayLike | None = None,
        seed: int | None = 0,
        noise: float = 1e-3,
        base: str = "isotropic",
        initial: ArrayLike | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        solver: str = "krylov_ndf",
        solver_options: Mapping[str, Any] | None = None,
        output: str | os.PathLike | None = None,
        checkpoint_interval: float = 60.0,
        progress: bool | None = None,
        observers: Sequence[Observer] | None = None,
        couple_modulus: float = DEFAULT_COUPLE_MODULUS,
        scheme: str = DEFAULT_SCHEME,
        swelling_penalty: float | None = None,
        linear_solver: str | None = None,
        factor_precision: str | None = None,
        preconditioner: str | None = None,
    ) -> None:
        if isinstance(params, Parameters):
            self._param_kind = "Parameters"
            self._param_dict = {k: _plain(v) for k, v in params.to_dict().items()}
        elif isinstance(params, Mapping):
            self._param_kind = "mapping"
            self._param_dict = {str(k): _plain(v) for k, v in params.items()}
        else:
            raise ParameterError(
                f"params = {params!r} is not a gelphase.Parameters object or a mapping of "
                "parameter names to values"
            )
        self.params = params
        self.L = _check_cell(L)
        self.dx = _check_spacing(dx, self.L)
        self.base = check_base(base)
        from ..simulation import Simulation

        # (np.unique: default_output_times repeats t_end when t_end <= 1)
        self.times = np.unique(Simulation._validate_times(times, t_end))
        self.t_end = float(self.times[-1])
        for name, value in (("rtol", rtol), ("atol", atol)):
            if isinstance(value, bool) or not (isinstance(value, (int, float))
                                               and math.isfinite(value) and 0 < value < 1):
                raise ParameterError(f"{name} = {value!r} is out of range: 0 < {name} < 1")
        self.rtol, self.atol = float(rtol), float(atol)
        if isinstance(noise, bool) or not (isinstance(noise, (int, float)) and math.isfinite(noise)
                                           and noise >= 0):
            raise ParameterError(f"noise = {noise!r} is out of range: noise must be >= 0 and finite")
        self.noise = float(noise)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or seed < 0):
            raise ParameterError(f"seed = {seed!r} is not a non-negative integer")
        self.seed = None if seed is None else int(seed)
        if solver not in SOLVERS_2D:
            raise ParameterError(
                f"solver = {solver!r} is not a 2D integrator: choose one of {SOLVERS_2D}"
            )
        self.solver = solver
        self.solver_options = dict(solver_options or {})
        if isinstance(checkpoint_interval, bool) or not (
                isinstance(checkpoint_interval, (int, float)) and checkpoint_interval >= 0):
            raise ParameterError(
                f"checkpoint_interval = {checkpoint_interval!r} is out of range: must be >= 0 seconds"
            )
        self.checkpoint_interval = float(checkpoint_interval)
        self.progress = progress
        self.observers = validate_observers_2d(observers)
        values = resolve_parameters(params, {}, base=self.base)  # the 2D rules, named errors
        self.grid: ReferenceGrid = grid_from_spacing(self.L, self.dx, float(values["ell"]))
        entry = get_scheme(scheme)
        settings = check_scheme_settings(
            scheme, {"swelling_penalty": swelling_penalty, "linear_solver": linear_solver,
                     "factor_precision": factor_precision, "preconditioner": preconditioner})
        self.scheme = scheme
        self.disc: SemiDiscrete2D = entry.build(params, self.grid, self.base,
                                                couple_modulus=couple_modulus, **settings)
        self.couple_modulus = self.disc.couple_modulus
        #: the scheme's own settings, as its model holds them (recorded in config and attributes)
        self.scheme_settings = dict(self.disc.settings)
        try:
            KrylovNDF(self.disc, 0.0, np.zeros(self.grid.shape + (4,)) + [self.disc.J_mean, 0, 0, 0],
                      **self._integrator_options())
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"solver_options = {self.solver_options!r}: {exc}") from None
        if initial is None:
            rng = np.random.default_rng(self.seed)
            phi = self.disc.phi_mean + self.noise * rng.standard_normal(self.grid.shape)
            if not (phi.min() > 0.0 and phi.max() < 1.0):
                raise ParameterError(
                    f"noise = {noise!r} is too large: the initial phi leaves 0 < phi < 1 "
                    f"(min {phi.min():.3g}, max {phi.max():.3g}); reduce the noise amplitude"
                )
            self.initial = phi
            self.initial_kind = "random"
        else:
            self.initial = self._validate_initial(initial)
            self.initial_kind = "given"
        self.output = None if output is None else Path(output)

    # ------------------------------------------------------------------ validation
    def _validate_initial(self, initial: ArrayLike) -> NDArray:
        try:
            phi = np.array(initial, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(
                f"initial is not an array of numbers: give phi on the reference grid, shape "
                f"{self.grid.shape}"
            ) from None
        if phi.shape != self.grid.shape:
            raise ParameterError(
                f"initial has shape {phi.shape}, but the reference grid has shape "
                f"(N1, N2) = {self.grid.shape}: give phi at every grid point"
            )
        if not np.all(np.isfinite(phi)) or phi.min() <= 0 or phi.max() >= 1:
            raise ParameterError(
                f"initial is out of range: all values must satisfy 0 < phi < 1 "
                f"(min {np.nanmin(phi):.3g}, max {np.nanmax(phi):.3g})"
            )
        J_mean = self.disc.J_mean
        mean = float(np.mean(self.disc.phi0 / phi))
        if abs(mean - J_mean) > INITIAL_MEAN_RTOL * J_mean:
            raise ParameterError(
                f"initial has mean phi0/phi = {mean:.8g}, but phi0/phi_mean = {J_mean:.8g}: the "
                f"mean swelling is fixed by the cell and must match within {INITIAL_MEAN_RTOL:g} "
                f"(relative), i.e. lie in [{J_mean * (1 - INITIAL_MEAN_RTOL):.8g}, "
                f"{J_mean * (1 + INITIAL_MEAN_RTOL):.8g}]"
            )
        return phi

    # ------------------------------------------------------------------ config
    def config(self) -> dict[str, Any]:
        """Everything needed to rebuild this run (JSON-serialisable; ``dims = 2``)."""
        config: dict[str, Any] = {
            "dims": 2,
            "parameters": self._param_dict,
            "parameters_kind": self._param_kind,
            "grid": {"L": list(self.L), "dx": list(self.dx) if _is_pair(self.dx) else self.dx,
                     "base": self.base},
            "times": self.times.tolist(),
            "seed": self.seed,
            "noise": self.noise,
            "initial": self.initial.tolist() if self.initial_kind == "given" else None,
            "rtol": self.rtol,
            "atol": self.atol,
            "solver": self.solver,
            "solver_options": self.solver_options,
            "checkpoint_interval": self.checkpoint_interval,
            "couple_modulus": self.couple_modulus,
            "version": __version__,
        }
        if self.scheme != DEFAULT_SCHEME:
            config["scheme"] = self.scheme
            config.update(self.scheme_settings)
        if self.observers:
            config["observers"] = ObserverSet2D(self.observers).describe()
        return config

    @classmethod
    def from_config(cls, config: Mapping[str, Any], output: str | os.PathLike | None = None,
                    progress: bool | None = None,
                    observers: Sequence[Observer] | None = None, **extra: Any) -> "Simulation2D":
        """Rebuild a run from :meth:`config` output (with its user observers, if any)."""
        params: Any = dict(config["parameters"])
        if config.get("parameters_kind") == "Parameters":
            params = Parameters.from_dict(params)
        grid = config["grid"]
        scheme = config.get("scheme", DEFAULT_SCHEME)
        settings = {**get_scheme(scheme).recorded_defaults,
                    **{name: config[name] for name in scheme_settings() if name in config}}
        return cls(
            params, L=tuple(grid["L"]), dx=tuple(grid["dx"]) if _is_pair(grid["dx"]) else grid["dx"],
            base=grid["base"], times=np.asarray(config["times"], dtype=float),
            seed=config["seed"], noise=config["noise"], initial=config["initial"],
            rtol=config["rtol"], atol=config["atol"], solver=config["solver"],
            solver_options=config["solver_options"], output=output,
            checkpoint_interval=config["checkpoint_interval"], progress=progress,
            observers=observers,
            couple_modulus=config.get("couple_modulus", DEFAULT_COUPLE_MODULUS),
            scheme=scheme, **settings, **extra,
        )

    @classmethod
    def resume(cls, output: str | os.PathLike, progress: bool | None = None,
               observers: Sequence[Observer] | None = None) -> xr.Dataset:
        """Continue an interrupted 2D run writing to ``output`` (bit-identical); its dataset."""
        run = RunDirectory2D(output)
        if not run.exists():
            if Path(output).exists():
                return open_run(output)  # already finished
            raise FileNotFoundError(f"no interrupted run to resume at {output} (no {run.path})")
        sim = cls.from_config(run.config(), output=output, progress=progress, observers=observers)
        return sim.run(resume=True)

    # ------------------------------------------------------------------ running
    def _attrs(self, status: str, stats: Mapping[str, float], message: str = "") -> dict[str, Any]:
        g = self.grid
        attrs: dict[str, Any] = {
            "title": "gelphase 2D simulation",
            "gelphase_version": __version__,
            "status": status,
            "error": message,
            "dims": 2,
            "base": self.base,
            "Fbar": np.asarray(self.disc.Fbar, dtype=float),
            "couple_modulus": self.couple_modulus,
            "scheme": self.scheme,
            "J_mean": self.disc.J_mean,
            "L1": g.L1,
            "L2": g.L2,
            "N1": g.N1,
            "N2": g.N2,
            "dx1": g.spacing[0],
            "dx2": g.spacing[1],
            "t_end": self.t_end,
            "seed": -1 if self.seed is None else self.seed,
            "noise": self.noise,
            "initial": self.initial_kind,
            "solver": self.solver,
            "rtol": self.rtol,
            "atol": self.atol,
            "max_order": int(self.solver_options.get("max_order", self.disc.max_order)),
            "parameters": json.dumps(self.disc.values, sort_keys=True, default=_plain),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        attrs.update({k: _attr_value(v) for k, v in self.scheme_settings.items()})
        attrs.update({k: _attr_value(v) for k, v in self.disc.values.items()})
        attrs.update({f"stats_{k}": v for k, v in stats.items()})
        return attrs

    def _integrator_options(self) -> dict[str, Any]:
        return dict(rtol=self.rtol, atol=self.atol, **self.solver_options)

    def initial_state(self) -> NDArray:
        """The consistent initial state ``(P J, u1, u2, p)``, shape ``(N1, N2, 4)``.

        Raises :class:`~gelphase.twod.integrator.ConsistencyError` if no equilibrium is found.
        """
        return initial_state(self.disc, initial_swelling(self.disc, self.initial))

    def _checkpoint(self, run: RunDirectory2D, next_index: int, integ: KrylovNDF) -> None:
        state: dict[str, Any] = {"next_index": np.int64(next_index), "integrator": np.str_(integ.name)}
        for key, value in integ.checkpoint_state().items():
            state[f"integrator_{key}"] = np.asarray(value)
        for key, value in self.disc.checkpoint_state().items():
            state[f"preconditioner_{key}"] = np.asarray(value)
        run.write_checkpoint(state)

    def _restore(self, checkpoint: Mapping[str, Any]) -> KrylovNDF:
        name = str(checkpoint["integrator"]) if "integrator" in checkpoint else None
        if name != KrylovNDF.name:
            raise ValueError(
                f"the checkpoint in {self.output} holds no state of the {self.solver!r} integrator "
                f"({'another gelphase version' if name is None else repr(name)}): start the run afresh"
            )
        state = {k[11:]: v for k, v in checkpoint.items() if k.startswith("integrator_")}
        self.disc.restore_state({k[15:]: v for k, v in checkpoint.items()
                                 if k.startswith("preconditioner_")})
        return KrylovNDF.restore(self.disc, state, **self._integrator_options())

    def _check_resumable(self, run: RunDirectory2D) -> None:
        recorded = run.config().get("observers", [])
        given = self.config().get("observers", [])
        if recorded != given:
            def names(items: list[dict[str, Any]]) -> str:
                return ", ".join(f"{o['name']} (interval {o['interval']})" for o in items) or "none"

            raise ParameterError(
                f"observers = [{names(given)}] do not match the run at {run.output}, started with "
                f"observers [{names(recorded)}]: resume with the same observers "
                "(Simulation2D.resume(output, observers=...))"
            )

    def _assemble(self, run: RunDirectory2D, status: str, stats: Mapping[str, float],
                  observers: ObserverSet2D, message: str = "") -> Path:
        return assemble_2d(run, self.grid.X, self.grid.Y, self._attrs(status, stats, message),
                           observers.variables())

    def _fail(self, run: RunDirectory2D, stats: Mapping[str, float], tmpdir: Any, t: float,
              h: float, reason: str, message: str, observers: ObserverSet2D,
              observer: str | None = None) -> SimulationError:
        path = self._assemble(run, "failed", stats, observers, message)
        ds = open_run(path)
        run.remove()
        if tmpdir is not None:
            tmpdir.cleanup()
        return SimulationError(t, h, reason, None if tmpdir else path, ds, observer=observer)

    def run(self, resume: bool = False) -> xr.Dataset:
        """Run (or, with ``resume=True``, continue) the simulation; returns the dataset.

        Raises
        ------
        SimulationError
            When the integrator cannot continue (or no mechanical equilibrium is found for the
            initial state), or an observer fails: it says when and why; the output up to then
            is kept (``error.output``, ``error.dataset``).
        """
        tmpdir = None
        output = self.output
        if output is None:
            tmpdir = tempfile.TemporaryDirectory(prefix="gelphase-")
            output = Path(tmpdir.name) / "run.nc"
        run = RunDirectory2D(output)
        checkpoint = run.read_checkpoint() if (resume and run.exists()) else None
        observers = ObserverSet2D(self.observers, self.progress)
        if checkpoint is None:
            run.create(self.config())
            start = 0
            try:
                z0 = self.initial_state()
            except ConsistencyError as exc:
                raise self._fail(run, {}, tmpdir, 0.0, math.nan,
                                 f"no mechanical equilibrium for the initial state: {exc}",
                                 f"initial state: {exc}", observers) from exc
            integ = KrylovNDF(self.disc, 0.0, z0, **self._integrator_options())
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
        last_checkpoint = _time.perf_counter()
        observers.start(self.times, start)
        try:
            for k in range(start, self.times.size):
                t = float(self.times[k])
                z = integ.advance(t)
                state = ObservedState2D(t, k, z, self.disc, step_size=integ.step_size,
                                        stats=dataclasses.replace(integ.stats))
                values = observers.observe(state)
                fields = {"phi": state.phi, "x": state.x, "y": state.y, "p": state.p}
                run.write_row(k, t, fields, values)
                now = _time.perf_counter()
                if k == self.times.size - 1 or now - last_checkpoint >= self.checkpoint_interval:
                    self._checkpoint(run, k + 1, integ)
                    last_checkpoint = now
        except IntegrationError as exc:
            integ.stats.factorizations = self.disc.factorisations
            raise self._fail(run, integ.stats.as_dict(), tmpdir, exc.t, exc.h, exc.reason,
                             str(exc), observers) from exc
        except ObserverError as exc:
            integ.stats.factorizations = self.disc.factorisations
            cause = exc if exc.__cause__ is None else exc.__cause__
            raise self._fail(run, integ.stats.as_dict(), tmpdir, exc.t, integ.step_size,
                             f"observer {exc.observer!r} {exc.reason}", str(exc), observers,
                             observer=exc.observer) from cause
        finally:
            observers.finish()
        integ.stats.factorizations = self.disc.factorisations
        path = self._assemble(run, "complete", integ.stats.as_dict(), observers)
        run.remove()
        ds = open_run(path)
        if tmpdir is not None:
            tmpdir.cleanup()
        return ds


def simulate(params: Parameters | Mapping[str, Any], *, L: Sequence[float],
             dx: float | Sequence[float] = 0.5, t_end: float | None = None,
             times: ArrayLike | None = None, seed: int | None = 0, noise: float = 1e-3,
             base: str = "isotropic", initial: ArrayLike | None = None, rtol: float = 1e-6,
             atol: float = 1e-8, **options: Any) -> xr.Dataset:
    """Simulate the 2D model on the reference cell ``L = (L1, L2)`` from noise (or ``initial``).

    Returns an :class:`xarray.Dataset` with dimensions ``(time, X, Y)``: reference coordinates
    ``X``, ``Y``; fields ``phi``, ``x``, ``y`` (current positions), ``p``; scalars per output
    time ``free_energy``, ``solvent_volume``, ``network_mass``, ``mechanical_residual``,
    ``step_size``, ``steps`` and any user observers; attributes with the parameters, base state,
    ``Fbar``, ``L1``, ``L2``, ``N1``, ``N2``, integrator statistics and status. Further keyword
    options are those of :class:`Simulation2D` (``output``, ``solver_options``,
    ``checkpoint_interval``, ``progress``, ``observers``, ``solver``).

    Examples
    --------
    >>> from gelphase.twod import simulate
    >>> ds = simulate(dict(phi_mean=0.4, chi=3, G=0.05, K=0.05, ell=1), L=(8, 8),
    ...               t_end=5, progress=False)
    >>> ds.phi.dims
    ('time', 'X', 'Y')
    """
    sim = Simulation2D(params, L=L, dx=dx, t_end=t_end, times=times, seed=seed, noise=noise,
                       base=base, initial=initial, rtol=rtol, atol=atol, **options)
    return sim.run()
