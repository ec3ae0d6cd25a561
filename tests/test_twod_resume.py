"""2D checkpoints: a run killed with SIGKILL after its first checkpoint and resumed gives the
uninterrupted output bit for bit (fields, diagnostics)."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from gelphase import Simulation
from gelphase.twod import Simulation2D
from gelphase.twod.output import RunDirectory2D

RUN_FILE = """
[parameters]
phi_mean = 0.4
chi = 3.0
G = 0.05
K = 0.05
ell = 1.0

[grid]
L = [8.0, 8.0]
dx = 0.5

[time]
t_end = 30.0
per_decade = 20

[initial]
seed = 5

[solver]
checkpoint_interval = 0.0
"""

DATA = ("phi", "x", "y", "p", "free_energy", "solvent_volume", "network_mass",
        "mechanical_residual", "grid_scale_fraction", "step_size", "steps")


def _cli(*args):
    return [sys.executable, "-m", "gelphase.cli", *args]


def _kill_after_checkpoint(cmd, parts, timeout=120, rows=3):
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"run ended before it could be killed: {proc.stderr.read().decode()}")
        if (parts / "checkpoint.npz").exists() and len(list(parts.glob("row-*.npz"))) >= rows:
            break
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL


def _load(path):
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def test_sigkill_resume_bit_identical(tmp_path):
    run_file = tmp_path / "run.toml"
    run_file.write_text(RUN_FILE)
    full = tmp_path / "full.nc"
    subprocess.run(_cli("simulate", str(run_file), "-o", str(full), "--quiet"), check=True)
    ref = _load(full)

    out = tmp_path / "killed.nc"
    parts = RunDirectory2D(out).path
    _kill_after_checkpoint(_cli("simulate", str(run_file), "-o", str(out), "--quiet"), parts)
    assert parts.exists() and not out.exists()
    rows_before = len(list(parts.glob("row-*.npz")))
    assert 0 < rows_before < ref.sizes["time"]

    ds = Simulation.resume(out, progress=False)  # the 1D entry point dispatches on dims = 2
    assert ds.attrs["status"] == "complete" and not parts.exists()
    np.testing.assert_array_equal(ds.time.values, ref.time.values)
    for name in DATA:
        np.testing.assert_array_equal(ds[name].values, ref[name].values, err_msg=name)
    for key in ("stats_steps", "stats_newton_iterations", "stats_krylov_iterations"):
        assert ds.attrs[key] == ref.attrs[key], key


def test_resume_finished_and_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="no interrupted run to resume"):
        Simulation2D.resume(tmp_path / "none.nc")
    out = tmp_path / "done.nc"
    sim = Simulation2D(dict(phi_mean=0.4, chi=3.0, G=0.05, K=0.05, ell=1.0), L=(8, 8),
                       times=[0.0, 1.0], output=out, progress=False)
    ds = sim.run()
    again = Simulation2D.resume(out)
    np.testing.assert_array_equal(again.phi.values, ds.phi.values)
