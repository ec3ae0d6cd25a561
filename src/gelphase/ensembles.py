"""Ensembles and parameter sweeps: sweep files, seeds, run files, manifest, Dask execution, collation.

A *sweep* runs the model at every point of a grid of parameter values (the Cartesian product of
its axes), several times per point with independent initial noise (*realisations*), and collates
the analysis time series of all runs into one :class:`xarray.Dataset` with ensemble statistics.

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

    [solver]                      # as in a run file
    name = "bdf"
    rtol = 1e-6
    atol = 1e-8
    checkpoint_interval = 600.0

Seeds. The initial noise of run ``r`` at a parameter point is drawn with the integer seed
``SeedSequence(root, spawn_key=(h1, h2, r)).generate_state(1, uint64)[0] >> 1``, where ``h1, h2``
are the first 32 and the next 16 bits of the point's identifier (a hash of all its parameter
values). A run's
seed, and so its result, depends only on the root seed, its parameter values and its
realisation number: not on the order of the axes, on other points, on the number of workers or
on the order in which runs are executed. Extending a sweep (more axis values, more
realisations) keeps every finished run valid.

Directory layout::

    DIR/sweep.json                 the validated sweep (later starts must agree on the run settings)
    DIR/manifest.json              finished runs: status, message, file size (rewritten atomically)
    DIR/runs/<point>/point.json    the point's parameter values
    DIR/runs/<point>/r000.nc       one run: a self-describing netCDF file (gelphase.simulation)
    DIR/runs/<point>/r000.log      one JSON line per attempt (start, resume, complete, failed, skip)
    DIR/runs/<point>/.r000.lock    lock held by the process working on the run
    DIR/collated.nc                written by :func:`collate`

A run is *done* when its netCDF file exists and opens with status ``complete`` or ``failed``
(a run that stopped with :class:`~gelphase.SimulationError`). A ``r000.nc.parts`` directory
without the file is an interrupted run; it is continued from its checkpoint (bit-identically
with the ``bdf`` integrator). A file that does not open, or does not belong to the run, is
removed and the run redone. The manifest is a summary for quick restarts and for messages;
the run files are the truth.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import difflib
import hashlib
import itertools
import json
import math
import os
import socket
import time as _time
import tomllib
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import xarray as xr
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from . import __version__
from .config import GridConfig, SolverConfig
from .io import RunDirectory
from .parameters import ParameterError, Parameters
from .simulation import Simulation, SimulationError, default_output_times

__all__ = [
    "SweepSpec",
    "Axis",
    "SweepPoint",
    "RunTask",
    "RunState",
    "SweepStatus",
    "Manifest",
    "load_sweep",
    "parse_sweep",
    "point_id",
    "run_seed",
    "inspect_run",
    "run_one",
    "local_cluster",
    "run_sweep",
    "sweep_status",
    "load_sweep_directory",
    "collate",
    "run_logs",
    "ANALYSIS_NAMES",
]

#: time series of each run that :func:`collate` gathers
ANALYSIS_NAMES: tuple[str, ...] = (
    "droplet_count",
    "mean_droplet_size",
    "pattern_length",
    "peak_wavelength",
    "free_energy",
    "mass",
)
_PARAMETER_NAMES = tuple(f.name for f in dataclasses.fields(Parameters))
_NUMERIC_PARAMETERS = ("phi_mean", "chi", "G", "K", "ell", "phi0")
_DONE = ("complete", "failed")
_STATUS_CODES = {"missing": 0, "complete": 1, "failed": 2}


# =========================================================================== sweep file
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
    solver: SolverConfig = SolverConfig()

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

    def simulation_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :class:`gelphase.Simulation` shared by every run."""
        times = self.output_times()
        ft = self.time.field_times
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


# =========================================================================== one run
@dataclasses.dataclass(frozen=True)
class RunTask:
    """Everything a worker needs to compute one run (small, picklable, JSON-able)."""

    run_id: str
    point_id: str
    realisation: int
    parameters: dict[str, Any]
    seed: int
    output: str
    simulation: dict[str, Any]
    attrs: dict[str, Any]
    n_times: int


class RunState(NamedTuple):
    """State of one run on disk.

    Attributes
    ----------
    state : str
        ``"complete"`` or ``"failed"`` (done), ``"interrupted"`` (a ``.parts`` directory and no
        final file), ``"corrupt"`` (a final file that does not open or does not belong to the
        run) or ``"pending"`` (nothing on disk).
    message : str
        The error message of a failed run, or what is wrong with a corrupt file.
    bytes : int
        Size of the final file (0 if there is none).
    """

    state: str
    message: str = ""
    bytes: int = 0

    @property
    def done(self) -> bool:
        return self.state in _DONE


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value.item()
    return value


