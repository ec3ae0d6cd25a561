"""Sweep files: the validated :class:`SweepSpec`, its axes and points, and the seeds of its runs.

Sweep file (TOML)::

    [sweep]
    name = "pattern-length"       # optional (default: the file name)
    realisations = 100            # runs per parameter point
    seed = 2025                   # root seed of every run's initial noise

    [parameters]                  # base values (fields of gelphase.Parameters)
    phi_mean = 0.4
    chi = 3.0
    ell = 2.0

    [axes]                        # varied values; points = Cartesian product, in this order
    "G=K" = [0.001, 0.01, 0.03]   # a tied axis: G and K take the same value
    ell = [0.0, 1.0, 2.0, 5.0]    # an axis overrides the base value
    flux = ["A", "B"]

    [grid]
    L = 20000.0
    dx = 0.5

    [time]
    t_end = 1e8
    per_decade = 10               # log-spaced output times (plus t = 0); or times = [...]
    field_times = [1e4, 1e6]      # times at which phi and sigma are kept (the last always is)

    [initial]
    noise = 1e-3

    [solver]                      # as in a run file (a sweep over 2D runs: [grid] L = [L1, L2],
                                  # base = ...; [parameters] stress = "variational")
    name = "bdf"
    rtol = 1e-6
    atol = 1e-8
    checkpoint_interval = 600.0
    fast_forward = true           # the default in a sweep (a run file's is false); or a table
                                  # [solver.fast_forward] of options (gelphase.fastforward)

Every validation error becomes a :class:`~gelphase.ParameterError` naming key, value and range.

Fast-forward. Unlike a single run, a sweep fast-forwards its arrested runs by default
(:class:`SweepSolver`, ``[solver] fast_forward = true``): a run whose pattern has stopped changing
and whose nearby steady state is certified linearly stable fills its remaining output times with
that state (:mod:`gelphase.fastforward`; the run file says so in its attribute
``fast_forwarded_from``). ``fast_forward = false`` integrates every run to the end. The decision
depends on the run alone, so the results do not depend on the number of workers either.

Seeds. The initial noise of run ``r`` at a parameter point is drawn with the integer seed
``SeedSequence(root, spawn_key=(h1, h2, r)).generate_state(1, uint64)[0] >> 1``, where ``h1, h2``
are the first 32 and the next 16 bits of the point's identifier (a hash of all its parameter
values). A run's
seed, and so its result, depends only on the root seed, its parameter values and its
realisation number: not on the order of the axes, on other points, on the number of workers or
on the order in which runs are executed. Extending a sweep (more axis values, more
realisations) keeps every finished run valid.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    ValidationError,
    field_validator,
    model_validator,
)

from ..config import GridConfig, SolverConfig, check_dimensions
from ..twod.integrator import SOLVERS_2D
from ..twod.schemes import scheme_settings
from ..parameters import ParameterError, Parameters, numeric_parameters, parameter_specs
from ..simulation import default_output_times
from .run import RunTask

__all__ = ["SweepSpec", "SweepSolver", "Axis", "SweepPoint", "load_sweep", "parse_sweep", "point_id",
           "run_seed"]

_PARAMETER_NAMES = tuple(parameter_specs())
_NUMERIC_PARAMETERS = numeric_parameters()


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class SweepTable(_Strict):
    """The ``[sweep]`` table: name, number of realisations and root seed."""

    name: str = ""
    realisations: int = Field(ge=1, le=1_000_000, description="runs per parameter point")
    seed: int = Field(ge=0, description="root seed of numpy.random.SeedSequence")


class SweepTime(_Strict):
    """The ``[time]`` table: final time, output times and the times at which fields are kept."""

    t_end: float | None = Field(None, gt=0, allow_inf_nan=False)
    per_decade: int = Field(10, ge=1, le=1000)
    t_first: float = Field(1.0, gt=0, allow_inf_nan=False)
    times: list[float] | None = None
    field_times: Any = Field(default_factory=list)

    @field_validator("field_times", mode="before")
    @classmethod
    def _field_times(cls, v: Any) -> Any:
        if v == "all":
            return v
        if isinstance(v, (list, tuple)) and all(
            isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) for t in v
        ):
            return [float(t) for t in v]
        raise ParameterError(
            f"[time] field_times = {v!r}: give a list of output times at which phi and sigma "
            "are kept (the last output time always is), or \"all\""
        )


class SweepSolver(SolverConfig):
    """The ``[solver]`` table of a sweep: a run file's (:class:`gelphase.config.SolverConfig`),
    except that ``fast_forward`` defaults to True (arrested runs are fast-forwarded) for 1D runs;
    2D runs have no fast-forward (the default is False for them)."""

    fast_forward: StrictBool | dict[str, Any] = True


class SweepInitial(_Strict):
    """The ``[initial]`` table: amplitude of the initial noise (the seeds come from the sweep)."""

    noise: float = Field(1e-3, ge=0, allow_inf_nan=False)


@dataclasses.dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Attributes
    ----------
    key : str
        The key as written in ``[axes]``, e.g. ``"chi"`` or ``"G=K"``.
    fields : tuple of str
        Parameter names set by the axis (several for a tied axis); the first names the
        dimension of the collated dataset, the others become coordinates along it.
    values : tuple
        The values, in the order given.
    """

    key: str
    fields: tuple[str, ...]
    values: tuple[Any, ...]

    @property
    def dim(self) -> str:
        return self.fields[0]

    def __len__(self) -> int:
        return len(self.values)


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """One parameter point of a sweep.

    Attributes
    ----------
    index : tuple of int
        Position along each axis.
    coords : dict
        Axis dimension -> value.
    parameters : Parameters
        The full parameter set.
    id : str
        Stable identifier (:func:`point_id`), the name of the point's directory.
    """

    index: tuple[int, ...]
    coords: dict[str, Any]
    parameters: Parameters
    id: str


