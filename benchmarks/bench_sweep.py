"""Sweep throughput on Dask: runs per minute on 1 and 2 workers, scheduling overhead per run.

A sweep of many small runs is executed three times, each into a fresh directory: serially in
this process (no Dask), on a LocalCluster with 1 worker and with 2 workers. Cluster start-up and
worker warm-up (importing gelphase, loading the compiled kernels) are timed separately and not
counted in the sweep time. Printed per mode: sweep wall time, runs per minute, mean time a run
spends in ``run_one`` on its worker (integration plus the run's own output I/O), and the
scheduling overhead per run,

    overhead = (workers * sweep wall time - sum of run_one times) / runs,

i.e. the worker time per run not spent computing it (task dispatch, result transfer, manifest and
progress updates, idle time at the end). The speed-up is T(1 worker) / T(2 workers); the CPU
ceiling, the speed-up two plain busy processes get on the machine at that moment, shows how much
of a shortfall is the machine's rather than the scheduler's. The three collated datasets are
checked to be identical.

Tasks that only sleep measure Dask's own per-task cost and the speed-up it allows, independent
of how much CPU the machine has to spare (``--sleep-tasks``, ``--sleep``). With ``--file-size``
it also measures the bytes of one paper-scale run file (N = 4e4).

    python benchmarks/bench_sweep.py                 # 24 runs of N = 400
    python benchmarks/bench_sweep.py --runs 48 --L 400
    python benchmarks/bench_sweep.py --file-size
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def sweep_spec(runs: int, L: float, t_end: float):
    from gelphase.ensembles import parse_sweep

    realisations = max(1, runs // 2)
    return parse_sweep({
        "sweep": {"name": "bench", "realisations": realisations, "seed": 1},
        "parameters": {"phi_mean": 0.4, "chi": 3.0, "ell": 2.0},
        "axes": {"G=K": [0.005, 0.01]},
        "grid": {"L": L, "dx": 0.5},
        "time": {"t_end": t_end, "per_decade": 10},
    })


def _warm() -> int:
    """Import gelphase and run one tiny simulation (loads the cached compiled kernels)."""
    from gelphase import Parameters, simulate

    simulate(Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), L=20, t_end=10,
             progress=False, field_times=[])
    return os.getpid()


def run_times(directory: Path) -> np.ndarray:
    from gelphase.ensembles import Manifest

    return np.array([e["wall_time"] for e in Manifest(directory).runs.values()])


def integration_times(directory: Path) -> np.ndarray:
    import h5netcdf

    out = []
    for path in directory.glob("runs/*/r*.nc"):
        with h5netcdf.File(path, "r") as f:
            out.append(float(f.attrs["stats_wall_time"]))
    return np.array(out)


def bench(spec, root: Path, workers: int | None) -> dict:
    from distributed import Client

    from gelphase.ensembles import collate, local_cluster, run_sweep

    directory = root / f"sweep-{workers or 'serial'}"
    shutil.rmtree(directory, ignore_errors=True)
    result: dict = {"workers": workers}
    if workers is None:
        _warm()
        start = time.perf_counter()
        run_sweep(spec, directory, serial=True, progress=False)
        result["wall"] = time.perf_counter() - start
        result["startup"] = 0.0
        n_slots = 1
    else:
        start = time.perf_counter()
        with local_cluster(workers) as cluster, Client(cluster) as client:
            client.run(_warm)
            result["startup"] = time.perf_counter() - start
            start = time.perf_counter()
            run_sweep(spec, directory, client=client, progress=False)
            result["wall"] = time.perf_counter() - start
        n_slots = workers
    per_run = run_times(directory)
    n = per_run.size
    result.update(
        runs=n,
        per_minute=60.0 * n / result["wall"],
        run_time=float(per_run.mean()),
        integration=float(integration_times(directory).mean()),
        overhead=(n_slots * result["wall"] - per_run.sum()) / n,
        collated=collate(directory, write=False),
    )
    return result


def _spin(seconds: float) -> float:
    """Busy CPU work for about ``seconds``; returns the work done (loop iterations)."""
    end = time.perf_counter() + seconds
    count = 0
    while time.perf_counter() < end:
        for _ in range(10_000):
            count += 1
    return float(count)


def cpu_ceiling(seconds: float = 3.0) -> float:
    """Speed-up the machine itself allows two processes right now (no Dask, no I/O).

    Work done by two concurrent busy processes in ``seconds``, relative to one process alone:
    2.0 on two idle cores, less on a machine shared with other jobs (or on vCPUs that share a
    physical core).
    """
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(_spin, [0.2, 0.2])  # start-up
        one = pool.apply(_spin, (seconds,))
        two = sum(pool.map(_spin, [seconds, seconds], chunksize=1))
    return two / one


def _sleep(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def sleep_tasks(workers: int, n: int, seconds: float) -> dict:
    """Scheduling overhead and speed-up with tasks that only sleep (no CPU, no I/O).

    Isolates Dask's per-task cost (submit, dispatch, result, as_completed) from the CPU the
    runs need, so it is meaningful on a machine shared with other jobs.
    """
    from distributed import Client, as_completed

    from gelphase.ensembles import local_cluster

    with local_cluster(workers) as cluster, Client(cluster) as client:
        client.run(_warm)
        start = time.perf_counter()
        futures = client.map(_sleep, [seconds] * n, pure=False)
        for future in as_completed(futures):
            future.result()
        wall = time.perf_counter() - start
    return {"workers": workers, "wall": wall, "overhead": (workers * wall - n * seconds) / n}


def file_size(t_end: float) -> None:
    """Bytes of one paper-scale run file (N = 4e4): time series at every output, fields at the last."""
    import h5py

    from gelphase import Parameters, simulate
    from gelphase.simulation import default_output_times

    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    paper_times = default_output_times(1e8, 10)
    times = paper_times[paper_times <= t_end]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run.nc"
        start = time.perf_counter()
        simulate(params, L=2e4, dx=0.5, times=times, seed=1, progress=False, field_times=[],
                 output=out)
        wall = time.perf_counter() - start
        size = out.stat().st_size
        with h5py.File(out, "r") as f:
            field_row = sum(f[name].id.get_storage_size() for name in ("phi", "sigma"))
            n_rows = f["time"].shape[0]
    scalar_row = 10 * 8  # time + 8 scalars + a little
    at_paper = size + (paper_times.size - n_rows) * scalar_row
    print(f"paper-scale run file (N = 40000, to t = {t_end:g}, {n_rows} outputs, {wall:.0f} s): "
          f"{size / 1e6:.3f} MB; compressed phi + sigma at one time: {field_row / 1e6:.3f} MB "
          f"(raw {2 * 8 * 40000 / 1e6:.2f} MB)")
    print(f"at the paper's {paper_times.size} output times (t_end = 1e8, 10 per decade): "
          f"~{at_paper / 1e6:.2f} MB with fields at the last time only, "
          f"+{field_row / 1e6:.2f} MB per further field time; "
          f"4,000 runs: ~{4000 * at_paper / 1e9:.1f} GB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=24, help="number of runs (default 24)")
    parser.add_argument("--L", type=float, default=200.0, help="domain length (default 200: N = 400)")
    parser.add_argument("--t-end", type=float, default=1e4, help="final time (default 1e4)")
    parser.add_argument("--sleep-tasks", type=int, default=40,
                        help="number of sleeping tasks for the pure scheduling overhead (0: skip)")
    parser.add_argument("--sleep", type=float, default=0.5, help="seconds each sleeping task takes")
    parser.add_argument("--file-size", action="store_true", help="also measure a paper-scale run file")
    parser.add_argument("--file-size-t-end", type=float, default=1e3)
    args = parser.parse_args()

    import xarray as xr

    ceiling_before = cpu_ceiling()
    spec = sweep_spec(args.runs, args.L, args.t_end)
    print(f"sweep: {spec.n_runs} runs, N = {int(args.L / 0.5)}, t_end = {args.t_end:g}, "
          f"{spec.output_times().size} outputs per run; {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        results = [bench(spec, Path(tmp), w) for w in (None, 1, 2)]
    print(f"{'mode':>10} {'start-up':>9} {'wall':>8} {'runs/min':>9} {'run_one':>9} "
          f"{'integr.':>8} {'overhead/run':>13} {'overhead/run_one':>17}")
    for r in results:
        mode = "serial" if r["workers"] is None else f"{r['workers']} worker" + ("s" if r["workers"] > 1 else "")
        print(f"{mode:>10} {r['startup']:8.2f}s {r['wall']:7.2f}s {r['per_minute']:9.1f} "
              f"{r['run_time']:8.3f}s {r['integration']:7.3f}s {r['overhead'] * 1e3:10.1f} ms "
              f"{100 * r['overhead'] / r['run_time']:15.1f} %")
    print(f"speed-up 2 workers / 1 worker: {results[1]['wall'] / results[2]['wall']:.2f}")
    print(f"speed-up 2 workers / serial  : {results[0]['wall'] / results[2]['wall']:.2f}")
    ceiling_after = cpu_ceiling()
    print(f"CPU ceiling (2 busy processes / 1, no Dask): {ceiling_before:.2f} before, "
          f"{ceiling_after:.2f} after the sweeps; load average {os.getloadavg()[0]:.2f}")
    for r in results[1:]:
        a, b = (x.drop_vars("wall_time") for x in (results[0]["collated"], r["collated"]))
        a.attrs.pop("created"), b.attrs.pop("created")
        xr.testing.assert_identical(a, b)
    print("collated datasets of all three modes are identical")
    n, seconds = args.sleep_tasks, args.sleep
    if n:
        one, two = sleep_tasks(1, n, seconds), sleep_tasks(2, n, seconds)
        print(f"{n} tasks sleeping {seconds:g} s: 1 worker {one['wall']:.2f} s "
              f"(overhead {one['overhead'] * 1e3:.1f} ms/task), 2 workers {two['wall']:.2f} s "
              f"(overhead {two['overhead'] * 1e3:.1f} ms/task); speed-up {one['wall'] / two['wall']:.2f}")
    if args.file_size:
        file_size(args.file_size_t_end)


if __name__ == "__main__":
    main()
