"""The sweep directory: ``sweep.json``, the points' files, the manifest and the scan of run states.

Directory layout::

    DIR/sweep.json                 the validated sweep (later starts must agree on the run settings)
    DIR/manifest.json              finished runs: status, message, file size (rewritten atomically)
    DIR/runs/<point>/point.json    the point's parameter values
    DIR/runs/<point>/r000.nc       one run: a self-describing netCDF file (gelphase.simulation)
    DIR/runs/<point>/r000.log      one JSON line per attempt (start, resume, complete, failed, skip)
    DIR/runs/<point>/.r000.lock    lock held by the process working on the run
    DIR/collated.nc                written by :func:`~gelphase.ensembles.collation.collate`

The manifest is a summary for quick restarts and for messages; the run files are the truth.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import time as _time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..parameters import ParameterError
from .run import _DONE, RunState, RunTask, inspect_run
from .spec import SweepSpec, parse_sweep

__all__ = ["Manifest", "load_sweep_directory"]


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