def point_id(params: Parameters) -> str:
    """Stable identifier of a parameter point: ``"p"`` + 12 hex digits of a SHA-256.

    The hash is taken over the canonical JSON text of all fields of ``params`` (sorted keys,
    shortest round-trip floats), so it is the same on every machine and in every sweep.
    """
    text = json.dumps(params.to_dict(), sort_keys=True, separators=(",", ":"))
    return "p" + hashlib.sha256(text.encode()).hexdigest()[:12]


def run_seed(root: int, pid: str, realisation: int) -> int:
    """Integer seed of the initial noise of realisation ``realisation`` at point ``pid``.

    ``SeedSequence(root, spawn_key=(h1, h2, realisation))``, with ``h1, h2`` the first 32 and the
    next 16 bits of the 48-bit point identifier, generates one 64-bit word; it is shifted right by one bit so that the
    seed fits a signed 64-bit netCDF attribute. Independent of scheduling by construction.
    """
    digest = pid[1:]
    words = (int(digest[:8], 16), int(digest[8:12], 16))
    ss = np.random.SeedSequence(int(root), spawn_key=(*words, int(realisation)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _format_value(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


class SweepSpec(_Strict):
    """A validated sweep file (see the module documentation for the format).

    Construct with :func:`load_sweep` (TOML file) or :func:`parse_sweep` (dictionaries); both
    turn every validation error into a :class:`~gelphase.ParameterError` naming key and value.
    """

    sweep: SweepTable
    parameters: dict[str, Any] = Field(default_factory=dict)
    axes: dict[str, list[Any]] = Field(default_factory=dict)
    grid: GridConfig
    time: SweepTime
    initial: SweepInitial = SweepInitial()
    solver: SweepSolver = SweepSolver()

    # ------------------------------------------------------------------ validation
    @field_validator("axes", mode="before")
    @classmethod
    def _axes(cls, axes: Any) -> Any:
        if not isinstance(axes, dict):
            raise ParameterError(f"[axes] must be a table of lists, got {axes!r}")
        seen: dict[str, str] = {}
        for key, values in axes.items():
            fields = [name.strip() for name in str(key).split("=")]
            for name in fields:
                if name not in _PARAMETER_NAMES:
                    hint = difflib.get_close_matches(name, _PARAMETER_NAMES, n=1)
                    raise ParameterError(
                        f"[axes] {key!r}: unknown parameter {name!r}"
                        + (f" (did you mean {hint[0]!r}?)" if hint else "")
                        + f"; valid names are {', '.join(_PARAMETER_NAMES)}"
                    )
                if name in seen:
                    raise ParameterError(
                        f"[axes] {key!r}: parameter {name!r} is already varied by axis {seen[name]!r}"
                    )
                seen[name] = key
            if len(fields) > 1 and any(name not in _NUMERIC_PARAMETERS for name in fields):
                raise ParameterError(
                    f"[axes] {key!r}: only numeric parameters can be tied "
                    f"({', '.join(_NUMERIC_PARAMETERS)})"
                )
            if not isinstance(values, list):
                raise ParameterError(f"[axes] {key} = {values!r}: an axis is a list of values")
            if len(values) == 0:
                raise ParameterError(f"[axes] {key} = []: an axis needs at least one value")
            for value in values:
                if fields[0] in _NUMERIC_PARAMETERS:
                    if isinstance(value, bool) or not isinstance(value, (int, float)):
                        raise ParameterError(
                            f"[axes] {key} contains {value!r}, which is not a real number"
                        )
                elif not isinstance(value, str):
                    raise ParameterError(f"[axes] {key} contains {value!r}, which is not a string")
            normalised = [float(v) if fields[0] in _NUMERIC_PARAMETERS else v for v in values]
            duplicates = sorted({_format_value(v) for v in normalised if normalised.count(v) > 1})
            if duplicates:
                raise ParameterError(
                    f"[axes] {key} contains {', '.join(duplicates)} more than once"
                )
        return {key: [float(v) if isinstance(v, int) else v for v in values]
                for key, values in axes.items()}

    @field_validator("parameters", mode="before")
    @classmethod
    def _parameters(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            raise ParameterError(f"[parameters] must be a table, got {data!r}")
        unknown = [name for name in data if name not in _PARAMETER_NAMES]
        if unknown:
            hint = difflib.get_close_matches(unknown[0], _PARAMETER_NAMES, n=1)
            raise ParameterError(
                f"[parameters] unknown parameter {unknown[0]!r}"
                + (f" (did you mean {hint[0]!r}?)" if hint else "")
                + f"; valid names are {', '.join(_PARAMETER_NAMES)}"
            )
        return data

    @model_validator(mode="before")
    @classmethod
    def _no_fast_forward_in_2d(cls, data: Any) -> Any:
        """The sweep default ``fast_forward = true`` is a 1D one: 2D runs have none."""
        if isinstance(data, dict):
            grid = data.get("grid")
            solver = data.get("solver") or {}
            if (isinstance(grid, dict) and isinstance(grid.get("L"), (list, tuple))
                    and isinstance(solver, dict) and "fast_forward" not in solver):
                data = {**data, "solver": {**solver, "fast_forward": False}}
        return data

    @model_validator(mode="after")
    def _points_and_times(self) -> "SweepSpec":
        axes = self.axis_list
        # every single axis value against the base (other axes at their first value) ...
        first = {name: axis.values[0] for axis in axes for name in axis.fields}
        for axis in axes:
            for value in axis.values:
                data = {**self.parameters, **first, **{name: value for name in axis.fields}}
                try:
                    Parameters.from_dict(data)
                except ParameterError as exc:
                    if "missing required" in str(exc):
                        raise ParameterError(f"[parameters] {exc}") from None
                    raise ParameterError(
                        f"[axes] {axis.key} = {_format_value(value)}: {exc}"
                    ) from None
        # ... then every point (catches combinations; cheap)
        for values in itertools.product(*(axis.values for axis in axes)):
            data = dict(self.parameters)
            for axis, value in zip(axes, values):
                data.update({name: value for name in axis.fields})
            try:
                Parameters.from_dict(data)
            except ParameterError as exc:
                where = ", ".join(f"{a.key} = {_format_value(v)}" for a, v in zip(axes, values))
                table = "[parameters]" if not axes else f"[axes] point ({where}):"
                raise ParameterError(f"{table} {exc}") from None
        check_dimensions(self.grid, self.solver, self.time.field_times)
        eta = self.grid.couple_modulus
        if eta is not None and (isinstance(eta, bool) or not isinstance(eta, (int, float))
                                or not (math.isfinite(eta) and eta >= 0)):
            raise ParameterError(
                f"[grid] couple_modulus = {eta!r} is out of range: it must be a finite number >= 0"
            )
        times = self.output_times()
        if isinstance(self.time.field_times, list):
            for t in self.time.field_times:
                if not np.isclose(times, t, rtol=1e-9, atol=0.0).any():
                    shown = ", ".join(f"{s:g}" for s in times[:4]) + (
                        f", ..., {times[-1]:g}" if times.size > 4 else "")
                    raise ParameterError(
                        f"[time] field_times contains {t:g}, which is not an output time "
                        f"(output times: {shown})"
                    )
        return self

    # ------------------------------------------------------------------ derived
    @property
    def name(self) -> str:
        return self.sweep.name

    @property
    def realisations(self) -> int:
        return self.sweep.realisations

    @property
    def axis_list(self) -> list[Axis]:
        """The axes in file order."""
        return [
            Axis(key, tuple(name.strip() for name in key.split("=")), tuple(values))
            for key, values in self.axes.items()
        ]

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values along each axis."""
        return tuple(len(axis) for axis in self.axis_list)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def n_runs(self) -> int:
        return self.n_points * self.realisations

    def output_times(self) -> NDArray[np.float64]:
        """The output times of every run."""
        t = self.time
        if t.times is not None:
            arr = np.asarray(t.times, dtype=float)
            if arr.size == 0 or np.any(np.diff(arr) <= 0) or arr[0] < 0 or not np.all(np.isfinite(arr)):
                raise ParameterError(
                    f"[time] times = {t.times!r}: give increasing, finite times >= 0"
                )
            if t.t_end is not None:
                if arr[-1] > t.t_end * (1 + 1e-12):
                    raise ParameterError(f"[time] times extend to {arr[-1]:g}, beyond t_end = {t.t_end:g}")
                if arr[-1] < t.t_end:
                    arr = np.append(arr, t.t_end)
            if arr[-1] <= 0:
                raise ParameterError("[time] the last output time must be > 0")
            return arr
        if t.t_end is None:
            raise ParameterError("[time]: give t_end (and optionally per_decade, t_first) or times")
        return default_output_times(t.t_end, t.per_decade, t.t_first)

    def points(self) -> list[SweepPoint]:
        """Every parameter point, in canonical (row-major, file-order) order."""
        axes = self.axis_list
        out = []
        for index in itertools.product(*(range(len(a)) for a in axes)):
            data = dict(self.parameters)
            coords = {}
            for axis, i in zip(axes, index):
                value = axis.values[i]
                data.update({name: value for name in axis.fields})
                coords[axis.dim] = value
            params = Parameters.from_dict(data)
            out.append(SweepPoint(tuple(index), coords, params, point_id(params)))
        return out

    @property
    def dims(self) -> int:
        """1, or 2 for a sweep over 2D runs (``[grid] L = [L1, L2]``)."""
        return self.grid.dims

    def simulation_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :class:`gelphase.Simulation` shared by every run (of
        :class:`gelphase.twod.Simulation2D` for a sweep over 2D runs)."""
        times = self.output_times()
        ft = self.time.field_times
        if self.dims == 2:
            return dict(
                L=list(self.grid.L),
                dx=list(self.grid.dx) if isinstance(self.grid.dx, tuple) else self.grid.dx,
                base=self.grid.base or "isotropic",
                **{name: getattr(self.grid, name)
                   for name in ("couple_modulus", "scheme", *scheme_settings())
                   if getattr(self.grid, name) is not None},
                times=times.tolist(),
                noise=self.initial.noise,
                solver=SOLVERS_2D[0],
                rtol=self.solver.rtol,
                atol=self.solver.atol,
                solver_options=dict(self.solver.options),
                checkpoint_interval=self.solver.checkpoint_interval,
            )
        return dict(
            L=self.grid.L,
            dx=self.grid.dx,
            times=times.tolist(),
            field_times="all" if ft == "all" else list(ft),
            noise=self.initial.noise,
            solver=self.solver.name,
            rtol=self.solver.rtol,
            atol=self.solver.atol,
            solver_options=dict(self.solver.options),
            checkpoint_interval=self.solver.checkpoint_interval,
            fast_forward=self.solver.fast_forward,
        )

    def run_settings(self) -> dict[str, Any]:
        """The settings that every run of a sweep directory must share (all but points)."""
        data = self.model_dump(mode="json", include={"grid", "time", "initial", "solver"})
        data["seed"] = self.sweep.seed
        return data

    def tasks(self, directory: str | os.PathLike) -> list["RunTask"]:
        """One :class:`RunTask` per run, point by point (canonical order), realisation by realisation."""
        root = Path(directory).resolve()
        kwargs = self.simulation_kwargs()
        n_times = len(kwargs["times"])
        out = []
        for point in self.points():
            for r in range(self.realisations):
                seed = run_seed(self.sweep.seed, point.id, r)
                out.append(RunTask(
                    run_id=f"{point.id}/r{r:03d}",
                    point_id=point.id,
                    realisation=r,
                    parameters=point.parameters.to_dict(),
                    seed=seed,
                    output=str(root / "runs" / point.id / f"r{r:03d}.nc"),
                    simulation=kwargs,
                    attrs={
                        "sweep_name": self.name,
                        "point_id": point.id,
                        "realisation": r,
                        "root_seed": self.sweep.seed,
                    },
                    n_times=n_times,
                ))
        return out


def _format_errors(exc: ValidationError, source: str) -> str:
    lines = []
    for err in exc.errors():
        loc = [str(p) for p in err["loc"]]
        ctx_error = err.get("ctx", {}).get("error")
        if isinstance(ctx_error, ParameterError):
            lines.append(str(ctx_error))
            continue
        table, key = (loc[0], ".".join(loc[1:])) if len(loc) > 1 else ("", loc[0] if loc else "")
        if err["type"] == "extra_forbidden":
            known = list(_TABLE_KEYS.get(table, ())) if table else list(_TABLE_KEYS)
            hint = difflib.get_close_matches(key, known, n=1)
            where = f"[{table}]" if table else "the top level"
            lines.append(f"unknown key {key!r} in {where}" + (f" (did you mean {hint[0]!r}?)" if hint else ""))
        elif err["type"] == "missing":
            lines.append(f"missing table [{table or key}]" if not table else f"missing key {key!r} in [{table}]")
        else:
            where = f"[{table}] {key}" if table else key
            lines.append(f"{where} = {err.get('input')!r}: {err['msg'].lower()}")
    return f"{source}: " + "; ".join(dict.fromkeys(lines))


_TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "sweep": tuple(SweepTable.model_fields),
    "parameters": _PARAMETER_NAMES,
    "axes": _PARAMETER_NAMES,
    "grid": tuple(GridConfig.model_fields),
    "time": tuple(SweepTime.model_fields),
    "initial": tuple(SweepInitial.model_fields),
    "solver": tuple(SolverConfig.model_fields),
}


def parse_sweep(data: dict[str, Any], source: str = "sweep") -> SweepSpec:
    """Validate a sweep given as nested dictionaries (the tables of a sweep file).

    Raises
    ------
    ParameterError
        Naming every unknown key, missing key and bad value (with the allowed range).
    """
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        raise ParameterError(_format_errors(exc, source)) from None


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a TOML sweep file; its name defaults to the file name without suffix."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"sweep file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML: {exc}") from None
    spec = parse_sweep(data, source=str(path))
    if not spec.sweep.name:
        spec = spec.model_copy(update={"sweep": spec.sweep.model_copy(update={"name": path.stem})})
    return spec