def inspect_run(path: str | os.PathLike, *, seed: int | None = None,
                n_times: int | None = None) -> RunState:
    """The state of the run whose final file is ``path`` (see :class:`RunState`).

    A final file counts as done only if it opens, has status ``complete`` or ``failed``, holds
    the analysis time series, carries the expected ``seed`` (when given) and, when complete,
    ``n_times`` output times (when given).
    """
    import h5netcdf

    path = Path(path)
    if path.exists():
        size = path.stat().st_size
        try:
            with h5netcdf.File(path, "r") as f:
                status = str(_decode(f.attrs.get("status", "")))
                error = str(_decode(f.attrs.get("error", "")))
                file_seed = int(_decode(f.attrs.get("seed", -1)))
                nt = f.dimensions["time"].size
                missing = [name for name in ANALYSIS_NAMES if name not in f.variables]
        except Exception as exc:  # noqa: BLE001 - any failure to read means "redo"
            return RunState("corrupt", f"{path.name} does not open: {type(exc).__name__}: {exc}", size)
        if status not in _DONE:
            return RunState("corrupt", f"{path.name} has status {status!r}", size)
        if missing:
            return RunState("corrupt", f"{path.name} lacks {', '.join(missing)}", size)
        if seed is not None and file_seed != seed:
            return RunState("corrupt", f"{path.name} has seed {file_seed}, expected {seed}", size)
        if status == "complete" and n_times is not None and nt != n_times:
            return RunState("corrupt", f"{path.name} has {nt} output times, expected {n_times}", size)
        return RunState(status, error, size)
    if RunDirectory(path).exists():
        return RunState("interrupted")
    return RunState("pending")


class _SweepRun(Simulation):
    """A :class:`~gelphase.Simulation` whose output file also records its place in the sweep."""

    def __init__(self, *args: Any, sweep_attrs: dict[str, Any], **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.sweep_attrs = dict(sweep_attrs)

    def _attrs(self, status: str, stats: dict[str, float], message: str = "") -> dict[str, Any]:
        attrs = super()._attrs(status, stats, message)
        attrs.update(self.sweep_attrs)
        return attrs


@contextlib.contextmanager
def _run_lock(output: Path):
    """Exclusive lock on one run, held while a process inspects, computes or cleans it.

    Guards against two processes working on the same run (a task executed twice by the
    scheduler, a worker orphaned by a killed driver, two drivers on one directory). The lock is
    released by the kernel when its holder dies. File systems without ``flock`` work unlocked.
    """
    try:
        import fcntl
    except ImportError:  # not a POSIX system
        fcntl = None

    path = output.with_name(f".{output.stem}.lock")
    with open(path, "a") as fh:
        locked = False
        try:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_EX)
                locked = True
        except OSError:
            pass
        try:
            yield
        finally:
            if locked:
                fcntl.flock(fh, fcntl.LOCK_UN)


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return get_worker().address
    except Exception:  # noqa: BLE001 - not on a Dask worker
        return ""


def _log(output: Path, event: str, message: str = "", **extra: Any) -> None:
    record = {
        "time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds"),
        "event": event,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "worker": _worker_name(),
    }
    if message:
        record["message"] = message
    record.update(extra)
    with open(output.with_suffix(".log"), "a") as fh:
        fh.write(json.dumps(record) + "\n")


def _remove_leftovers(output: Path) -> None:
    RunDirectory(output).remove()
    output.with_name(output.name + ".tmp").unlink(missing_ok=True)


def _same_config(parts: RunDirectory, sim: Simulation) -> bool:
    try:
        return parts.config() == json.loads(json.dumps(sim.config()))
    except Exception:  # noqa: BLE001 - unreadable configuration: start afresh
        return False


