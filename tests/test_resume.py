"""Checkpoints: a run killed with SIGKILL and resumed gives the uninterrupted output
(fields, built-in diagnostics and user observers)."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from gelphase import Simulation
from gelphase.io import RunDirectory, open_run

RUN_FILE = """
[parameters]
phi_mean = 0.4
chi = 3.0
G = 0.01
K = 0.01
ell = 2.0

[grid]
L = 400.0
dx = 0.5

[time]
t_end = 3e4
per_decade = 20

[initial]
seed = 5

[solver]
checkpoint_interval = 0.0
"""

DATA = ("phi", "sigma", "free_energy", "mass", "droplet_count", "mean_droplet_size",
        "pattern_length", "peak_wavelength", "step_size", "steps")


def _cli(*args):
    return [sys.executable, "-m", "gelphase.cli", *args]


def _kill_after_rows(cmd, parts, rows, timeout=120):
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + timeout
    while time.time() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"run ended before it could be killed: {proc.stderr.read().decode()}")
        if parts.exists() and len(list(parts.glob("row-*.npz"))) >= rows:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL


# user observers, defined once for the killed process and for the test process that resumes
OBSERVER_DEFS = """
import numpy as np
from gelphase.observers import Observer


def observers():
    return [
        Observer("spread", lambda s: float(np.ptp(s.phi))),
        Observer("quantiles", lambda s: np.quantile(s.phi, [0.1, 0.5, 0.9]), interval=3),
        Observer("stress_range", lambda s: [s.sigma.min(), s.sigma.max()], interval=4),
    ]
"""

OBSERVED_RUN = OBSERVER_DEFS + """
import sys

from gelphase import Parameters, simulate
from gelphase.simulation import default_output_times

simulate(Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0), L=400.0, dx=0.5,
         times=default_output_times(3e4, per_decade=20), seed=5, checkpoint_interval=0.0,
         progress=False, observers=observers(), output=sys.argv[1])
"""
OBSERVED = ("spread", "quantiles", "time_quantiles", "stress_range", "time_stress_range")


def _observers():
    namespace: dict = {}
    exec(OBSERVER_DEFS, namespace)
    return namespace["observers"]()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("reference")
    cfg = d / "run.toml"
    cfg.write_text(RUN_FILE)
    ref = d / "ref.nc"
    subprocess.run(_cli("simulate", str(cfg), "-o", str(ref), "--quiet"), check=True)
    return cfg, ref


@pytest.mark.parametrize("rows", [3, 40, 75])
def test_resume_after_sigkill_is_bit_identical(tmp_path, reference, rows):
    cfg, ref = reference

    out = tmp_path / "out.nc"
    parts = RunDirectory(out).path
    _kill_after_rows(_cli("simulate", str(cfg), "-o", str(out), "--quiet"), parts, rows)
    assert not out.exists() and parts.exists()
    subprocess.run(_cli("simulate", str(cfg), "-o", str(out), "--quiet", "--resume"), check=True)
    a, b = open_run(ref), open_run(out)
    for name in DATA:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert b.attrs["status"] == "complete"
    assert a.attrs["stats_steps"] == b.attrs["stats_steps"]
    assert not parts.exists()


@pytest.fixture(scope="module")
def observed_reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("observed")
    script = d / "observed_run.py"
    script.write_text(OBSERVED_RUN)
    ref = d / "ref.nc"
    subprocess.run([sys.executable, str(script), str(ref)], check=True)
    return script, ref


@pytest.mark.parametrize("rows", [5, 50])
def test_observers_survive_sigkill_and_resume_bit_identically(tmp_path, reference, observed_reference, rows):
    script, ref = observed_reference
    out = tmp_path / "out.nc"
    parts = RunDirectory(out).path
    _kill_after_rows([sys.executable, str(script), str(out)], parts, rows)
    assert not out.exists() and parts.exists()
    assert RunDirectory(out).config()["observers"] == [
        {"name": "spread", "interval": 1}, {"name": "quantiles", "interval": 3},
        {"name": "stress_range", "interval": 4},
    ]
    resumed = Simulation.resume(out, observers=_observers())
    a = open_run(ref)
    for name in (*DATA, *OBSERVED):
        np.testing.assert_array_equal(a[name].values, resumed[name].values, err_msg=name)
    assert resumed.attrs["status"] == "complete" and not parts.exists()
    np.testing.assert_array_equal(resumed.time_quantiles.values, resumed.time.values[::3])
    np.testing.assert_array_equal(resumed.spread.values, np.ptp(resumed.phi.values, axis=1))
    # the observers changed nothing else: the run without them (the CLI reference) agrees
    plain = open_run(reference[1])
    for name in DATA:
        np.testing.assert_array_equal(plain[name].values, resumed[name].values, err_msg=name)


def test_resume_of_a_finished_run_returns_it(tmp_path):
    from gelphase import Parameters, Simulation, simulate

    out = tmp_path / "done.nc"
    ds = simulate(Parameters(phi_mean=0.4, chi=3), L=20, t_end=10, output=out, progress=False)
    xr.testing.assert_identical(Simulation.resume(out), ds)
    with pytest.raises(FileNotFoundError, match="no interrupted run to resume"):
        Simulation.resume(tmp_path / "missing.nc")


class _Interrupt(Exception):
    pass


@pytest.mark.parametrize("solver", ["bdf", "ida"])
def test_interrupted_run_resumes_identically_or_within_tolerance(tmp_path, monkeypatch, solver):
    """bdf continues bit-identically; ida restarts from the checkpointed state (within rtol)."""
    if solver == "ida":
        pytest.importorskip("sksundae")
    from gelphase import Parameters, Simulation, simulate
    from gelphase.integrators import get_integrator

    params = Parameters(phi_mean=0.4, chi=3.0, G=0.01, K=0.01, ell=2.0)
    kwargs = dict(L=100.0, t_end=1e4, seed=2, solver=solver, rtol=1e-7, atol=1e-9,
                  checkpoint_interval=0.0, progress=False)
    ref = simulate(params, **kwargs)

    cls = get_integrator(solver)
    original = cls.advance
    calls = {"n": 0}

    def interrupted(self, t):
        calls["n"] += 1
        if calls["n"] == 25:
            raise _Interrupt
        return original(self, t)

    monkeypatch.setattr(cls, "advance", interrupted)
    out = tmp_path / "run.nc"
    with pytest.raises(_Interrupt):
        simulate(params, output=out, **kwargs)
    monkeypatch.setattr(cls, "advance", original)
    assert RunDirectory(out).read_checkpoint() is not None
    resumed = Simulation.resume(out)
    if solver == "bdf":
        np.testing.assert_array_equal(resumed.phi.values, ref.phi.values)
    else:
        # before the interruption identical; afterwards within a modest multiple of rtol
        np.testing.assert_array_equal(resumed.phi.values[:24], ref.phi.values[:24])
        early = resumed.time.values <= 300
        assert np.max(np.abs(resumed.phi.values[early] - ref.phi.values[early])) < 1e-4
        assert resumed.droplet_count.values[-1] == pytest.approx(ref.droplet_count.values[-1], abs=1)
