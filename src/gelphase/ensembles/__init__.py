"""Ensembles and parameter sweeps: sweep files, seeds, run files, manifest, Dask execution, collation.

A *sweep* runs the model at every point of a grid of parameter values (the Cartesian product of
its axes), several times per point with independent initial noise (*realisations*), and collates
the analysis time series of all runs into one :class:`xarray.Dataset` with ensemble statistics.

The package, one job per module (everything public is re-exported here):

* :mod:`~gelphase.ensembles.spec`: the sweep file format, its validation (:func:`load_sweep`,
  :func:`parse_sweep`, :class:`SweepSpec`), points and seeds (:func:`point_id`, :func:`run_seed`);
* :mod:`~gelphase.ensembles.run`: one run (:class:`RunTask`, :class:`RunState`,
  :func:`inspect_run`, :func:`run_one`, its lock and log, :func:`run_logs`);
* :mod:`~gelphase.ensembles.manifest`: the sweep directory and its :class:`Manifest`;
* :mod:`~gelphase.ensembles.status`: :class:`SweepStatus`, :func:`sweep_status`;
* :mod:`~gelphase.ensembles.execute`: :func:`run_sweep` on ``dask.distributed``,
  :func:`local_cluster`;
* :mod:`~gelphase.ensembles.collation`: :func:`collate`, with ensemble statistics (of the
  2D analysis and the morphology for a sweep over 2D runs).
"""

from __future__ import annotations

from .collation import COLLATED_NAMES_2D, MISSING_MORPHOLOGY, collate
from .execute import local_cluster, run_sweep
from .manifest import Manifest, load_sweep_directory
from .run import ANALYSIS_NAMES, RunState, RunTask, inspect_run, run_logs, run_one
from .spec import Axis, SweepPoint, SweepSpec, load_sweep, parse_sweep, point_id, run_seed
from .status import SweepStatus, sweep_status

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
    "COLLATED_NAMES_2D",
    "MISSING_MORPHOLOGY",
]
