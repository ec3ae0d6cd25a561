"""Execution of a sweep: :func:`run_sweep` on ``dask.distributed`` (or serially), a local cluster,
the progress bar and the recording of each result in the manifest.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time as _time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..parameters import ParameterError, Parameters
from ..simulation import Simulation
from .manifest import Manifest, _prepare_directory, _scan
from .run import _DONE, RunTask, is_2d, make_run, run_one
from .spec import SweepSpec, load_sweep
from .status import SweepStatus, sweep_status

__all__ = ["local_cluster", "run_sweep"]


def _preflight(spec: SweepSpec) -> None:
    """Build the first run and its integrator once, so bad run settings fail before any run."""
    task = spec.tasks("/nonexistent")[0]
    if is_2d(task.simulation):  # Simulation2D checks parameters and integrator options itself
        make_run(task)
        return
    sim = Simulation(Parameters.from_dict(task.parameters), seed=task.seed, progress=False,
                     **task.simulation)
    try:
        sim.integrator_class(sim.disc, 0.0, sim.disc.consistent_state(sim.initial),
                             rtol=sim.rtol, atol=sim.atol, **sim.solver_options)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"[solver] options = {sim.solver_options!r}: {exc}") from None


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
