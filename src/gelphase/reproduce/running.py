"""Running and loading the sweeps of a reproduction: :func:`run_sweeps` on one Dask client, then
collation; :func:`load_collated` and :func:`load_runs` read the results back.

Finished runs are never recomputed, so a second call only collates again.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import xarray as xr

from .. import ensembles
from ..ensembles.execute import _available_cores
from ..parameters import ParameterError
from .cost import estimate_cost

__all__ = ["run_sweeps", "load_collated", "load_runs"]


def run_sweeps(specs: Mapping[str, ensembles.SweepSpec], directory: str | os.PathLike, *,
               workers: int | None = None, scheduler: str | None = None, serial: bool = False,
               progress: bool | None = None, log: Callable[[str], None] = print) -> dict[str, xr.Dataset]:
    """Run the runs of ``specs`` that are not done, on one Dask client, and collate each sweep.

    Returns the collated dataset of every sweep (also written to ``DIR/<sweep>/collated.nc``).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    est = estimate_cost(specs, directory)
    todo = sum(est.pending.values())
    with _client(todo, workers, scheduler, serial) as client:
        for name, spec in specs.items():
            if est.pending[name]:
                log(f"{name}: {est.pending[name]} of {est.runs[name]} runs to compute")
            status = ensembles.run_sweep(spec, directory / name, client=client,
                                         serial=serial or client is None, progress=progress)
            if status.failed:
                log(f"{name}: {status.failed} run(s) failed: "
                    + "; ".join(f"{k}: {v}" for k, v in list(status.failed_runs().items())[:3]))
    out = {}
    for name in specs:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out[name] = ensembles.collate(directory / name, fields=name == "fig6_profiles")
    return out


class _client:
    """Context manager: a Dask client when runs are pending and not ``serial``, else None."""

    def __init__(self, todo: int, workers: int | None, scheduler: str | None, serial: bool):
        self.todo, self.workers, self.scheduler, self.serial = todo, workers, scheduler, serial
        self._stack: list[Any] = []

    def __enter__(self):
        if self.todo == 0 or self.serial:
            return None
        from distributed import Client

        if self.scheduler is not None:
            try:
                client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(f"scheduler = {self.scheduler!r}: cannot connect ({exc})") from None
            self._stack.append(client)
            return client
        n = self.workers if self.workers is not None else _available_cores()
        cluster = ensembles.local_cluster(min(n, max(1, self.todo)))
        client = Client(cluster)
        self._stack += [cluster, client]
        return client

    def __exit__(self, *exc: Any) -> None:
        for obj in reversed(self._stack):
            obj.close()


def load_collated(directory: str | os.PathLike) -> xr.Dataset:
    """The collated dataset of a sweep directory (``collated.nc``), loaded into memory."""
    with xr.open_dataset(Path(directory) / "collated.nc", engine="h5netcdf") as ds:
        return ds.load()


def load_runs(directory: str | os.PathLike, realisation: int = 0) -> list[tuple[dict[str, Any], xr.Dataset]]:
    """``(coordinates, run)`` of realisation ``realisation`` at every point of a sweep directory.

    The coordinates are the axis values of the point (e.g. ``{"flux": "A", "G": 0.01}``); the
    run is the run file opened with :func:`gelphase.io.open_run`. Missing runs are skipped.
    """
    from ..io import open_run

    directory = Path(directory)
    spec = ensembles.load_sweep_directory(directory)
    out = []
    for point in spec.points():
        path = directory / "runs" / point.id / f"r{realisation:03d}.nc"
        if path.exists():
            out.append((dict(point.coords), open_run(path)))
    return out
