"""Fault injection: a worker killed mid-run, the driver killed with SIGKILL mid-sweep.

Both sweeps must end with the complete dataset, identical to the same sweep run serially, and no
run may be computed again once it has finished.
"""

import os
import signal
import subprocess
import sys
import threading
import time

import psutil
import pytest
import xarray as xr

from gelphase.ensembles import collate, load_sweep, local_cluster, run_logs, run_sweep
from conftest import comparable, file_ids

# 2 parameter points x 3 realisations; a checkpoint at every output time so that a killed run
# is resumed from the middle
SWEEP = """
[sweep]
name = "faults"
realisations = 3
seed = 11

[parameters]
phi_mean = 0.4
chi = 3.0
ell = 2.0

[axes]
"G=K" = [0.005, 0.02]

[grid]
L = 64.0
dx = 0.5

[time]
t_end = 1000.0
per_decade = 4

[solver]
checkpoint_interval = 0.0
"""

FINISHED = ("complete", "failed")


def assert_never_recomputed(directory, allow=()):
    """Every run finished once, and nothing worked on it after it had finished."""
    for run, events in run_logs(directory):
        kinds = [e["event"] for e in events]
        if run in allow:
            continue
        assert kinds.count("complete") + kinds.count("failed") <= 1, (run, kinds)
        seen_finished = False
        for kind in kinds:
            if kind in FINISHED + ("skip",):
                seen_finished = True
            elif kind in ("start", "resume", "restart"):
                assert not seen_finished, (run, kinds)


def wait_until_dead(pids, timeout=20.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        alive = []
        for pid in pids:
            try:
                if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                    alive.append(pid)
            except psutil.NoSuchProcess:
                pass
        if not alive:
            return
        time.sleep(0.05)
    pytest.fail(f"processes {alive} still alive")


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "faults.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory):
    directory = tmp_path_factory.mktemp("serial") / "sweep"
    status = run_sweep(load_sweep(spec_file), directory, serial=True, progress=False)
    assert status.finished and status.complete == 6
    return comparable(collate(directory, write=False))


def test_worker_killed_mid_run_is_retried_elsewhere(spec_file, reference, tmp_path):
    from distributed import Client

    directory = tmp_path / "sweep"
    killed: dict[str, int] = {}

    def kill_a_worker_mid_run(workers, stop):
        while not stop.is_set():
            for run, events in run_logs(directory):
                parts = directory / "runs" / f"{run}.nc.parts"
                if (events and events[-1]["event"] == "start" and events[-1]["pid"] in workers
                        and len(list(parts.glob("row-*.npz"))) >= 4 and (parts / "checkpoint.npz").exists()
                        and not (directory / "runs" / f"{run}.nc").exists()):
                    os.kill(events[-1]["pid"], signal.SIGKILL)
                    killed[run] = events[-1]["pid"]
                    return
            time.sleep(0.005)

    with local_cluster(2) as cluster, Client(cluster) as client:
        workers = set(client.run(os.getpid).values())
        stop = threading.Event()
        killer = threading.Thread(target=kill_a_worker_mid_run, args=(workers, stop))
        killer.start()
        try:
            status = run_sweep(load_sweep(spec_file), directory, client=client, progress=False)
        finally:
            stop.set()
            killer.join()
        assert killed, "no worker was killed: the runs were too short to catch one mid-run"
        survivors = set(client.run(os.getpid).values())
    assert status.finished and status.complete == 6 and not status.errors
    (run, pid), = killed.items()
    assert pid not in survivors  # the nanny replaced the killed worker
    events = dict(run_logs(directory))[run]
    assert [e["event"] for e in events] == ["start", "resume", "complete"]
    assert events[0]["pid"] == pid and events[1]["pid"] != pid
    assert_never_recomputed(directory)
    xr.testing.assert_identical(comparable(collate(directory)), reference)


def test_driver_killed_with_sigkill_and_rerun_finishes_the_sweep(spec_file, reference, tmp_path):
    directory = tmp_path / "sweep"
    command = [sys.executable, "-m", "gelphase.cli", "sweep", str(spec_file), "-o", str(directory),
               "--workers", "2", "--quiet"]
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        if driver.poll() is not None:
            pytest.fail(f"the sweep ended before it could be killed: {driver.stderr.read().decode()}")
        if len(list(directory.glob("runs/*/r*.nc"))) >= 2:
            break
        time.sleep(0.005)
    os.kill(driver.pid, signal.SIGKILL)
    driver.wait()
    assert driver.returncode == -signal.SIGKILL
    # the driver's worker processes notice and exit; until then they may still finish a run
    wait_until_dead({e["pid"] for _, events in run_logs(directory) for e in events})
    finished = file_ids(directory)
    assert 2 <= len(finished) < 6
    # a file damaged after the kill (as by a full disk or a half-finished copy) must be redone
    damaged = sorted(finished)[0]
    damaged.write_bytes(damaged.read_bytes()[:1000])
    del finished[damaged]

    rerun = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert rerun.returncode == 0, rerun.stderr
    after = file_ids(directory)
    assert len(after) == 6
    assert all(after[p] == ident for p, ident in finished.items())  # finished runs untouched
    damaged_run = f"{damaged.parent.name}/{damaged.stem}"
    kinds = [e["event"] for e in dict(run_logs(directory))[damaged_run]]
    assert kinds[-3:] == ["corrupt", "start", "complete"]
    assert_never_recomputed(directory, allow=(damaged_run,))
    assert not list(directory.glob("runs/*/*.parts")) and not list(directory.glob("runs/*/*.tmp"))
    xr.testing.assert_identical(comparable(collate(directory)), reference)