def run_one(task: RunTask) -> dict[str, Any]:
    """Compute one run of a sweep unless it is done; the unit of work of a Dask task.

    Idempotent: a finished run (final file complete or failed) is never recomputed, an
    interrupted one is resumed from its checkpoint, a corrupt file is removed and the run redone.
    A :class:`~gelphase.SimulationError` is an outcome, not an error: the run is recorded as
    failed with its message. Any other exception propagates (and the scheduler retries).

    Returns
    -------
    dict
        ``run``, ``status`` ("complete"/"failed"), ``error`` (message), ``bytes`` (file size),
        ``wall_time`` (seconds spent here), ``computed`` (False if it was already done),
        ``host``, ``pid``, ``worker``.
    """
    start = _time.perf_counter()
    output = Path(task.output)
    output.parent.mkdir(parents=True, exist_ok=True)
    computed = False
    with _run_lock(output):
        state = inspect_run(output, seed=task.seed, n_times=task.n_times)
        if state.done:
            _remove_leftovers(output)
            _log(output, "skip", status=state.state)
        else:
            if state.state == "corrupt":
                _log(output, "corrupt", state.message)
                output.unlink()
            output.with_name(output.name + ".tmp").unlink(missing_ok=True)
            sim = _SweepRun(
                Parameters.from_dict(task.parameters), output=output, seed=task.seed,
                progress=False, sweep_attrs=task.attrs, **task.simulation,
            )
            parts = RunDirectory(output)
            resume = parts.exists() and _same_config(parts, sim) and parts.read_checkpoint() is not None
            if parts.path.exists() and not resume:
                parts.remove()
            _log(output, "resume" if resume else "start")
            computed = True
            try:
                sim.run(resume=resume)
            except SimulationError:
                pass  # the failed run's file holds the message
            except Exception as exc:
                if not resume:
                    raise
                # an unusable checkpoint (e.g. written by another gelphase version): start afresh
                _log(output, "restart", f"resume failed: {type(exc).__name__}: {exc}")
                parts.remove()
                output.with_name(output.name + ".tmp").unlink(missing_ok=True)
                try:
                    sim.run()
                except SimulationError:
                    pass
            state = inspect_run(output, seed=task.seed, n_times=task.n_times)
            if not state.done:
                raise RuntimeError(f"run {task.run_id} ended without a valid output file: {state.message}")
            _log(output, state.state, state.message)
    return {
        "run": task.run_id,
        "status": state.state,
        "error": state.message,
        "bytes": state.bytes,
        "wall_time": _time.perf_counter() - start,
        "computed": computed,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "worker": _worker_name(),
    }


# =========================================================================== directory, manifest
def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class Manifest:
    """``DIR/manifest.json``: the runs known to be done (or to have raised an error).

    Entries map a run id (``"<point>/r000"``) to ``status`` ("complete", "failed" or "error"),
    ``error`` (message), ``bytes`` (file size), ``wall_time`` and ``worker``. The file is
    rewritten atomically, at most every ``interval`` seconds while a sweep runs and at its end;
    losing an update costs nothing, since the run files are checked when it is missing.
    """

    def __init__(self, directory: str | os.PathLike, interval: float = 1.0) -> None:
        self.path = Path(directory) / "manifest.json"
        self.interval = float(interval)
        self.runs: dict[str, dict[str, Any]] = {}
        self._dirty = False
        self._saved = 0.0
        try:
            self.runs = dict(json.loads(self.path.read_text()).get("runs", {}))
        except (FileNotFoundError, ValueError, AttributeError):
            self.runs = {}

    def record(self, run: str, status: str, error: str = "", bytes: int = 0,
               wall_time: float | None = None, worker: str = "") -> None:
        entry = {"status": status, "error": error, "bytes": int(bytes)}
        if wall_time is not None:
            entry["wall_time"] = round(float(wall_time), 6)
        if worker:
            entry["worker"] = worker
        old = self.runs.get(run)
        if old is None or any(old.get(k) != v for k, v in entry.items() if k not in ("wall_time", "worker")):
            self.runs[run] = entry
            self._dirty = True

    def forget(self, run: str) -> None:
        if self.runs.pop(run, None) is not None:
            self._dirty = True

    def save(self, force: bool = False) -> None:
        now = _time.monotonic()
        if not self._dirty or (not force and now - self._saved < self.interval):
            return
        counts: dict[str, int] = {}
        for entry in self.runs.values():
            counts[entry["status"]] = counts.get(entry["status"], 0) + 1
        data = {
            "updated": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "counts": counts,
            "runs": dict(sorted(self.runs.items())),
        }
        _atomic_write_text(self.path, json.dumps(data, indent=1))
        self._dirty = False
        self._saved = now


def load_sweep_directory(directory: str | os.PathLike) -> SweepSpec:
    """The sweep stored in a sweep directory (``DIR/sweep.json``)."""
    path = Path(directory) / "sweep.json"
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ParameterError(f"{directory} is not a sweep directory (no sweep.json)") from None
    return parse_sweep(data, source=str(path))


