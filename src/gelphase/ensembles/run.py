"""One run of a sweep: its task, its state on disk, its lock, its log and its computation.

A run is *done* when its netCDF file exists and opens with status ``complete`` or ``failed``
(a run that stopped with :class:`~gelphase.SimulationError`). A ``r000.nc.parts`` directory
without the file is an interrupted run; it is continued from its checkpoint (bit-identically
with the ``bdf`` integrator). A file that does not open, or does not belong to the run, is
removed and the run redone (:func:`run_one`, the unit of work of a Dask task). Each attempt
appends one JSON line to the run's log (:func:`run_logs` reads them back).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import json
import os
import socket
import time as _time
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..io import RunDirectory
from ..parameters import Parameters
from ..simulation import Simulation, SimulationError

__all__ = ["ANALYSIS_NAMES", "RunTask", "RunState", "inspect_run", "run_one", "run_logs"]


#: time series of each run that :func:`~gelphase.ensembles.collation.collate` gathers
ANALYSIS_NAMES: tuple[str, ...] = (
    "droplet_count",
    "mean_droplet_size",
    "pattern_length",
    "peak_wavelength",
    "free_energy",
    "mass",
)


#: the time series a 2D run must hold (:mod:`gelphase.twod.observers`)
ANALYSIS_NAMES_2D: tuple[str, ...] = (
    "free_energy",
    "solvent_volume",
    "network_mass",
    "mechanical_residual",
)

_DONE = ("complete", "failed")


def is_2d(simulation: dict[str, Any]) -> bool:
    """Whether a task's simulation settings are those of a 2D run (``L = [L1, L2]``)."""
    return np.ndim(simulation.get("L")) == 1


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
                names = ANALYSIS_NAMES_2D if int(_decode(f.attrs.get("dims", 1))) == 2 else ANALYSIS_NAMES
                missing = [name for name in names if name not in f.variables]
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


def _sweep_run_2d(parameters: dict[str, Any], *, sweep_attrs: dict[str, Any], **kwargs: Any) -> Any:
    """A :class:`~gelphase.twod.Simulation2D` whose output file also records its place in the sweep."""
    from ..twod.simulation import Simulation2D

    class _SweepRun2D(Simulation2D):
        def _attrs(self, status: str, stats: Any, message: str = "") -> dict[str, Any]:
            attrs = super()._attrs(status, stats, message)
            attrs.update(sweep_attrs)
            return attrs

    return _SweepRun2D(Parameters.from_dict(parameters), **kwargs)


def make_run(task: RunTask, **kwargs: Any) -> Any:
    """The simulation of one task (1D or 2D), with ``kwargs`` (``output``, ...) added."""
    if is_2d(task.simulation):
        return _sweep_run_2d(task.parameters, seed=task.seed, progress=False,
                             sweep_attrs=task.attrs, **kwargs, **task.simulation)
    return _SweepRun(Parameters.from_dict(task.parameters), seed=task.seed, progress=False,
                     sweep_attrs=task.attrs, **kwargs, **task.simulation)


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


def _same_config(parts: RunDirectory, sim: Any) -> bool:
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
            sim = make_run(task, output=output)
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