def _flat(data: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(_flat(value, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: data}


def _prepare_directory(spec: SweepSpec, directory: Path) -> None:
    """Check ``directory`` against ``spec`` and write ``sweep.json`` and every ``point.json``."""
    stored_path = directory / "sweep.json"
    if stored_path.exists():
        stored = load_sweep_directory(directory)
        old, new = _flat(stored.run_settings()), _flat(spec.run_settings())
        diff = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
        if diff:
            shown = "; ".join(f"{k}: {new.get(k)!r} here, {old.get(k)!r} there" for k in diff[:5])
            raise ParameterError(
                f"{directory} holds a sweep with different run settings ({shown}): "
                "use a new output directory (axes and realisations may change, nothing else)"
            )
    (directory / "runs").mkdir(parents=True, exist_ok=True)
    text = json.dumps(spec.model_dump(mode="json"), indent=2)
    if not stored_path.exists() or stored_path.read_text() != text:
        _atomic_write_text(stored_path, text)
    for point in spec.points():
        path = directory / "runs" / point.id / "point.json"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            _atomic_write_text(path, json.dumps(
                {"point_id": point.id, "coords": point.coords, "parameters": point.parameters.to_dict()},
                indent=2,
            ))


def _preflight(spec: SweepSpec) -> None:
    """Build the first run and its integrator once, so bad run settings fail before any run."""
    task = spec.tasks("/nonexistent")[0]
    sim = Simulation(Parameters.from_dict(task.parameters), seed=task.seed, progress=False,
                     **task.simulation)
    try:
        sim.integrator_class(sim.disc, 0.0, sim.disc.consistent_state(sim.initial),
                             rtol=sim.rtol, atol=sim.atol, **sim.solver_options)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"[solver] options = {sim.solver_options!r}: {exc}") from None


def _scan(tasks: Sequence[RunTask], manifest: Manifest, update: bool) -> dict[str, RunState]:
    """State of every run; files the manifest vouches for (same size) are not opened."""
    states = {}
    for task in tasks:
        entry = manifest.runs.get(task.run_id)
        path = Path(task.output)
        if entry and entry.get("status") in _DONE:
            try:
                size = path.stat().st_size
            except FileNotFoundError:
                size = -1
            if size == entry.get("bytes"):
                states[task.run_id] = RunState(entry["status"], entry.get("error", ""), size)
                continue
        state = inspect_run(path, seed=task.seed, n_times=task.n_times)
        states[task.run_id] = state
        if update:
            if state.done:
                manifest.record(task.run_id, state.state, state.message, state.bytes)
            elif entry and entry.get("status") in _DONE:
                manifest.forget(task.run_id)
    return states


# =========================================================================== status
@dataclasses.dataclass
class SweepStatus:
    """State of every run of a sweep directory.

    Attributes
    ----------
    directory : pathlib.Path
    spec : SweepSpec
    states : dict
        Run id -> :class:`RunState`, in canonical order.
    errors : dict
        Run id -> message, for runs not done whose last attempt raised an exception other than
        :class:`~gelphase.SimulationError` (they are attempted again by the next ``sweep``).
    """

    directory: Path
    spec: SweepSpec
    states: dict[str, RunState]
    errors: dict[str, str]

    @property
    def total(self) -> int:
        return len(self.states)

    def count(self, state: str) -> int:
        return sum(1 for s in self.states.values() if s.state == state)

    @property
    def complete(self) -> int:
        return self.count("complete")

    @property
    def failed(self) -> int:
        return self.count("failed")

    @property
    def done(self) -> int:
        return self.complete + self.failed

    @property
    def finished(self) -> bool:
        """True when every run is done (complete or failed)."""
        return self.done == self.total

    def failed_runs(self) -> dict[str, str]:
        """Run id -> message of every run that stopped with a SimulationError."""
        return {run: s.message for run, s in self.states.items() if s.state == "failed"}

    def summary(self, runs: bool = False) -> str:
        """Human-readable report: counts, failed runs with messages, errors."""
        spec = self.spec
        axes = ", ".join(f"{a.key} ({len(a)})" for a in spec.axis_list) or "none"
        lines = [
            f"sweep {spec.name!r} in {self.directory}",
            f"  {spec.n_points} parameter point(s) x {spec.realisations} realisation(s) = "
            f"{self.total} runs; axes: {axes}; root seed {spec.sweep.seed}",
            f"  complete {self.complete}, failed {self.failed}, interrupted {self.count('interrupted')}, "
            f"pending {self.count('pending') + self.count('corrupt')}, errors {len(self.errors)}",
        ]
        points = {p.id: p for p in spec.points()}

        def where(run: str) -> str:
            point = points[run.split("/")[0]]
            coords = ", ".join(f"{k}={_format_value(v)}" for k, v in point.coords.items())
            return f"{run} ({coords})" if coords else run

        failed = self.failed_runs()
        if failed:
            lines.append("failed runs:")
            lines += [f"  {where(run)}: {msg}" for run, msg in failed.items()]
        if self.errors:
            lines.append("runs that raised an error (run the sweep again to retry):")
            lines += [f"  {where(run)}: {msg}" for run, msg in self.errors.items()]
        if runs:
            lines.append("runs:")
            lines += [f"  {where(run)}: {s.state}" for run, s in self.states.items()]
        return "\n".join(lines)


def sweep_status(directory: str | os.PathLike) -> SweepStatus:
    """Read-only state of a sweep directory (run files checked, manifest used for messages)."""
    directory = Path(directory).resolve()
    spec = load_sweep_directory(directory)
    manifest = Manifest(directory)
    tasks = spec.tasks(directory)
    states = _scan(tasks, manifest, update=False)
    errors = {
        t.run_id: manifest.runs[t.run_id].get("error", "")
        for t in tasks
        if not states[t.run_id].done and manifest.runs.get(t.run_id, {}).get("status") == "error"
    }
    return SweepStatus(directory, spec, states, errors)


# =========================================================================== execution
def _available_cores() -> int:
    """Cores this process may run on (its CPU affinity, e.g. a batch allocation), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def local_cluster(workers: int | None = None, **kwargs: Any):
    """A ``distributed.LocalCluster`` for sweeps: one single-threaded worker process per core.

    The scheduler and the workers listen on 127.0.0.1 only; no dashboard. Each worker has a
    nanny that restarts it if it dies. Further keyword arguments go to ``LocalCluster``.
    """
    from distributed import LocalCluster

    n = workers if workers is not None else _available_cores()
    if n < 1:
        raise ParameterError(f"workers = {n} is out of range: at least one worker is needed")
    options = dict(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                   dashboard_address=None)
    options.update(kwargs)
    with warnings.catch_warnings():
        # the scheduler's small HTTP server (no dashboard) moves to a free port when 8787 is
        # taken, e.g. by another cluster on this machine; that is harmless
        warnings.filterwarnings("ignore", message="Port 8787 is already in use", category=UserWarning)
        return LocalCluster(**options)


class _Progress:
    """The progress bar of a sweep: done / running / failed counts and ETA."""

    def __init__(self, total: int, done: int, failed: int, enabled: bool | None) -> None:
        from tqdm import tqdm

        self.done, self.failed, self.errors, self.running = done, failed, 0, 0
        self.bar = tqdm(total=total, initial=done, unit="run", desc="sweep", dynamic_ncols=True,
                        disable=True if enabled is False else (None if enabled is None else False))
        self._show()

    def _show(self) -> None:
        text = f"done={self.done} running={self.running} failed={self.failed}"
        if self.errors:
            text += f" errors={self.errors}"
        self.bar.set_postfix_str(text, refresh=False)

    def result(self, status: str) -> None:
        if status in _DONE:
            self.done += 1
            self.failed += status == "failed"
            self._show()
            self.bar.update(1)
        else:
            self.errors += 1
            self._show()
            self.bar.refresh()

    def set_running(self, running: int) -> None:
        if running != self.running:
            self.running = running
            self._show()
        self.bar.refresh()  # also advances the elapsed time and ETA while runs are long

    def close(self) -> None:
        self.running = 0
        self._show()
        self.bar.close()


def _record_result(manifest: Manifest, progress: _Progress, run: str, result: Any) -> None:
    if isinstance(result, BaseException):
        message = f"{type(result).__name__}: {result}"
        manifest.record(run, "error", message)
        progress.result("error")
    else:
        manifest.record(run, result["status"], result["error"], result["bytes"],
                        result["wall_time"], result.get("worker", ""))
        progress.result(result["status"])
    manifest.save()


def _task_key(directory: Path, task: RunTask) -> str:
    tag = hashlib.sha256(str(directory).encode()).hexdigest()[:8]
    return f"gelphase-{tag}-{task.point_id}-r{task.realisation:03d}"


def _run_serial(pending: Sequence[RunTask], manifest: Manifest, progress: _Progress) -> None:
    progress.set_running(1)
    for task in pending:
        try:
            result: Any = run_one(task)
        except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
            result = exc
        _record_result(manifest, progress, task.run_id, result)


def _run_dask(client, directory: Path, pending: Sequence[RunTask], manifest: Manifest,
              progress: _Progress, retries: int) -> None:
    from distributed import as_completed

    keys = [_task_key(directory, t) for t in pending]
    runs = dict(zip(keys, (t.run_id for t in pending)))
    futures = client.map(run_one, list(pending), key=keys, pure=False, retries=retries)
    ours = set(keys)
    completed = as_completed(futures)
    last_poll = 0.0
    try:
        while not completed.is_empty():
            batch = completed.next_batch(block=False)
            for future in batch:
                try:
                    result: Any = future.result()
                except Exception as exc:  # noqa: BLE001 - recorded, the sweep goes on
                    result = exc
                _record_result(manifest, progress, runs[future.key], result)
                future.release()
            now = _time.monotonic()
            if now - last_poll >= 1.0 or batch:
                last_poll = now
                try:
                    nthreads = client.nthreads()
                    processing = client.processing()
                    running = sum(min(nthreads.get(w, 1), sum(k in ours for k in keys_))
                                  for w, keys_ in processing.items())
                except Exception:  # noqa: BLE001 - only cosmetic
                    running = progress.running
                progress.set_running(running)
            if not batch:
                _time.sleep(0.1)
    except BaseException:
        client.cancel(futures)
        raise


def run_sweep(
    spec: SweepSpec | str | os.PathLike,
    directory: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    serial: bool = False,
    retries: int = 2,
    progress: bool | None = None,
) -> SweepStatus:
    """Run every run of a sweep that is not done yet; returns the final :class:`SweepStatus`.

    Everything is validated, and the first run and its integrator are built once, before any
    run starts. Calling it again with the same sweep (after a crash, a kill or with a grown
    sweep) computes exactly the runs that are not done.

    Parameters
    ----------
    spec : SweepSpec or path
        The sweep, or the path of its TOML file.
    directory : path
        The sweep directory (created if needed).
    workers : int, optional
        Number of local worker processes (default: one per core).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``) to use instead of a local
        cluster. Its workers must see ``directory`` at the same path.
    client : distributed.Client, optional
        An existing client (overrides ``workers`` and ``scheduler``).
    serial : bool
        Run in this process, one run after another, without Dask.
    retries : int
        Times a run that raised an exception (other than SimulationError) is retried.
    progress : bool or None
        Show a progress bar (None: only when attached to a terminal).
    """
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"workers = {workers!r} is out of range: at least one worker is needed")
    if workers is not None and (scheduler is not None or client is not None):
        raise ParameterError("give either workers (a local cluster) or a scheduler/client, not both")
    if not isinstance(retries, int) or retries < 0:
        raise ParameterError(f"retries = {retries!r} is out of range: retries must be >= 0")
    directory = Path(directory).resolve()
    _preflight(spec)
    _prepare_directory(spec, directory)
    manifest = Manifest(directory)
    tasks = spec.tasks(directory)
    states = _scan(tasks, manifest, update=True)
    manifest.save(force=True)
    pending = [t for t in tasks if not states[t.run_id].done]
    bar = _Progress(len(tasks), len(tasks) - len(pending),
                    sum(s.state == "failed" for s in states.values()), progress)
    try:
        if pending and serial:
            _run_serial(pending, manifest, bar)
        elif pending:
            with contextlib.ExitStack() as stack:
                if client is None:
                    from distributed import Client

                    if scheduler is not None:
                        try:
                            client = stack.enter_context(Client(scheduler, timeout="20s"))
                        except (OSError, TimeoutError, ValueError) as exc:
                            raise ParameterError(
                                f"scheduler = {scheduler!r}: cannot connect ({exc})"
                            ) from None
                    else:
                        cluster = stack.enter_context(local_cluster(workers))
                        client = stack.enter_context(Client(cluster))
                _run_dask(client, directory, pending, manifest, bar, retries)
    finally:
        bar.close()
        manifest.save(force=True)
    return sweep_status(directory)


# =========================================================================== collate
def _read_run(path: Path, n_times: int, fields: bool):
    """Analysis series (padded to ``n_times``), per-run scalars and final fields of one file."""
    import h5netcdf

    with h5netcdf.File(path, "r") as f:
        nt = f.dimensions["time"].size
        series = {}
        for name in ANALYSIS_NAMES:
            values = np.full(n_times, np.nan)
            values[:nt] = np.asarray(f.variables[name][:], dtype=float)[:n_times]
            series[name] = values
        time = np.asarray(f.variables["time"][:], dtype=float)
        steps = np.asarray(f.variables["steps"][:], dtype=float)
        scalars = {
            "status": str(_decode(f.attrs["status"])),
            "seed": int(_decode(f.attrs["seed"])),
            "t_reached": float(time[-1]) if nt else np.nan,
            "steps": float(steps[-1]) if nt else np.nan,
            "wall_time": float(_decode(f.attrs.get("stats_wall_time", np.nan))),
        }
        final = None
        if fields and nt:
            final = {name: np.asarray(f.variables[name][nt - 1, :], dtype=float) for name in ("phi", "sigma")}
            final["x"] = np.asarray(f.variables["x"][:], dtype=float)
    return time, series, scalars, final


def _ensemble_statistics(values: NDArray, axis: int) -> tuple[NDArray, NDArray, NDArray]:
    """NaN-aware mean, sample standard deviation (ddof = 1) and count of finite values."""
    count = np.sum(np.isfinite(values), axis=axis)
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(values, axis=axis)
        std = np.nanstd(values, axis=axis, ddof=1)
    std = np.where(count >= 2, std, np.nan)
    return mean, std, count


def collate(
    directory: str | os.PathLike,
    output: str | os.PathLike | None = None,
    *,
    fields: bool = False,
    format: Literal["netcdf", "zarr"] = "netcdf",
    write: bool = True,
) -> xr.Dataset:
    """Gather the analysis results of every run of a sweep, with ensemble statistics.

    Parameters
    ----------
    directory : path
        The sweep directory.
    output : path, optional
        Where to save (default ``DIR/collated.nc``, or ``DIR/collated.zarr`` for zarr).
    fields : bool
        Also gather the final fields ``phi_final`` and ``sigma_final`` (dims ..., realisation, x).
        At paper scale (N = 4e4) that is 640 kB per run: 2.6 GB for 4,000 runs.
    format : {"netcdf", "zarr"}
        File format (zarr needs the ``zarr`` package).
    write : bool
        Save the dataset (False: only return it).

    Returns
    -------
    xarray.Dataset
        Dimensions (axis dims..., realisation, time). For each series ``v`` of
        :data:`ANALYSIS_NAMES` and for ``arrest_time``: ``v`` per run, ``v_mean``, ``v_std``
        (sample standard deviation, ddof = 1) and ``v_count`` (number of finite values) over
        the *complete* realisations, NaN-aware (``pattern_length`` is NaN without droplets,
        ``arrest_time`` NaN for a run still coarsening). Per run: ``status`` (0 missing,
        1 complete, 2 failed), ``seed``, ``t_reached``, ``steps``, ``wall_time``. A tied axis
        ``"G=K"`` is the dimension ``G`` with ``K`` as a coordinate along it. The attribute
        ``sweep`` holds the sweep as JSON.
    """
    from .analysis import arrest_time

    if format not in ("netcdf", "zarr"):
        raise ParameterError(f"format = {format!r}: choose 'netcdf' or 'zarr'")
    if write and format == "zarr":
        try:
            import zarr  # noqa: F401
        except ImportError:
            raise ParameterError(
                "zarr output needs the 'zarr' package, which is not installed: "
                "pip install gelphase[zarr], or use netCDF (the default)"
            ) from None
    directory = Path(directory).resolve()
    spec = load_sweep_directory(directory)
    axes = spec.axis_list
    points = spec.points()
    times = spec.output_times()
    R, T = spec.realisations, times.size
    shape = (*spec.shape, R)
    series = {name: np.full((*shape, T), np.nan) for name in ANALYSIS_NAMES}
    per_run = {
        "status": np.zeros(shape, np.int8),
        "seed": np.full(shape, -1, np.int64),
        "t_reached": np.full(shape, np.nan),
        "steps": np.full(shape, np.nan),
        "wall_time": np.full(shape, np.nan),
        "arrest_time": np.full(shape, np.nan),
    }
    finals: dict[str, NDArray] = {}
    x = None
    problems: list[str] = []
    for point in points:
        for r in range(R):
            path = directory / "runs" / point.id / f"r{r:03d}.nc"
            idx = (*point.index, r)
            expected_seed = run_seed(spec.sweep.seed, point.id, r)
            state = inspect_run(path, seed=expected_seed, n_times=T)
            if not state.done:
                if state.state == "corrupt":
                    problems.append(state.message)
                continue
            t_run, values, scalars, final = _read_run(path, T, fields)
            if not np.array_equal(t_run, times[: t_run.size]):
                problems.append(f"{point.id}/r{r:03d}: output times differ from the sweep's")
                continue
            for name in ANALYSIS_NAMES:
                series[name][idx] = values[name]
            per_run["status"][idx] = _STATUS_CODES[scalars["status"]]
            for name in ("seed", "t_reached", "steps", "wall_time"):
                per_run[name][idx] = scalars[name]
            if scalars["status"] == "complete":
                per_run["arrest_time"][idx] = arrest_time(times, values["droplet_count"])
            if final is not None:
                if x is None:
                    x = final["x"]
                    for name in ("phi", "sigma"):
                        finals[name] = np.full((*shape, x.size), np.nan)
                for name in ("phi", "sigma"):
                    finals[name][idx] = final[name]
    if problems:
        warnings.warn("collate skipped runs: " + "; ".join(problems), RuntimeWarning, stacklevel=2)

    dims = [axis.dim for axis in axes]
    run_dims = (*dims, "realisation")
    coords: dict[str, Any] = {}
    for axis in axes:
        values = np.asarray(axis.values)
        for name in axis.fields:
            coords[name] = (axis.dim, values)
    coords["realisation"] = np.arange(R)
    coords["time"] = times
    coords["point_id"] = (tuple(dims), np.array([p.id for p in points], dtype=object).reshape(spec.shape)
                          if dims else np.array(points[0].id, dtype=object))
    data_vars: dict[str, Any] = {}
    complete = per_run["status"] == _STATUS_CODES["complete"]
    r_axis = len(dims)
    docs = {
        "droplet_count": "number of droplets",
        "mean_droplet_size": "mean droplet length R (lab frame)",
        "pattern_length": "L / droplet_count (NaN without droplets)",
        "peak_wavelength": "wavelength of the structure-factor peak",
        "free_energy": "total free energy F",
        "mass": "network volume sum(phi) dx",
        "arrest_time": "earliest output time from which the droplet count keeps its final value "
                       "(NaN: still coarsening at t_end)",
    }
    for name in (*ANALYSIS_NAMES, "arrest_time"):
        values = series[name] if name in series else per_run[name]
        var_dims = (*run_dims, "time") if name in series else run_dims
        mask = complete[..., None] if name in series else complete
        mean, std, count = _ensemble_statistics(np.where(mask, values, np.nan), r_axis)
        stat_dims = tuple(d for d in var_dims if d != "realisation")
        data_vars[name] = (var_dims, values, {"long_name": docs[name]})
        data_vars[f"{name}_mean"] = (stat_dims, mean, {"long_name": f"mean over complete realisations of {name}"})
        data_vars[f"{name}_std"] = (stat_dims, std, {
            "long_name": f"sample standard deviation (ddof = 1) over complete realisations of {name}"})
        data_vars[f"{name}_count"] = (stat_dims, count.astype(np.int32), {
            "long_name": f"number of complete realisations with a finite {name}"})
    data_vars["status"] = (run_dims, per_run["status"], {
        "long_name": "run status", "flag_values": np.array([0, 1, 2], np.int8),
        "flag_meanings": "missing complete failed"})
    data_vars["seed"] = (run_dims, per_run["seed"], {"long_name": "seed of the initial noise (-1: missing)"})
    data_vars["t_reached"] = (run_dims, per_run["t_reached"], {"long_name": "last output time reached"})
    data_vars["steps"] = (run_dims, per_run["steps"], {"long_name": "accepted integrator steps"})
    data_vars["wall_time"] = (run_dims, per_run["wall_time"], {"long_name": "integration wall time (s)"})
    if finals:
        coords["x"] = x
        for name in ("phi", "sigma"):
            data_vars[f"{name}_final"] = ((*run_dims, "x"), finals[name], {
                "long_name": f"{name} at the last stored output time"})
    ds = xr.Dataset(data_vars, coords=coords, attrs={
        "title": "gelphase sweep",
        "sweep_name": spec.name,
        "sweep": json.dumps(spec.model_dump(mode="json"), sort_keys=True),
        "axes": json.dumps({axis.dim: list(axis.fields) for axis in axes}),
        "realisations": R,
        "root_seed": spec.sweep.seed,
        "runs_complete": int(complete.sum()),
        "runs_failed": int((per_run["status"] == _STATUS_CODES["failed"]).sum()),
        "runs_missing": int((per_run["status"] == _STATUS_CODES["missing"]).sum()),
        "statistics": "mean, std (ddof = 1) and count over complete realisations, ignoring NaN",
        "gelphase_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    })
    if write:
        _save_collated(ds, directory, output, format)
    return ds


def _save_collated(ds: xr.Dataset, directory: Path, output: str | os.PathLike | None,
                   format: str) -> Path:
    import shutil

    if output is None:
        output = directory / ("collated.zarr" if format == "zarr" else "collated.nc")
    output = Path(output)
    tmp = output.with_name(output.name + ".tmp")
    if format == "zarr":
        shutil.rmtree(tmp, ignore_errors=True)
        ds.to_zarr(tmp, mode="w")
        shutil.rmtree(output, ignore_errors=True)
        os.replace(tmp, output)
        return output
    encoding = {
        name: {"compression": "gzip", "compression_opts": 4, "shuffle": True}
        for name, var in ds.data_vars.items() if var.dtype.kind in "fiu" and var.ndim > 0
    }
    ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
    os.replace(tmp, output)
    return output


def run_logs(directory: str | os.PathLike) -> Iterable[tuple[str, list[dict[str, Any]]]]:
    """(run id, events) of every run log in a sweep directory (partial lines are skipped)."""
    for path in sorted(Path(directory).glob("runs/*/r*.log")):
        events = []
        for line in path.read_text().splitlines():
            try:
                events.append(json.loads(line))
            except ValueError:
                continue
        yield f"{path.parent.name}/{path.stem}", events
